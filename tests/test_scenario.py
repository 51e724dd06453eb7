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


# --- the controller's model follows the plant unless the scenario sets it --------------------

PLANT_ONLY = "[plant]\nK = 300.0\n"


def test_model_follows_the_plant_when_the_file_sets_no_model(write_toml):
    s = fj.load_scenario(write_toml(PLANT_ONLY))
    assert s.get("model.K") == 300.0 and s.to_core()["model"]["K"] == 300.0
    assert "model" not in s.to_toml_dict(), "model keys not given are not written out"


def test_with_values_on_the_plant_moves_the_model_as_a_file_would(write_toml):
    changed = fj.load_scenario(write_toml(PLANT_ONLY)).with_values({"plant.K": 500.0})
    from_file = fj.load_scenario(write_toml("[plant]\nK = 500.0\n", name="t.toml"))
    assert changed.get("model.K") == from_file.get("model.K") == 500.0
    assert changed.to_core()["model"] == from_file.to_core()["model"]
    assert changed.data == from_file.data


def test_a_model_key_the_scenario_sets_stays_put_when_the_plant_changes(write_toml):
    s = fj.load_scenario(write_toml(PLANT_ONLY + "[model]\nK = 300.0\n"))
    stiffer = s.with_values({"plant.K": 500.0})
    assert stiffer.get("plant.K") == 500.0 and stiffer.get("model.K") == 300.0
    assert stiffer.get("model.B") == stiffer.get("plant.B"), "the keys not set still follow the plant"
    assert stiffer.with_values({"plant.B": 0.7}).get("model.B") == 0.7


def test_toml_round_trip_keeps_the_rule(tmp_path):
    import tomli_w

    s = fj.scenario_from_dict({"plant": {"K": 300.0, "D": 2.0}, "model": {"D": 1.5}})
    path = tmp_path / "round.toml"
    path.write_text(tomli_w.dumps(s.to_toml_dict()))
    again = fj.load_scenario(path)
    assert again.data == s.data
    moved = again.with_values({"plant.K": 400.0, "plant.D": 3.0})
    assert (moved.get("model.K"), moved.get("model.D")) == (400.0, 1.5)


def test_the_readme_example_keeps_the_files_model():
    s = fj.load_scenario(PAPER / "proposed_both.toml")  # sets [model] explicitly
    assert s.with_values({"plant.K": 150.0}).get("model.K") == 100.0


# --- file errors -------------------------------------------------------------------------------

def test_a_directory_is_named_as_such(tmp_path):
    folder = tmp_path / "scenes"
    folder.mkdir()
    with pytest.raises(ScenarioError, match=r"scenes: is a directory; expected a scenario TOML file"):
        fj.load_scenario(folder)


