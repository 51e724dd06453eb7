"""The MuJoCo plant backend (flexjoint.backends.mujoco, docs/backends.md) against eq. 1 and
against the built-in simulator."""

from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint import _core
from flexjoint.names import METRIC_NAMES

mujoco = pytest.importorskip("mujoco")

from flexjoint.backends.mujoco import MujocoPlant  # noqa: E402

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper"
SCENARIOS = sorted(p.stem for p in PAPER.glob("*.toml"))


def test_mujoco_model_has_the_dynamics_of_eq_1():
    # qacc from MuJoCo at random states, torques and disturbances equals eq. 1.
    rng = np.random.default_rng(7)
    plant = {"preset": "paper", "M": 0.7, "mgl": 12.0, "K": 250.0, "D": 2.5, "B": 0.3}
    s = flexjoint.scenario_from_dict({"plant": plant})
    mp = MujocoPlant(s)
    m, d = mp.model, mp.data
    for _ in range(50):
        q, dq, th, dth, tau_m, tau_f, tau_ext = rng.uniform(-3, 3, 7) * [1, 1, 1, 1, 50, 20, 20]
        mp.reset([q, dq, th, dth])
        d.ctrl[0] = tau_m
        d.qfrc_applied[mp._motor], d.qfrc_applied[mp._link] = tau_f, tau_ext
        mujoco.mj_forward(m, d)
        tau = plant["K"] * (th - q) + plant["D"] * (dth - dq)
        want_link = (tau + tau_ext - plant["mgl"] * np.sin(q)) / plant["M"]
        want_motor = (tau_m + tau_f - tau) / plant["B"]
        assert d.qacc[mp._link] == pytest.approx(want_link, rel=1e-9, abs=1e-9)
        assert d.qacc[mp._motor] == pytest.approx(want_motor, rel=1e-9, abs=1e-9)
        assert np.allclose(mp.state(), [q, dq, th, dth])


def test_mujoco_gravity_comes_from_the_link_body():
    s = flexjoint.scenario_from_dict({})
    mp = MujocoPlant(s)
    body = mujoco.mj_name2id(mp.model, mujoco.mjtObj.mjOBJ_BODY, "link")
    mass, com = mp.model.body_mass[body], mp.model.body_ipos[body]
    assert mass * 9.81 * abs(com[2]) == pytest.approx(41.16, rel=1e-12)
    assert np.linalg.norm(mp.model.body_ipos[mujoco.mj_name2id(mp.model, mujoco.mjtObj.mjOBJ_BODY, "rotor")]) == 0


@pytest.mark.parametrize("name", SCENARIOS)
def test_mujoco_backend_tracks_builtin_simulator_over_10_s(name):
    s = flexjoint.load_scenario(PAPER / f"{name}.toml")
    assert s.get("sim.T") == 10.0
    core = flexjoint.simulate(s).check()
    mj = flexjoint.simulate(s.with_values({"sim.backend": "mujoco"})).check()
    assert list(mj.columns) == list(core.columns)
    assert len(mj["q"]) == len(core["q"])
    diff = np.abs(mj["q"] - core["q"]).max()
    assert diff < 1e-3, f"{name}: max |q_mujoco - q_core| = {diff:.3g} rad"
    # Every metric, by the same accumulator: they differ only as much as the trajectories do
    # (docs/backends.md; measured at most 5e-12 relative without disturbances, 5e-5 with them,
    # in proposed_matched's one flipped switching decision), and the window is the same count
    # of periods.
    rel = 1e-10 if name.endswith("_none") else 5e-4
    for key in METRIC_NAMES:
        assert mj.metrics()[key] == pytest.approx(core.metrics()[key], rel=rel, abs=1e-12), key
    assert mj.metrics()["window"] == core.metrics()["window"]


