"""The C ABI (crates/flexjoint-c) against the Python package, bit for bit.

- The C closed loop (examples/c/closed_loop.c: its own plant, the controller through the static
  library) recorded its measurements and outputs; fed to `flexjoint.Controller.step`, the same
  measurements give the same torques and signals, to the bit.
- Through the shared library (ctypes), every paper scenario, written as
  `Scenario.to_toml_dict` writes it, gives the controller that the Python bindings build: the
  core's one reader of scenarios (`flexjoint_core::schema::read`), on a TOML table and a dict.

The programs are built by `make c-examples` (run here when they are missing).
"""

from __future__ import annotations

import csv
import ctypes
import math
import subprocess
from contextlib import contextmanager
from pathlib import Path

import pytest
import tomli_w

import flexjoint
from flexjoint.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "target/c"
SCENARIO = ROOT / "scenarios/paper/proposed_both.toml"
SIGNALS = ("tau_m", "q_d", "th_d", "tau", "u0", "u_d", "sigma", "dhat")


@pytest.fixture(scope="module")
def built():
    if not (BUILD / "closed_loop").exists() or not (ROOT / "target/release/libflexjoint.so").exists():
        subprocess.run(["make", "-s", "c-examples"], cwd=ROOT, check=True)


class Output(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in SIGNALS] + [("status", ctypes.c_uint32)]


@pytest.fixture(scope="module")
def lib(built):
    lib = ctypes.CDLL(str(ROOT / "target/release/libflexjoint.so"))
    lib.flexjoint_controller_new.restype = ctypes.c_void_p
    lib.flexjoint_controller_new.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.flexjoint_controller_step.restype = ctypes.c_int32
    lib.flexjoint_controller_step.argtypes = [ctypes.c_void_p] + [ctypes.c_double] * 5 + [ctypes.POINTER(Output), ctypes.c_size_t]
    lib.flexjoint_controller_free.argtypes = [ctypes.c_void_p]
    lib.flexjoint_output_size.restype = ctypes.c_size_t
    lib.flexjoint_version.restype = ctypes.c_char_p
    assert lib.flexjoint_output_size() == ctypes.sizeof(Output)
    return lib


def test_c_closed_loop_matches_python_controller_bit_for_bit(built, tmp_path):
    out = tmp_path / "loop.csv"
    subprocess.run([BUILD / "closed_loop", SCENARIO, out, "1.0"], check=True, capture_output=True)
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 10_000
    ctrl = flexjoint.Controller(load_scenario(SCENARIO))
    for row in rows:
        t, q, dq, th, dth = (float(row[k]) for k in ("t", "q", "dq", "th", "dth"))
        tau_m = ctrl.step(t, q, dq, th, dth)
        assert int(row["status"]) == 0
        assert tau_m.hex() == float(row["tau_m"]).hex(), f"t = {t}"
        last = ctrl.last
        for k in SIGNALS:
            assert float(row[k]).hex() == float(last[k]).hex(), f"{k} at t = {t}"
    # The loop moved: the link left 0 and heads for q_d = 1 rad.
    assert float(rows[-1]["q"]) > 0.5


def complete_toml(scenario) -> str:
    """The scenario as TOML, with the controller's effective model written out."""
    raw = scenario.to_toml_dict()
    raw["model"] = dict(scenario.model)
    return tomli_w.dumps(raw)


@contextmanager
def c_controller(lib, scenario):
    """A controller created through the C ABI from ``scenario`` written complete; freed after."""
    error = ctypes.create_string_buffer(256)
    handle = lib.flexjoint_controller_new(complete_toml(scenario).encode(), error, len(error))
    assert handle, error.value.decode()
    try:
        yield handle
    finally:
        lib.flexjoint_controller_free(handle)


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios/paper").glob("*.toml")), ids=lambda p: p.stem)
def test_c_abi_reads_every_paper_scenario_as_python_does(lib, path):
    scenario = load_scenario(path)
    with c_controller(lib, scenario) as handle:
        ctrl = flexjoint.Controller(scenario)
        out = Output()
        for k in range(3000):
            t = k * scenario.data["sim"]["Ts"]
            x = (0.5 + 0.3 * math.sin(7 * t), 0.2 * math.cos(3 * t), 0.6 + 0.1 * math.sin(11 * t), -0.2)
            tau_m = ctrl.step(t, *x)
            assert lib.flexjoint_controller_step(handle, t, *x, ctypes.byref(out), ctypes.sizeof(out)) == 0
            assert out.status == 0
            assert out.tau_m.hex() == tau_m.hex(), f"{path.stem} at t = {t}"
            last = ctrl.last
            assert all(getattr(out, k).hex() == float(last[k]).hex() for k in SIGNALS)


