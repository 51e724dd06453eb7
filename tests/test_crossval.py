"""Cross-validation of the built-in simulator against SciPy's solve_ivp (rtol 1e-10).

The plant of eq. 1 is integrated by ``solve_ivp`` over each control period with the torque of
the project's ``Controller`` held (ZOH) and the disturbances evaluated wherever the adaptive
solver asks. The link angle must stay within 1e-6 rad of the core's fixed-step RK4 run.

Each period is one solve_ivp call (about 0.2 ms), so by default the check covers the first
``CROSSVAL_T`` = 2 s of every paper scenario: the step transient, the ISMC's sliding onset and
more than a full period of the 5 rad/s disturbances. ``FLEXJOINT_CROSSVAL_T=full`` checks the
whole horizon (about 20 s per scenario).
"""

import math
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexjoint
from flexjoint import _core
from flexjoint.backends.loop import run_loop

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper"
SCENARIOS = sorted(p.stem for p in PAPER.glob("*.toml"))
CROSSVAL_T = os.environ.get("FLEXJOINT_CROSSVAL_T", "2.0")


class ScipyPlant:
    """Eq. 1 integrated by solve_ivp (DOP853, rtol 1e-10, atol 1e-12) over each period."""

    def __init__(self, scenario):
        p = scenario.to_core()["plant"]  # the physical plant
        self.m, self.mgl, self.k, self.d, self.b = p["M"], p["mgl"], p["K"], p["D"], p["B"]
        self.ts = scenario.get("sim.Ts")
        self.disturbances = _core.Disturbances(scenario.to_toml_dict())

    def reset(self, x0):
        self.x = np.array(x0, dtype=float)

    def state(self):
        return self.x.copy()

    def advance(self, t, tau_m):
        def rhs(tt, x):
            tau_f, tau_ext = self.disturbances.at(tt)
            tau = self.k * (x[2] - x[0]) + self.d * (x[3] - x[1])
            return [x[1], (tau + tau_ext - self.mgl * math.sin(x[0])) / self.m,
                    x[3], (tau_m + tau_f - tau) / self.b]

        sol = solve_ivp(rhs, (t, t + self.ts), self.x, method="DOP853", rtol=1e-10, atol=1e-12)
        assert sol.success, sol.message
        self.x = sol.y[:, -1]


def _horizon(scenario):
    if CROSSVAL_T == "full":
        return scenario
    horizon = min(float(CROSSVAL_T), scenario.get("sim.T"))
    window = min(scenario.get("sim.metrics_from"), horizon / 2)  # the window must start before the end
    return scenario.with_values({"sim.T": horizon, "sim.metrics_from": window})


def test_every_paper_scenario_is_covered():
    assert {"proposed_both", "idapbc_both", "ismc_nodob_mismatched"} <= set(SCENARIOS)


@pytest.mark.parametrize("name", SCENARIOS)
def test_link_angle_matches_solve_ivp(name):
    s = _horizon(flexjoint.load_scenario(PAPER / f"{name}.toml")).with_values({"sim.decimate": 1})
    ref = run_loop(s, ScipyPlant(s)).check()
    core = flexjoint.simulate(s).check()
    assert len(core["q"]) == len(ref["q"]) == s.steps
    dq = np.abs(core["q"] - ref["q"]).max()
    assert dq < 1e-6, f"{name}: max |q_core - q_scipy| = {dq:.3g} rad"
    # The controller saw the same measurements, so it commanded the same torques.
    assert np.abs(core["th"] - ref["th"]).max() < 1e-5


def test_crossval_detects_a_disturbance_held_over_the_period():
    # The check is sharp enough to see a plausible implementation slip: holding tau_ext at its
    # value at t_k instead of evaluating it inside the period moves q by far more than 1e-6 rad.
    s = flexjoint.load_scenario(PAPER / "idapbc_mismatched.toml").with_values({"sim.T": 1.0, "sim.metrics_from": 0.5})

    class Held:
        def __init__(self, values):
            self.values = values

        def at(self, _t):
            return self.values

    class HeldPlant(ScipyPlant):
        def advance(self, t, tau_m):
            keep = self.disturbances
            self.disturbances = Held(keep.at(t))
            super().advance(t, tau_m)
            self.disturbances = keep

    held = run_loop(s, HeldPlant(s))
    core = flexjoint.simulate(s)
    assert np.abs(core["q"] - held["q"]).max() > 1e-5


def test_python_loop_metrics_equal_the_core_metrics():
    # The core's accumulator on both sides: with solve_ivp agreeing to 1e-6 rad, the metrics agree too.
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 2.5, "sim.metrics_from": 0.5})
    ref = run_loop(s, ScipyPlant(s), log=False).metrics()
    core = flexjoint.simulate(s, log=False).metrics()
    assert set(ref) == set(core)
    for key in ("rms_e", "max_e", "iae", "rms_track", "tv_th_d", "window"):
        assert ref[key] == pytest.approx(core[key], rel=1e-5), key
    for key in ("peak_tau_m", "max_sigma", "tv_tau_m"):  # switching: one flipped sign moves these a little
        assert ref[key] == pytest.approx(core[key], rel=1e-2), key