def test_a_file_that_is_not_utf8_is_named_with_the_offending_byte(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('description = "Müller"\n'.encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"latin1\.toml: not UTF-8 text \(byte 0xfc at offset 16\)"):
        fj.load_scenario(path)


def test_an_unreadable_file_is_a_scenario_error(write_toml, monkeypatch):
    path = write_toml("")

    def refuse(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(type(path), "read_bytes", refuse)
    with pytest.raises(ScenarioError, match=r"s\.toml: permission denied"):
        fj.load_scenario(path)


# --- windows, vary keys, table types, numpy numbers ------------------------------------------

@pytest.mark.parametrize("start", [10.0, 12.0, 10.0 - 0.4e-4])
def test_a_metrics_window_that_holds_no_period_is_refused(start):
    message = rejected({"sim": {"T": 10.0, "Ts": 1e-4, "metrics_from": start}})
    assert message.startswith(f"sim.metrics_from = {start!r}: allowed values are < sim.T = 10.0")


def test_the_last_period_is_a_valid_window():
    s = fj.scenario_from_dict({"sim": {"T": 0.01, "Ts": 1e-3, "metrics_from": 0.009}})
    m = fj.simulate(s, log=False).metrics()
    assert m["window"] == pytest.approx(1e-3) and math.isfinite(m["rms_e"])


@pytest.mark.parametrize("key, expected", [
    ("plant.KK", "unknown key; the numbers of plant are M, mgl, K, D, B"),
    ("disturbance.tau_f[3].amplitude", "disturbance.tau_f has 1 term(s); term 3 does not exist (allowed indices 0 ..= 0)"),
    ("disturbance.tau_f[0].amplitud", "a signal term's numbers are amplitude, omega, phase, t0"),
    ("plnt.K", "unknown key; allowed are keys of plant, model, sim"),
    ("sim.Ts", "the time grid"),
    ("controller.dob.input", "is a str, not a number"),
    ("controller.dob.order", "an integer key"),
    ("controller.ismc.phi", "only with controller.ismc.switching = 'sat'"),
    ("actuator.tau_max", "not set in this scenario"),
    ("montecarlo.error_bound", "unknown key"),
])
def test_vary_keys_are_checked_when_the_scenario_is_validated(key, expected):
    message = rejected({"montecarlo": {"vary": [{"key": key, "dist": "uniform", "fraction": 0.1}]}})
    assert message.startswith(f"montecarlo.vary[0].key = {key!r}: ") and expected in message


def test_every_kind_of_vary_key_that_a_run_can_change_is_accepted():
    keys = ["plant.K", "model.D", "mismatch.B", "disturbance.tau_ext[0].amplitude", "disturbance.tau_f.amplitude",
            "controller.dob.cutoff", "sim.metrics_from"]
    s = fj.scenario_from_dict({"montecarlo": {"vary": [{"key": k, "dist": "normal", "fraction": 0.1} for k in keys]}})
    from flexjoint.montecarlo import nominal_value

    assert [nominal_value(s, k) for k in keys] == [100.0, 1.232, 1.0, 0.0, 0.0, 50.0, 2.0]


@pytest.mark.parametrize("raw, message", [
    ({"controller": {"link": 3}}, "controller.link: expected a table (keys kp, kd), got int 3"),
    ({"plant": "paper"}, "plant: expected a table (keys preset, M, mgl, K, D, B), got str 'paper'"),
    ({"controller": {"dob": [1, 2]}}, "controller.dob: expected a table (keys enabled, order, cutoff, input), got list"),
    ({"controller": True}, "controller: expected a table (keys B0, gravity_ff, link, dob, idapbc, ismc), got bool"),
])
def test_a_value_where_a_table_belongs_is_a_wrong_type(raw, message):
    assert rejected(raw).startswith(message)


def test_with_values_takes_numpy_numbers_as_plain_python_numbers():
    import numpy as np

    s = fj.load_scenario(PAPER / "proposed_both.toml").with_values(
        {"plant.K": np.float32(150.0), "controller.dob.order": np.int64(3), "sensor.seed": np.uint8(7),
         "disturbance.tau_f": np.float64(2.0)})
    assert s.get("plant.K") == 150.0 and type(s.get("plant.K")) is float
    assert s.get("controller.dob.order") == 3 and type(s.get("controller.dob.order")) is int
    assert type(s.get("sensor.seed")) is int
    assert s.get("disturbance.tau_f")[0]["amplitude"] == 2.0
    import tomli_w

    tomli_w.dumps(s.to_toml_dict())  # plain types all the way down


@pytest.mark.parametrize("key, value, expected", [
    ("plant.K", True, "plant.K: expected float, got bool"),
    ("plant.K", "150", "plant.K: expected float, got str"),
    ("controller.dob.order", 2.0, "controller.dob.order: expected int, got float"),
    ("controller.dob.order", "np.float32", "controller.dob.order: expected int, got float32"),
    ("plant.K", "np.bool_", "plant.K: expected float, got bool"),
])
def test_with_values_still_refuses_bools_strings_and_fractional_ints(key, value, expected):
    import numpy as np

    value = {"np.float32": np.float32(2.0), "np.bool_": np.bool_(True)}.get(value, value)
    with pytest.raises(ScenarioError) as info:
        fj.load_scenario(PAPER / "proposed_both.toml").with_values({key: value})
    assert str(info.value).startswith(expected)
