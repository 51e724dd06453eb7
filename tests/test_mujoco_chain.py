"""Chains of flexible joints in MuJoCo (flexjoint.backends.mujoco_chain, docs/backends.md,
"n joints") against the core: the model's rigid-body dynamics against ``_core.chain_dynamics``,
its full equations against T-eq. 62, and the built-in simulator's runs of the scenario robots
replayed on it (the logged motor torques, open loop) and run on it in closed loop (one
``flexjoint.Controller`` per joint, stepped from Python).

``python tests/test_mujoco_chain.py`` prints the measured differences per scenario.
"""

from __future__ import annotations

import functools
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint import _core
from flexjoint.backends.mujoco_chain import MujocoChain, chain_model_xml, joint_scenario, robot_of
from flexjoint.names import STATE_NAMES

try:
    import mujoco
except ImportError:  # pragma: no cover - depends on the environment
    mujoco = None

pytestmark = pytest.mark.skipif(mujoco is None, reason="mujoco not installed (the 'mujoco' extra: pip install 'flexjoint[mujoco]')")

N_JOINTS = Path(__file__).resolve().parent.parent / "scenarios" / "n_joints"
SCENARIOS = ("two_link", "seven_joint")
#: MuJoCo steps per control period in the closed loop.
MUJOCO_SUBSTEPS = 2
#: Rigid-body quantities: relative error max|mujoco - core| / max|core|.
RTOL = 1e-10
#: Control period and horizon of the runs compared [s].
TS, T = 1e-4, 5.0
#: Closed loops on the two engines: max |q_mujoco - q_core| and |th_mujoco - th_core| [rad].
LOOP_TOL = 1e-6


def load(name: str):
    return flexjoint.load_scenario(N_JOINTS / f"{name}.toml")


def tables(name: str) -> dict:
    """The scenario file's tables, as read by TOML (what ``ChainScenario.raw`` holds)."""
    with open(N_JOINTS / f"{name}.toml", "rb") as f:
        return tomllib.load(f)


def full_mass_matrix(plant: MujocoChain) -> np.ndarray:
    m = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, plant.data, m)
    return m


def rel_err(got, ref) -> float:
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    return float(np.max(np.abs(got - ref)) / np.max(np.abs(ref)))


