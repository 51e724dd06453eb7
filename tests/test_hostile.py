"""Hostile input: random scenario files either run to a finite result or a flagged divergence,
or fail with the project's own ScenarioError naming the key — never a crash, a hang or a panic."""

import math
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flexjoint as fj
from flexjoint.scenario import SCHEMA, ScenarioError

#: Above this many control periods a case is validated but not run (the test must stay short).
RUN_LIMIT = 20_000

KEYS = [f"{table}.{key}" if table else key for table, fields in SCHEMA.items() for key in fields]
NUMBERS = st.one_of(
    st.sampled_from([0, -1, 1, 2, 7, 10**12, -(10**12), 0.0, -0.0, 1e-300, 1e300, math.nan, math.inf, -math.inf]),
    st.integers(-1000, 1000),
    st.floats(allow_nan=True, allow_infinity=True),
)
VALUES = st.one_of(
    NUMBERS,
    st.booleans(),
    st.text(string.ascii_letters + "_ .", max_size=12),
    st.lists(NUMBERS, max_size=3),
    st.lists(st.fixed_dictionaries({"kind": st.sampled_from(["sine", "step", "constant", "ramp"]),
                                    "amplitude": NUMBERS}, optional={"omega": NUMBERS, "t0": NUMBERS}),
             max_size=10),
    st.dictionaries(st.sampled_from(["a", "K", "order"]), NUMBERS, max_size=2),
)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"


def to_toml(raw: dict) -> str:
    """Nested dict -> TOML text (root keys first, then one [table] per nested dict)."""
    lines, tables = [], []

    def emit(prefix, node):
        scalars = {k: v for k, v in node.items() if not isinstance(v, dict)}
        if prefix:
            tables.append(f"[{prefix}]")
            tables.extend(f"{k} = {toml_value(v)}" for k, v in scalars.items())
        else:
            lines.extend(f"{k} = {toml_value(v)}" for k, v in scalars.items())
        for k, v in node.items():
            if isinstance(v, dict):
                emit(f"{prefix}.{k}" if prefix else k, v)

    emit("", raw)
    return "\n".join(lines + tables) + "\n"


def put(raw: dict, key: str, value) -> None:
    *tables, name = key.split(".")
    node = raw
    for t in tables:
        node = node.setdefault(t, {})
        if not isinstance(node, dict):
            return
    node[name] = value


BASE = {"sim": {"T": 0.2, "Ts": 1e-3, "metrics_from": 0.1}}
edits = st.lists(st.tuples(st.one_of(st.sampled_from(KEYS), st.sampled_from(["sim.Tss", "plant.Q", "foo", "controller.dob.x"])),
                           VALUES), min_size=1, max_size=4)


def check(raw: dict, tmp_path) -> None:
    path = tmp_path / "hostile.toml"
    path.write_text(to_toml(raw))
    try:
        scenario = fj.load_scenario(path)
    except ScenarioError as e:
        assert str(e).startswith(str(path)), e
        return
    if scenario.steps > RUN_LIMIT:
        return
    try:
        result = fj.simulate(scenario)
    except ScenarioError:
        return
    assert result.diverged or all(np.all(np.isfinite(v)) for v in result.columns.values())
    if result.diverged:
        assert result.divergence["signal"] in {"q", "dq", "th", "dth", "tau_m"}
    else:
        assert result.steps == scenario.steps


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits)
def test_random_edits_never_crash(tmp_path, changes):
    raw = {"sim": dict(BASE["sim"])}
    for key, value in changes:
        put(raw, key, value)
    check(raw, tmp_path)


def assert_rejected_naming(tmp_path, raw: dict, key: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(raw))
    with pytest.raises(ScenarioError) as info:
        fj.load_scenario(path)
    assert key in str(info.value)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["plant.M", "plant.K", "plant.B", "model.M", "model.K", "model.B", "model.D",
                        "controller.B0", "controller.dob.cutoff", "controller.dob.order", "sim.Ts", "sim.T",
                        "sim.substeps", "controller.ismc.phi"]),
       st.sampled_from([0, 0.0, -1.0, -1e-9, math.nan, math.inf]))
def test_zero_negative_and_non_finite_physical_parameters_are_named(tmp_path, key, value):
    raw = {"sim": dict(BASE["sim"])}
    put(raw, key, value)
    assert_rejected_naming(tmp_path, raw, key)


@pytest.mark.parametrize("raw, key", [
    ({"sim": {"T": 1e9, "Ts": 1e-6}}, "sim.T / sim.Ts"),
    ({"sim": {"Ts": 1.0, "T": 0.5}}, "sim.Ts"),
    ({"controller": {"dob": {"order": 0}}}, "controller.dob.order"),
    ({"disturbance": {"tau_f": [{"kind": "sine", "amplitude": 1.0, "omega": 1.0}] * 9}}, "disturbance.tau_f"),
])
def test_absurd_sizes_are_rejected_before_running(tmp_path, raw, key):
    assert_rejected_naming(tmp_path, raw, key)


def test_a_log_too_large_for_memory_is_refused_with_the_decimation_key():
    with pytest.raises(ScenarioError, match="sim.decimate"):
        fj.simulate(fj.scenario_from_dict({"sim": {"T": 3600.0, "Ts": 1e-5}}))