def test_c_abi_names_the_key_of_bad_input(lib):
    scenario = load_scenario(SCENARIO)
    raw = scenario.to_toml_dict()
    raw["controller"]["dob"]["order"] = "two"
    error = ctypes.create_string_buffer(256)
    assert not lib.flexjoint_controller_new(tomli_w.dumps(raw).encode(), error, len(error))
    assert error.value.decode() == 'controller.dob.order: expected int, got string "two"'
    raw = scenario.to_toml_dict()
    raw["controller"]["idapbc"]["Kf"] = 1.0
    assert not lib.flexjoint_controller_new(tomli_w.dumps(raw).encode(), error, len(error))
    assert error.value.decode() == "controller.idapbc.Kf = 1.0: allowed values are finite numbers <= 0"
    assert lib.flexjoint_version().decode() == flexjoint.__version__


@pytest.mark.parametrize("policy", ["hold", "zero", "ramp"])
def test_c_abi_faults_follow_the_scenarios_safety_table_as_python_does(lib, policy):
    scenario = load_scenario(SCENARIO).with_values({"safety.policy": policy, "safety.tau_rate_max": 2e5,
                                                    "safety.max_q": 3.0})
    with c_controller(lib, scenario) as handle:
        ctrl = flexjoint.Controller(scenario)
        out = Output()
        for k in range(400):
            t = k * 1e-4
            # good, then a reading beyond max_q (a bad measurement), then latched
            x = (0.5 if k < 300 else 4.0, 0.1, 0.6, -0.2)
            tau_m = ctrl.step(t, *x)
            assert lib.flexjoint_controller_step(handle, t, *x, ctypes.byref(out), ctypes.sizeof(out)) == 0
            assert out.tau_m.hex() == tau_m.hex(), f"{policy} at k = {k}"
            assert out.status == int(ctrl.last["status"])
        assert out.status == 4  # latched


from test_schema import RULED, base_of, with_key  # noqa: E402 - the probes of the schema's rules


#: TOML integers are 64-bit: larger probes cannot be written to a file.
C_PROBES = [(k, v) for k, v in RULED if not (isinstance(v, int) and abs(v) >= 2**63)]


@pytest.mark.parametrize("key, value", C_PROBES, ids=[f"{k}={v!r}" for k, v in C_PROBES])
def test_python_and_the_c_abi_accept_and_refuse_the_same_values(lib, key, value):
    """Each key at the edges of its allowed values: a controller made through the C ABI and one
    made by flexjoint.Controller are both made, or both refused with the same message."""
    raw = load_scenario(SCENARIO).to_toml_dict()
    if base_of(key):  # a gain of the matched law: that law, without the paper's gains
        raw["controller"]["idapbc"] = {"law": "matched"}
    raw = with_key(raw, key, value)
    try:
        flexjoint.Controller(flexjoint.scenario_from_dict(raw))
        python = None
    except flexjoint.ScenarioError as e:
        python = str(e)
    error = ctypes.create_string_buffer(512)
    handle = lib.flexjoint_controller_new(tomli_w.dumps(raw).encode(), error, len(error))
    lib.flexjoint_controller_free(handle)
    assert (None if handle else error.value.decode()) == python


def test_the_robot_abi_gives_the_simulated_chains_torques_bit_for_bit(lib):
    """flexjoint_robot_step (crates/flexjoint-c/src/robot.rs), fed the measurements the built-in
    chain logged, computes the torques it logged, joint by joint."""
    Joints = ctypes.c_double * 2
    lib.flexjoint_robot_new.restype = ctypes.c_void_p
    lib.flexjoint_robot_new.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.flexjoint_robot_step.restype = ctypes.c_int32
    lib.flexjoint_robot_step.argtypes = ([ctypes.c_void_p, ctypes.c_double] + [ctypes.POINTER(ctypes.c_double)] * 4
                                         + [ctypes.c_size_t, ctypes.POINTER(Output), ctypes.c_size_t])
    lib.flexjoint_robot_free.argtypes = [ctypes.c_void_p]
    arm = load_scenario(ROOT / "scenarios/n_joints/two_link.toml").with_values({"sim.T": 0.6, "sim.metrics_from": 0.3})
    run = flexjoint.simulate(arm).check()
    error = ctypes.create_string_buffer(256)
    robot = lib.flexjoint_robot_new(tomli_w.dumps(arm.to_toml_dict()).encode(), error, 256)
    assert robot, error.value
    out = (Output * 2)()
    try:
        for k, t in enumerate(run["t"]):
            x = [Joints(*(run[f"{s}[{j}]"][k] for j in range(2))) for s in ("q", "dq", "th", "dth")]
            assert lib.flexjoint_robot_step(robot, t, *x, 2, out, ctypes.sizeof(Output)) == 0
            for j in range(2):
                assert (out[j].tau_m, out[j].status) == (run[f"tau_m[{j}]"][k], 0), f"joint {j}, period {k}"
    finally:
        lib.flexjoint_robot_free(robot)