def random_state(rng: np.random.Generator, n: int):
    return rng.uniform(-np.pi, np.pi, n), rng.uniform(-3.0, 3.0, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(-20.0, 20.0, n)


# --------------------------------------------------------------------------------------------
# The model


@pytest.mark.parametrize("name", SCENARIOS)
def test_link_dofs_have_the_cores_rigid_body_dynamics(name):
    # M(q) (mj_fullM of the link dofs) and C(q, q') q' + g(q) (qfrc_bias) at random states.
    raw = tables(name)
    plant, robot = MujocoChain(raw), robot_of(raw)
    n = plant.n
    rng = np.random.default_rng([20260618, n])
    errors = {"M": 0.0, "nle": 0.0}
    for _ in range(20):
        q, dq, th, dth = random_state(rng, n)
        plant.reset(q, dq, th, dth)
        ref = _core.chain_dynamics(robot, q.tolist(), dq.tolist(), [0.0] * n, [0.0] * n)
        links = np.ix_(plant.link_dof, plant.link_dof)
        errors["M"] = max(errors["M"], rel_err(full_mass_matrix(plant)[links], ref["M"]))
        errors["nle"] = max(errors["nle"], rel_err(plant.data.qfrc_bias[plant.link_dof], ref["nle"]))
    assert max(errors.values()) <= RTOL, f"{name}: relative errors {errors}"


@pytest.mark.parametrize("name", SCENARIOS)
def test_rotors_are_separate_with_inertia_b(name):
    # The reduced model: M of the whole model is block-diagonal, diag(B) on the rotors' dofs,
    # and nothing (gravity, Coriolis) acts on a rotor.
    raw = tables(name)
    plant = MujocoChain(raw)
    b = np.array([j["B"] for j in robot_of(raw)["joints"]])
    rng = np.random.default_rng(3)
    plant.reset(*random_state(rng, plant.n))
    m = full_mass_matrix(plant)
    assert np.array_equal(m[np.ix_(plant.rotor_dof, plant.link_dof)], np.zeros((plant.n, plant.n)))
    np.testing.assert_allclose(m[np.ix_(plant.rotor_dof, plant.rotor_dof)], np.diag(b), rtol=1e-14, atol=0)
    assert np.array_equal(plant.data.qfrc_bias[plant.rotor_dof], np.zeros(plant.n))


@pytest.mark.parametrize("name", SCENARIOS)
def test_model_has_the_equations_of_the_reduced_model(name):
    # qacc at random states, motor torques and disturbances equals T-eq. 62, the link
    # accelerations from the core's ABA.
    raw = tables(name)
    plant, robot = MujocoChain(raw), robot_of(raw)
    n, d = plant.n, plant.data
    k, dd, b = (np.array([j[key] for j in robot["joints"]]) for key in ("K", "D", "B"))
    rng = np.random.default_rng([7, n])
    for _ in range(20):
        q, dq, th, dth = random_state(rng, n)
        tau_m, tau_f, tau_ext = rng.uniform(-50, 50, n), rng.uniform(-20, 20, n), rng.uniform(-20, 20, n)
        plant.reset(q, dq, th, dth)
        d.ctrl[plant.actuators] = tau_m
        d.qfrc_applied[plant.rotor_dof], d.qfrc_applied[plant.link_dof] = tau_f, tau_ext
        mujoco.mj_forward(plant.model, d)
        tau = k * (th - q) + dd * (dth - dq)
        ddq = _core.chain_dynamics(robot, q.tolist(), dq.tolist(), [0.0] * n, (tau + tau_ext).tolist())["aba"]
        assert rel_err(d.qacc[plant.link_dof], ddq) <= 1e-9
        assert rel_err(d.qacc[plant.rotor_dof], (tau_m + tau_f - tau) / b) <= 1e-12
        for got, want in zip(plant.state(), (q, dq, th, dth)):
            assert np.array_equal(got, want)


def test_model_xml_places_the_joints_as_urdf_does():
    # R = Rz(yaw) Ry(pitch) Rx(roll) through euler + eulerseq="XYZ": a roll of pi/2 then a yaw
    # of pi/2 maps the body's z to the world's +x (the other order, Rx Rz, would give -y).
    raw = {"joints": [{"origin_rpy": [math.pi / 2, 0.0, math.pi / 2], "axis": [0.0, 0.0, 1.0], "mass": 1.0,
                       "inertia": [1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "K": 1.0, "B": 1.0}]}
    model = mujoco.MjModel.from_xml_string(chain_model_xml(raw, 1e-3))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link0")
    np.testing.assert_allclose(data.xmat[body].reshape(3, 3) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.timestep == 1e-3
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, -9.81])


@pytest.mark.parametrize("name", SCENARIOS)
def test_joint_scenarios_are_the_chains_joints(name):
    # Joint i's one-link scenario: M = M_ii(q(0)), mgl = 0, the joint's K, D, B; its own
    # disturbances over the shared ones.
    raw = tables(name)
    robot = robot_of(raw)
    n = len(robot["joints"])
    q0 = [raw["joints"][i]["initial"]["q"] for i in range(n)]
    m = _core.chain_dynamics(robot, q0, [0.0] * n, [0.0] * n, [0.0] * n)["M"]
    for i, j in enumerate(robot["joints"]):
        s = joint_scenario(raw, i)
        assert s["plant"] == {"M": m[i][i], "mgl": 0.0, "K": j["K"], "D": j["D"], "B": j["B"]}
        assert s["disturbance"] == raw["joints"][i]["disturbance"]
        assert s["controller"]["dob"] == raw["controller"]["dob"]
        assert s["controller"]["ismc"]["d_max"] == raw["joints"][i]["controller"]["ismc"]["d_max"]
        assert "joints" not in s and "robot" not in s and "K" not in s
        flexjoint.scenario_from_dict(s)  # a valid one-link scenario


# --------------------------------------------------------------------------------------------
# Runs: the built-in simulator, its torques replayed on MuJoCo, and the closed loop on MuJoCo


def joint_controllers(raw: dict) -> list:
    """One ``flexjoint.Controller`` per joint, as the built-in loop runs it (``run_loop``'s
    settings: the per-step checks never bound a state nor limit the torque's rate)."""
    unbounded = {"safety.policy": "zero", "safety.tau_rate_max": None, **{f"safety.max_{k}": math.inf for k in STATE_NAMES}}
    return [flexjoint.Controller(flexjoint.scenario_from_dict(joint_scenario(raw, i)).with_values(unbounded))
            for i in range(len(raw["joints"]))]


def logged(result, signal: str, n: int) -> np.ndarray:
    """A per-joint signal as an array (periods, joints)."""
    return np.column_stack([result[f"{signal}[{i}]"] for i in range(n)])


@functools.cache
def builtin_run(name: str):
    scenario = load(name).with_values({"sim.Ts": TS, "sim.T": T})
    return scenario, flexjoint.simulate(scenario, progress=False)


@functools.cache
def replay_run(name: str) -> dict:
    """The built-in run's motor torques (ZOH) and the joints' disturbances on MuJoCo, from its
    initial state: q and th at every period."""
    scenario, result = builtin_run(name)
    n = scenario.n_joints
    plant = MujocoChain(scenario.raw)
    plant.reset(*(logged(result, s, n)[0] for s in STATE_NAMES))
    tau_m, ts = logged(result, "tau_m", n), scenario.ts
    q, th = np.empty_like(tau_m), np.empty_like(tau_m)
    for k in range(len(tau_m)):
        x = plant.state()
        q[k], th[k] = x[0], x[2]
        plant.advance(k * ts, tau_m[k])
    return {"q": q, "th": th}


@functools.cache
def closed_loop_run(name: str) -> dict:
    """The chain's closed loop on MuJoCo: each joint's controller stepped from Python, in the
    core's order (read x(t_k), step, hold tau_m over the period)."""
    scenario, result = builtin_run(name)
    n = scenario.n_joints
    # Two MuJoCo steps per period: MuJoCo holds the disturbances over a step (at its midpoint),
    # the core evaluates them at each RK4 stage; at h = Ts/2 MuJoCo is within 1e-9 rad of h = Ts/4,
    # so what remains is the core's own RK4 error at Ts (docs/backends.md, "n joints").
    plant = MujocoChain(scenario.raw, substeps=MUJOCO_SUBSTEPS)
    controllers = joint_controllers(scenario.raw)
    plant.reset(*(logged(result, s, n)[0] for s in STATE_NAMES))
    steps, ts = len(result["t"]), scenario.ts
    q, th, tau_m = np.empty((steps, n)), np.empty((steps, n)), np.empty((steps, n))
    for k in range(steps):
        t = k * ts
        x = plant.state()
        q[k], th[k] = x[0], x[2]
        rows = [v.tolist() for v in x]
        tau_m[k] = [c.step(t, rows[0][i], rows[1][i], rows[2][i], rows[3][i]) for i, c in enumerate(controllers)]
        plant.advance(t, tau_m[k])
    return {"q": q, "th": th, "tau_m": tau_m}


def completed(name: str):
    scenario, result = builtin_run(name)
    if result.diverged:
        pytest.skip(f"{name} at Ts = {TS:g} s: the built-in run does not complete ({result.message()})")
    assert result.steps == round(T / TS)
    return scenario, result


@pytest.mark.parametrize("name", SCENARIOS)
def test_python_controllers_give_the_builtin_torques(name):
    # The closed loop below steps one Controller per joint: fed the built-in run's states, they
    # give its motor torques, so they are the chain's controllers (up to where a run that
    # diverges stops).
    scenario, result = builtin_run(name)
    n = scenario.n_joints
    controllers = joint_controllers(scenario.raw)
    x = [logged(result, s, n) for s in STATE_NAMES]
    tau_m = logged(result, "tau_m", n)
    for k in range(len(tau_m)):
        for i, c in enumerate(controllers):
            got = c.step(k * scenario.ts, float(x[0][k, i]), float(x[1][k, i]), float(x[2][k, i]), float(x[3][k, i]))
            assert got == pytest.approx(tau_m[k, i], rel=1e-12, abs=1e-12), f"{name}: joint {i}, t = {k * scenario.ts:g} s"


@pytest.mark.parametrize("name", SCENARIOS)
def test_mujoco_closed_loop_tracks_the_builtin_chain_over_5_s(name):
    scenario, result = completed(name)
    n = scenario.n_joints
    run = closed_loop_run(name)
    dq = np.abs(run["q"] - logged(result, "q", n)).max()
    dth = np.abs(run["th"] - logged(result, "th", n)).max()
    assert dq < LOOP_TOL and dth < LOOP_TOL, f"{name}: max |q_mujoco - q_core| = {dq:.3g} rad, max |th difference| = {dth:.3g} rad"


@pytest.mark.parametrize("name", ["two_link"])
def test_replayed_torques_give_the_builtin_trajectory_over_5_s(name):
    # Open loop: the two-link arm hangs (gravity pulls it back), so a replay does not amplify
    # the engines' differences (docs/backends.md, "n joints"). The seven-joint arm's open loop is
    # unstable (its upper arm held up against gravity): a replay drifts away from any engine.
    scenario, result = completed(name)
    n = scenario.n_joints
    run = replay_run(name)
    dq = np.abs(run["q"] - logged(result, "q", n)).max()
    dth = np.abs(run["th"] - logged(result, "th", n)).max()
    assert dq < LOOP_TOL and dth < LOOP_TOL, f"{name}: max |q_mujoco - q_core| = {dq:.3g} rad, max |th difference| = {dth:.3g} rad"


def main(names) -> None:
    print(f"Ts = {TS:g} s, T = {T:g} s; max over the run and the joints [rad]")
    print("| scenario | replay: q | replay: th | closed loop: q | closed loop: th | closed loop: tau_m [N m] |")
    print("|---|---|---|---|---|---|")
    for name in names:
        t0 = time.perf_counter()
        scenario, result = builtin_run(name)
        if result.diverged:
            print(f"| {name} | {result.message()} |")
            continue
        n = scenario.n_joints
        ref = {s: logged(result, s, n) for s in ("q", "th", "tau_m")}
        rp, cl = replay_run(name), closed_loop_run(name)
        cells = [np.abs(rp["q"] - ref["q"]).max(), np.abs(rp["th"] - ref["th"]).max(),
                 np.abs(cl["q"] - ref["q"]).max(), np.abs(cl["th"] - ref["th"]).max(), np.abs(cl["tau_m"] - ref["tau_m"]).max()]
        print(f"| {name} | " + " | ".join(f"{c:.3g}" for c in cells) + f" |  ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:] or SCENARIOS)


def test_a_joints_motor_friction_is_refused():
    from flexjoint.errors import ScenarioError

    arm = flexjoint.load_scenario(N_JOINTS / "two_link.toml").with_values({"joints[1].friction.viscous": 0.5})
    with pytest.raises(ScenarioError, match=r"joints\[1\]\.friction: the MuJoCo chain models no motor friction"):
        MujocoChain(arm.raw)
