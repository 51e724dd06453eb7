"""Linear analysis of a scenario: closed-loop poles, margins at the motor reference, disturbance gains, Bode plots.

The closed loop is linearised at its rest point (q_d when the DOB is fed the command) with the
ISMC off (docs/theory.md, "Linear analysis").
An unstable linearisation is reported first and the command exits with status 1; with
--simulate the nonlinear run (ISMC off) is then skipped, since its steady state would mean
nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis import analyze, bode_plots, has_sine_disturbance
from ..api import simulate
from ..chain import ChainScenario
from ..files import staged
from ._inputs import add_set_argument, assignments, check_out_folder, scenario_argument


def add_arguments(parser):
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--out", default=None, help="folder for the Bode plot PNG (default: results/<scenario name>)")
    add_set_argument(parser)
    parser.add_argument("--simulate", action="store_true",
                        help="also run the nonlinear simulation with the ISMC off and compare the steady-state "
                             "error amplitude with the linear prediction")


def steady_amplitude(result, omega: float, t_from: float) -> float:
    """Amplitude of the sinusoid at ``omega`` in e(t) for t >= t_from, by least squares [rad]."""
    return fitted_amplitude(result["t"], result.e, omega, t_from)


def fitted_amplitude(t: np.ndarray, e: np.ndarray, omega: float, t_from: float) -> float:
    """Amplitude of the sinusoid at ``omega`` in e(t) for t >= t_from, by least squares [rad]."""
    keep = t >= t_from
    tt, e = t[keep], e[keep]
    basis = np.column_stack([np.sin(omega * tt), np.cos(omega * tt), np.ones_like(tt)])
    coef, *_ = np.linalg.lstsq(basis, e, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


def report(name: str, a, out: Path, plot) -> bool:
    """Prints the analysis ``a``, writes its figure (``plot(a, path)``); False if the
    linearised loop is unstable (then said)."""
    for line in a.lines():
        print(line)
    png = out / f"{name}_bode.png"
    with staged(out) as stage:
        plot(a, stage / png.name)
    print(f"wrote {png}")
    if not (a.stable and a.discrete_stable):
        print(f"{name}: the linearised closed loop is UNSTABLE; nothing simulated")
        return False
    return True


def run_chain(scenario, out: Path, compare: bool) -> int:
    """A robot with n joints: the MIMO report, its plot, and with ``compare`` each joint's
    steady amplitude of e (ISMC off) against the linear prediction."""
    from ..chain_analysis import analyze_chain, chain_bode_plots, sine_phasors

    a = analyze_chain(scenario)
    if not report(scenario.name, a, out, chain_bode_plots):
        return 1
    if compare:
        omegas = sorted(sine_phasors(scenario))
        if len(omegas) != 1:
            print(f"--simulate compares one disturbance frequency; this scenario has {omegas or 'none'}")
            return 0
        result = simulate(scenario.with_values({"controller.ismc.enabled": False})).check()
        t_end = float(result["t"][-1])
        for j in range(scenario.n_joints):
            measured = fitted_amplitude(result["t"], result.e(j), omegas[0], t_end / 2)
            print(f"joint {j}: nonlinear simulation, ISMC off, t >= {t_end / 2:g} s: amplitude of e = {measured:.5g} rad; "
                  f"linear prediction {a.predicted_amplitude[j]:.5g} rad (ratio {measured / a.predicted_amplitude[j]:.4f})")
    return 0


def run(args) -> int:
    scenario = scenario_argument(args.scenario, assignments(args.assignments))
    out = check_out_folder(args.out or Path("results") / scenario.name)
    if isinstance(scenario, ChainScenario):
        return run_chain(scenario, out, args.simulate)
    a = analyze(scenario)
    if not report(scenario.name, a, out, bode_plots):
        return 1
    if args.simulate:
        omegas = list(a.gains)
        if not has_sine_disturbance(scenario):
            print("--simulate compares the steady-state amplitude under a sine disturbance; this scenario has none")
            return 0
        if len(omegas) != 1:
            print("--simulate compares one disturbance frequency; this scenario has", omegas)
            return 0
        s = scenario.with_values({"controller.ismc.enabled": False})
        result = simulate(s).check()
        t_end = s.get("sim.T")
        measured = steady_amplitude(result, omegas[0], t_end / 2)
        print(f"nonlinear simulation, ISMC off, t in [{t_end / 2:g}, {t_end:g}] s: amplitude of e = {measured:.5g} rad; "
              f"linear prediction {a.predicted_amplitude:.5g} rad (ratio {measured / a.predicted_amplitude:.4f})")
    return 0
