"""Scenario validation: every kind of bad input is rejected with the key and the allowed values."""

import math

import pytest

import flexjoint as fj
from flexjoint.scenario import PRESETS, ScenarioError

from conftest import PAPER


def rejected(raw) -> str:
    with pytest.raises(ScenarioError) as info:
        fj.scenario_from_dict(raw)
    return str(info.value)


def test_every_paper_scenario_loads_and_sets_the_paper_plant():
    paths = sorted(PAPER.glob("*.toml"))
    assert len(paths) == 10
    for path in paths:
        s = fj.load_scenario(path)
        assert s.name == path.stem
        assert {k: s.get(f"plant.{k}") for k in PRESETS["paper"]} == PRESETS["paper"]
        assert s.steps == 100_000


def test_defaults_are_the_papers():
    s = fj.scenario_from_dict({})
    assert (s.get("sim.Ts"), s.get("sim.substeps"), s.get("sim.T")) == (1e-4, 1, 10.0)
    assert s.get("controller.B0") == 0.11 and s.get("controller.ismc.d_max") == 110.0
    assert s.data["reference"]["q_d"] == [{"kind": "step", "amplitude": 1.0, "omega": 0.0, "phase": 0.0, "t0": 0.0, "duration": 0.0}]


@pytest.mark.parametrize("raw, key", [
    ({"plant": {"stiffness": 1.0}}, "plant.stiffness"),
    ({"controller": {"dob": {"cutof": 10.0}}}, "controller.dob.cutof"),
    ({"controlers": {}}, "controlers"),
    ({"disturbance": {"tau_f": [{"kind": "sine", "amplitude": 1, "omega": 5, "freq": 1}]}}, "disturbance.tau_f[0].freq"),
])
def test_unknown_keys_are_named(raw, key):
    message = rejected(raw)
    assert message.startswith(key) and "unknown key" in message


@pytest.mark.parametrize("raw, key, expected", [
    ({"plant": {"K": "100"}}, "plant.K", "expected float"),
    ({"controller": {"dob": {"order": 2.0}}}, "controller.dob.order", "expected int"),
    ({"sim": {"substeps": True}}, "sim.substeps", "expected int"),
    ({"controller": {"ismc": {"enabled": 1}}}, "controller.ismc.enabled", "expected bool"),
    ({"controller": {"idapbc": {"law": []}}}, "controller.idapbc.law", "expected str"),
    ({"controller": {"dob": {"input": {"a": 1}}}}, "controller.dob.input", "expected str"),
    ({"disturbance": {"tau_f": "big"}}, "disturbance.tau_f", "expected a number or a list"),
])
def test_wrong_types_are_named(raw, key, expected):
    message = rejected(raw)
    assert message.startswith(key) and expected in message


@pytest.mark.parametrize("raw, key, allowed", [
    ({"plant": {"K": -1.0}}, "plant.K", "> 0"),
    ({"plant": {"M": 0.0}}, "plant.M", "> 0"),
    ({"model": {"B": math.inf}}, "model.B", "> 0"),
    ({"controller": {"dob": {"order": 0}}}, "controller.dob.order", "1 ..= 6"),
    ({"controller": {"dob": {"input": "theta"}}}, "controller.dob.input", "command, measured"),
    ({"controller": {"idapbc": {"Kp_prime": 10.0}}}, "controller.idapbc.Kp_prime", "< 0"),
    ({"controller": {"ismc": {"switching": "tanh"}}}, "controller.ismc.switching", "sign, sat"),
    ({"sim": {"Ts": 0.5, "T": 0.1}}, "sim.Ts", "<= sim.T"),
    ({"sim": {"Ts": math.nan}}, "sim.Ts", "> 0"),
    ({"reference": {"q_d": math.inf}}, "reference.q_d", "finite"),
    ({"disturbance": {"tau_ext": [{"kind": "sine", "amplitude": 1}]}}, "disturbance.tau_ext[0].omega", "missing"),
    ({"disturbance": {"tau_ext": [{"kind": "ramp", "amplitude": 1}]}}, "disturbance.tau_ext[0].kind", "constant, step, sine"),
    ({"controller": {"idapbc": {"law": "matched", "Kf": -5.0}}}, "controller.idapbc.Kf", "Kp, r4, r5"),
    ({"model": {"D": 0.0}}, "model.D", "> 0"),
    ({"sim": {"T": 1e6, "Ts": 1e-6}}, "sim.T / sim.Ts", "at most"),
])
def test_out_of_range_values_are_named(raw, key, allowed):
    message = rejected(raw)
    assert message.startswith(key) and allowed in message


def test_file_errors_name_the_file(write_toml):
    bad = write_toml("[plant]\nK = -3\n")
    with pytest.raises(ScenarioError, match=r"s\.toml: plant\.K = -3"):
        fj.load_scenario(bad)
    with pytest.raises(ScenarioError, match="not valid TOML"):
        fj.load_scenario(write_toml("[plant\n"))
    with pytest.raises(ScenarioError, match="no such scenario file"):
        fj.load_scenario(bad.with_name("missing.toml"))


def test_with_values_revalidates_and_switches_law():
    s = fj.load_scenario(PAPER / "proposed_both.toml")
    matched = s.with_values({"controller.idapbc.law": "matched"})
    assert matched.get("controller.idapbc.law") == "matched"
    assert s.get("controller.idapbc.law") == "paper", "the original is unchanged"
    with pytest.raises(ScenarioError, match="plant.K = 0"):
        s.with_values({"plant.K": 0})
    with pytest.raises(ScenarioError, match="plant.Q: unknown key"):
        s.with_values({"plant.Q": 1})


def test_toml_dict_round_trip():
    s = fj.load_scenario(PAPER / "ismc_nodob_mismatched.toml")
    assert fj.scenario_from_dict(s.to_toml_dict()).data == s.data


def test_docs_list_every_key_as_the_validator_knows_it():
    from flexjoint.scenario import schema_markdown

    from conftest import ROOT

    assert schema_markdown() in (ROOT / "docs" / "scenarios.md").read_text()
