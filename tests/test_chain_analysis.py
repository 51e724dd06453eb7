"""Linear analysis of a robot with n joints (flexjoint.chain_analysis, docs/theory.md, "n joints:
linear analysis"): one joint is the one-link analysis; the linear plant is the chain's ABA
differentiated; each joint's controller is the one the chain runs; the predicted amplitudes are
the nonlinear simulation's; an unstable linearisation is a diverging run."""

import numpy as np
import pytest

import flexjoint
from flexjoint import _core
from flexjoint.analysis import gain, linearize
from flexjoint.linear_analysis import analyze
from flexjoint.chain import ChainScenario
from flexjoint.chain_analysis import (ChainAnalysis, dynamics_at, frequency_response, block, joint_one_link,
                                      linear_parts, linear_plant, linearize_chain)
from flexjoint.cli import main
from flexjoint.commands.analyze import fitted_amplitude
from flexjoint.shipped import shipped_scenarios

from conftest import one_joint_chain

N_JOINTS = shipped_scenarios("n_joints")
PAPER = shipped_scenarios("paper") / "proposed_both.toml"


@pytest.fixture(scope="module")
def two_link() -> ChainScenario:
    return flexjoint.load_scenario(N_JOINTS / "two_link.toml")


@pytest.mark.parametrize("friction", [None, {"viscous": 0.4, "coulomb": 2.0, "speed": 0.1}])
def test_one_joint_is_the_one_link_analysis(friction):
    one_link = flexjoint.load_scenario(PAPER)
    if friction:  # its slope at rest, 0.4 + 2.0/0.1 N m s/rad, adds to the motor's damping
        one_link = one_link.with_values({f"friction.{k}": v for k, v in friction.items()})
    chain = one_joint_chain(one_link)
    for discrete in (False, True):
        single = np.sort_complex(np.linalg.eigvals(np.asarray(linearize(one_link, discrete).A)))
        robot = np.sort_complex(np.linalg.eigvals(np.asarray(linearize_chain(chain, discrete).A)))
        np.testing.assert_allclose(robot, single, rtol=1e-7, atol=1e-9)
    a, sys = analyze(chain), linearize(one_link)
    assert isinstance(a, ChainAnalysis)
    for inp in ("tau_ext", "tau_f"):
        assert a.gains[5.0][inp][0, 0] == pytest.approx(gain(sys, inp, "e", 5.0), rel=1e-6)
    # Both of the paper's disturbances are sines at 5 rad/s and phase 0: their phasors add.
    tau_f, tau_ext = (one_link.get(f"disturbance.{k}")[0]["amplitude"] for k in ("tau_f", "tau_ext"))
    exact = abs(gain(sys, "tau_f", "e", 5.0) * tau_f + gain(sys, "tau_ext", "e", 5.0) * tau_ext)
    assert a.predicted_amplitude[0] == pytest.approx(exact, rel=1e-6)


def test_the_linear_plant_is_the_chains_forward_dynamics_differentiated(two_link):
    """T-eq. 72 against central differences of the core's ABA at the rest point."""
    n = two_link.n_joints
    k = np.array([j["K"] for j in two_link.raw["joints"]])
    d = np.array([j["D"] for j in two_link.raw["joints"]])
    q = np.array([0.3, 0.2])
    th = q + dynamics_at(two_link, q)["g"] / k  # links at rest against gravity
    x0 = np.concatenate([q, np.zeros(n), th, np.zeros(n)])
    robot = {"joints": two_link.raw["joints"], "gravity": two_link.raw["robot"]["gravity"]}

    def ddq(x):
        q, dq, th, dth = np.split(x, 4)
        tau = k * (th - q) + d * (dth - dq)
        return _core.chain_dynamics(robot, list(q), list(dq), [0.0] * n, list(tau))["aba"]

    a, _ = linear_plant(two_link, q)
    h = 1e-6
    for c in range(4 * n):
        step = np.zeros(4 * n)
        step[c] = h
        column = (ddq(x0 + step) - ddq(x0 - step)) / (2 * h)
        np.testing.assert_allclose(a[n:2 * n, c], column, rtol=1e-6, atol=1e-6)