def test_mujoco_metrics_are_the_core_metrics_of_its_trajectory():
    # The backend's metrics are the core's accumulator over every period of its own run, bit
    # for bit: fed the undecimated log as a block, it gives the same numbers.
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values(
        {"sim.T": 1.0, "sim.metrics_from": 0.4, "sim.decimate": 1, "sim.backend": "mujoco"})
    mj = flexjoint.simulate(s).check()
    block = _core.Metrics(0.4, s.get("sim.Ts"))
    block.record_columns(mj.columns)
    for key in METRIC_NAMES:
        assert np.float64(block.summary()[key]).view(np.uint64) == np.float64(mj.metrics()[key]).view(np.uint64), key


def test_mujoco_backend_reports_divergence_like_the_core():
    s = flexjoint.load_scenario(PAPER / "idapbc_none.toml").with_values({"controller.link.kp": 5.0, "sim.T": 5.0})
    core = flexjoint.simulate(s)
    mj = flexjoint.simulate(s.with_values({"sim.backend": "mujoco"}))
    assert core.diverged and mj.diverged
    assert mj.divergence["signal"] == core.divergence["signal"]
    assert mj.divergence["t"] == pytest.approx(core.divergence["t"], abs=0.05)
    assert mj.steps == len(mj["q"])


def test_mujoco_backend_honours_decimate_and_substeps():
    s = flexjoint.load_scenario(PAPER / "proposed_matched.toml").with_values(
        {"sim.T": 0.5, "sim.metrics_from": 0.25, "sim.decimate": 10, "sim.substeps": 4, "sim.backend": "mujoco"})
    r = flexjoint.simulate(s)
    assert len(r["t"]) == 500 and r["t"][1] == pytest.approx(10 * s.get("sim.Ts"))
    assert MujocoPlant(s).model.opt.timestep == pytest.approx(s.get("sim.Ts") / 4)
    core = flexjoint.simulate(s.with_values({"sim.backend": "builtin"}))
    assert np.abs(r["q"] - core["q"]).max() < 1e-6


def _needs(*tables):
    from flexjoint.scenario import SCHEMA

    missing = [t for t in tables if t not in SCHEMA]
    if missing:
        pytest.skip(f"no {', '.join(missing)} table in this scenario schema")


def test_mujoco_backend_follows_mismatch_and_viscous_friction():
    _needs("mismatch", "friction")
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values(
        {"mismatch.K": 1.2, "mismatch.B": 0.9, "friction.viscous": 0.5, "sim.T": 2.0, "sim.metrics_from": 1.0})
    core = flexjoint.simulate(s).check()
    mj = flexjoint.simulate(s.with_values({"sim.backend": "mujoco"})).check()
    assert np.abs(mj["q"] - core["q"]).max() < 1e-6
    nominal = flexjoint.simulate(flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 2.0, "sim.metrics_from": 1.0}))
    assert np.abs(nominal["q"] - core["q"]).max() > 1e-4  # the mismatch and friction do act


def test_mujoco_backend_refuses_what_it_does_not_model():
    _needs("sensor", "friction")
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.backend": "mujoco", "sim.T": 0.1, "sim.metrics_from": 0.05})
    with pytest.raises(flexjoint.ScenarioError, match="sensor"):
        flexjoint.simulate(s.with_values({"sensor.noise_q": 1e-4}))
    with pytest.raises(flexjoint.ScenarioError, match="friction.coulomb"):
        flexjoint.simulate(s.with_values({"friction.coulomb": 1.0}))


def test_mujoco_reset_on_bad_acceleration_is_reported_as_divergence():
    # With a huge max_abs the states grow until MuJoCo meets an acceleration beyond mjMAXVAL and
    # resets itself to the initial state; that must end the run as diverged, not restart it.
    s = flexjoint.load_scenario(PAPER / "idapbc_none.toml").with_values(
        {"controller.link.kp": 5.0, "sim.T": 10.0, "sim.max_abs": 1e300, "sim.backend": "mujoco"})
    r = flexjoint.simulate(s)
    assert r.diverged
    assert np.isnan(r.divergence["value"]) or abs(r.divergence["value"]) > 1e6
