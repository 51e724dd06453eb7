"""The one scenario schema (crates/flexjoint-core/src/schema.rs): it knows every key the shipped
scenarios use, its messages name the key and the allowed values, and ``Scenario.with_values``
and batch overrides set every overridable key to the same run."""

import math
import tomllib

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import _core
from flexjoint.montecarlo import nominal_value
from flexjoint.scenario import SCHEMA, ScenarioError, _TERM_KEYS

from conftest import PAPER, ROOT

SHIPPED = sorted((ROOT / "scenarios").glob("**/*.toml"))
KEYS = {f"{table}.{key}" if table else key: spec for table, fields in SCHEMA.items() for key, spec in fields.items()}


def leaves(node: dict, prefix: str = ""):
    """The dotted paths of a TOML file's values, with the values."""
    for key, value in node.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from leaves(value, path)
        else:
            yield path, value


#: The keys of a chain scenario besides the one-link schema's: ``[robot]`` and each joint's own
#: numbers (docs/scenarios.md, "n joints"); a joint's tables hold the schema's keys.
ROBOT_KEYS = {"robot.gravity"}
JOINT_NUMBERS = {"origin_xyz", "origin_rpy", "axis", "mass", "com", "inertia", "K", "D", "B"}


def chain_leaves(raw: dict):
    """``leaves`` of a scenario, with each ``[[joints]]`` table's tables as schema keys."""
    for key, value in leaves(raw):
        if key != "joints":
            yield key, value
            continue
        for joint in value:
            for path, number in leaves(joint):
                if path not in JOINT_NUMBERS:
                    yield path, number


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(ROOT / "scenarios")))
def test_every_key_of_every_shipped_scenario_is_in_the_schema(path):
    raw = tomllib.loads(path.read_text())
    found = [(key, value) for key, value in chain_leaves(raw) if key not in ROBOT_KEYS]
    assert found, "the file sets keys"
    for key, value in found:
        assert key in KEYS, f"{path.name}: {key} is not in the schema"
        if KEYS[key].kind == "signal" and isinstance(value, list):
            for term in value:
                assert set(term) <= set(_TERM_KEYS), f"{path.name}: {key} term keys {set(term) - set(_TERM_KEYS)}"
    fj.load_scenario(path)  # and the schema accepts the file


def test_the_python_schema_is_the_cores():
    core = _core.schema()
    assert [k["path"] for k in core["keys"]] == list(KEYS)
    assert all(KEYS[k["path"]].allowed == k["allowed"] and KEYS[k["path"]].doc == k["doc"] for k in core["keys"])
    # The limits the Python package used to keep apart from the core's, now the core's.
    assert KEYS["controller.idapbc.Kp_prime"].allowed == "finite numbers < 0"
    assert KEYS["controller.dob.order"].allowed == "integers 1 ..= 6"


#: The integer ranges, read from their text (``>= 1`` up to the largest integer a file holds).
INT_RANGES = {"integers 1 ..= 6": (1, 6), "integers 1 ..= 10000": (1, 10_000), "integers 0 ..= 64": (0, 64),
              "integers 0 ..= 2^31": (0, 2**31), "integers 0 ..= 100": (0, 100), "integers >= 1": (1, 2**63 - 1),
              "integers 0 ..= 2^63 - 1": (0, 2**63 - 1)}


def probes(spec) -> list:
    """Values around the edges of a key's allowed values, in and out."""
    if spec.kind == "float":
        return [-1.0, -0.0, 0.0, 1e-300, 0.5, 1.0, 2.5, 1e300, math.inf, -math.inf, math.nan]
    if spec.kind == "int":
        lo, hi = INT_RANGES[spec.allowed]
        return [lo - 1, lo, lo + 1, hi - 1, hi, hi + 1]
    if spec.kind == "str" and spec.choices:
        return [*spec.choices, "bogus"]
    return []


def rule_holds(spec, value) -> bool:
    """What the key's allowed-values text says about ``value``, read independently of the core."""
    text = spec.allowed
    if spec.kind == "str":
        return value in spec.choices
    if spec.kind == "int":
        lo, hi = INT_RANGES[text]
        return lo <= value <= hi
    finite = math.isfinite(value)
    return {"finite numbers": finite, "finite numbers > 0": finite and value > 0,
            "finite numbers >= 0": finite and value >= 0, "finite numbers < 0": finite and value < 0,
            "finite numbers <= 0": finite and value <= 0, "numbers > 0 (inf: no bound)": value > 0,
            "finite numbers in [0, 1)": finite and 0 <= value < 1}[text]


RULED = [(key, value) for key, spec in KEYS.items() for value in probes(spec)]


def base_of(key: str) -> dict:
    """The smallest scenario that reads ``key``: the matched law's gains need that law."""
    matched = key.rpartition(".")[2] in fj.scenario.LAW_KEYS["matched"] and key.startswith("controller.idapbc.")
    return {"controller": {"idapbc": {"law": "matched"}}} if matched else {}


def with_key(raw: dict, key: str, value) -> dict:
    """``raw`` (nested tables) with ``key`` set to ``value``."""
    *tables, name = key.split(".")
    node = raw
    for t in tables:
        node = node.setdefault(t, {})
    node[name] = value
    return raw