def test_each_joints_controller_is_the_one_the_chain_runs(two_link):
    robot = flexjoint.Controller(two_link)
    singles = [flexjoint.Controller(joint_one_link(two_link, j)) for j in range(2)]
    rng = np.random.default_rng(4)
    for k in range(200):
        x = rng.uniform(-0.5, 0.5, (4, 2))
        t = k * two_link.ts
        torques = robot.step(t, x)
        for j, single in enumerate(singles):
            assert single.step(t, *x[:, j]) == torques[j], f"joint {j}, period {k}"


def test_the_predicted_amplitudes_are_the_simulations(two_link):
    a = analyze(two_link)
    assert a.stable and a.discrete_stable
    run = flexjoint.simulate(two_link.with_values({"controller.ismc.enabled": False, "sim.T": 10.0})).check()
    for j in range(2):
        measured = fitted_amplitude(run["t"], run.e(j), 5.0, 6.0)
        # What is left is the chain's nonlinearity over the 20 mrad swing (and ~1e-3 of sampling).
        assert measured == pytest.approx(a.predicted_amplitude[j], rel=0.03), f"joint {j}"


def test_the_gains_are_the_closed_loops_frequency_response(two_link):
    a = analyze(two_link)
    sys = a.closed_loop
    w = 5.0
    h = frequency_response(sys, w)
    e_row = sys.output_labels.index("e[1]")
    ext_col = sys.input_labels.index("tau_ext[0]")
    assert a.gains[w]["tau_ext"][1, 0] == h[e_row, ext_col]
    np.testing.assert_array_equal(block(sys, h, "tau_f", "e"), a.gains[w]["tau_f"])
    # e/tau_ext at DC is zero: the DOB fed the command is an integrator (T-eq. 73).
    assert np.max(np.abs(block(sys, frequency_response(sys, 1e-6), "tau_ext", "e"))) < 1e-6


def test_an_unstable_linearisation_is_a_diverging_run(two_link):
    # A stiff link PD: the sampled loop's spectral radius is about 1.008, a growth of 0.8 % a period.
    unstable = two_link.with_values({"controller.link.kp": 20.0, "controller.ismc.enabled": False})
    a = analyze(unstable)
    assert not a.stable and not a.discrete_stable and a.predicted_amplitude is None
    assert "UNSTABLE" in a.lines()[0]
    run = flexjoint.simulate(unstable.with_values({"sim.max_abs": 1e4}), log=False)
    assert run.diverged and run.divergence["t"] < 2.0


def test_the_rest_point_of_stiff_controllers_solves_its_equations():
    # Gains the tuner meets: the controllers' realisations have coefficients from 1 to 1e15.
    arm = flexjoint.load_scenario(N_JOINTS / "seven_joint.toml")
    stiff = arm.with_values({f"joints[{j}].controller.{key}": value for j in range(7)
                             for key, value in (("idapbc.Kp", 1e6), ("idapbc.r4", 1e4), ("dob.cutoff", 600.0))})
    rest = linear_parts(stiff).rest
    # T-eq. 73 with the disturbances' steady parts zero (sines only): K (th - q) = g(q), q = q_d.
    k = np.array([stiff.get(f"joints[{j}].K") for j in range(7)])
    g = dynamics_at(stiff, rest["q"])["g"]
    np.testing.assert_allclose(k * (rest["th"] - rest["q"]), g, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(rest["q"], rest["q_d"], rtol=0, atol=1e-12)


def test_the_command_reports_and_plots_a_robot(two_link, tmp_path, capsys):
    assert main(["analyze", str(N_JOINTS / "two_link.toml"), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "2 joints, closed loop linearised at rest, ISMC off: STABLE" in printed
    assert "min sigma(I + L)" in printed and "joint 1: gain margin" in printed
    assert (tmp_path / "two_link_bode.png").stat().st_size > 10_000