@pytest.mark.parametrize("key, value", RULED, ids=[f"{k}={v!r}" for k, v in RULED])
def test_each_key_refuses_exactly_what_its_allowed_text_says_naming_the_key(key, value):
    spec = KEYS[key]
    try:
        _core.check_scenario(with_key(base_of(key), key, value))
        accepted, message = True, ""
    except ValueError as e:
        accepted, message = False, str(e)
    own_rule = message.startswith(f"{key} = ") and f": allowed values are {spec.allowed}" in message
    if accepted or not own_rule:
        # Accepted, or refused by a check between keys (a window past the horizon, Ts > T)
        # that names its own key: the value itself is one the key allows.
        assert rule_holds(spec, value), message or "accepted"
    else:
        assert not rule_holds(spec, value), message


@pytest.mark.parametrize("key", [k for k, s in KEYS.items() if s.kind in ("float", "int", "bool", "str")])
def test_a_wrong_type_names_the_key_and_the_type(key):
    wrong = [1.5] if KEYS[key].kind == "str" else "x"
    with pytest.raises(ScenarioError) as info:
        fj.scenario_from_dict(base_of(key)).with_values({key: wrong})
    assert str(info.value).startswith(f"{key}: expected {KEYS[key].kind}, got ")


def everything_on():
    """proposed_both (its model set) with every optional part in use, so that each key matters."""
    return fj.load_scenario(PAPER / "proposed_both.toml").with_values({
        "sim.T": 0.5, "sim.Ts": 1e-3, "sim.metrics_from": 0.2, "sensor.noise_q": 1e-4, "sensor.noise_dq": 1e-3,
        "sensor.noise_th": 1e-4, "sensor.noise_dth": 1e-3, "sensor.counts_per_rev": 4096, "sensor.delay": 1,
        "sensor.seed": 3, "friction.viscous": 0.05, "friction.coulomb": 0.5, "actuator.tau_max": 700.0,
        "initial.q": 0.1, "reference.q_d": [{"kind": "quintic", "amplitude": 1.0, "t0": 0.05, "duration": 0.2}]})


#: A base for the keys the base above does not read, by key.
BASES = {"controller.ismc.phi": {"controller.ismc.switching": "sat"},
         "controller.ismc.k1": {"controller.ismc.switching": "super_twisting"},
         "controller.ismc.k2": {"controller.ismc.switching": "super_twisting"},
         **{f"controller.idapbc.{k}": {"controller.idapbc.law": "matched"} for k in ("Kp", "r4", "r5")}}
TERMS = [f"{signal}[0].{n}" for signal in ("reference.q_d", "disturbance.tau_f", "disturbance.tau_ext")
         for n, t in _TERM_KEYS.items() if t["kind"] == "float"]
OVERRIDABLE = [k for k, s in KEYS.items() if s.overridable] + TERMS


def another_value(scenario, key):
    """A value of ``key`` that the key allows and this scenario does not have."""
    current = nominal_value(scenario, key) if "[" in key else scenario.get(key)
    if key in KEYS and KEYS[key].kind == "int":
        return 2 if current != 2 else 3
    if key.endswith(".duration"):
        return 0.3
    return current * 0.9 if current else 0.5


@pytest.mark.parametrize("key", OVERRIDABLE)
def test_with_values_and_a_batch_override_give_the_same_run_for_every_key(key):
    base = everything_on().with_values(BASES.get(key, {}))
    value = another_value(base, key)
    changed = base.with_values({key: value})
    single = _core.describe_run(changed.to_toml_dict())
    job = _core.BatchJob.from_overrides(base.to_toml_dict(), [key], [np.array([float(value)])])
    assert job.describe_run(0) == single
    assert single != _core.describe_run(base.to_toml_dict()), "the key changes the run"


def test_term_numbers_are_keys_of_with_values_as_of_overrides():
    s = fj.load_scenario(PAPER / "proposed_both.toml")
    changed = s.with_values({"disturbance.tau_f[0].amplitude": 50.0, "reference.q_d[0].t0": 0.5,
                             "disturbance.tau_ext.omega": 7.0})
    assert changed.get("disturbance.tau_f")[0]["amplitude"] == 50.0
    assert changed.get("reference.q_d")[0]["t0"] == 0.5 and changed.get("disturbance.tau_ext")[0]["omega"] == 7.0
    with pytest.raises(ScenarioError, match=r"disturbance.tau_f\[2\].amplitude: disturbance.tau_f has 1 term\(s\); "
                                            r"term 2 does not exist"):
        s.with_values({"disturbance.tau_f[2].amplitude": 1.0})
    with pytest.raises(ScenarioError, match=r"disturbance.tau_f\[0\].amplitude = nan: allowed values are finite numbers"):
        s.with_values({"disturbance.tau_f[0].amplitude": math.nan})


def test_integer_overrides_keep_their_checks():
    base = everything_on()
    for key, bad in [("controller.dob.order", 2.5), ("controller.dob.order", 7), ("sensor.delay", 65),
                     ("sensor.seed", -1.0), ("sensor.counts_per_rev", 2.0**31 + 1)]:
        with pytest.raises(ValueError, match=rf"overrides\['{key}'\]\[0\] = .*: allowed values are integers"):
            _core.BatchJob.from_overrides(base.to_toml_dict(), [key], [np.array([bad], dtype=float)])
