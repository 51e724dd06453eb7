"""Tune the gains of a scenario and certify them: worst case over a box of plant parameters.

Searches the free gains (default: the motor law's, the link PD, the DOB order and cut-off) with
seeded differential evolution on the linearised sampled-data loop at the corners of a +-BOX box
of M, mgl, K, D, B; requires stability with a decay margin, disk margins at the motor input and
the motor reference, and a noise torque within the actuator limit; then verifies the best
candidates on a grid inside the box and in nonlinear simulation at every corner, and runs a
Monte Carlo over the box. Writes the tuned scenario, certificate.json and bode.png
(docs/tuning.md). Ctrl-C during the search keeps the best candidate so far.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..certificate import tune, write
from ..scenario import as_scenario
from ..tuning import Settings


def add_arguments(parser):
    parser.add_argument("scenario", help="scenario TOML file: plant, disturbances, Ts, actuator limit, sensor")
    parser.add_argument("--out", default=None, help="output folder (default: results/tune/<scenario name>)")
    parser.add_argument("--free", action="append", default=None, metavar="KEY",
                        help="a gain to tune (repeatable; default: motor law, link PD, DOB order and cut-off)")
    parser.add_argument("--seed", type=int, default=0, help="optimiser seed (default 0)")
    parser.add_argument("--box", type=float, default=0.2, help="half-width of the plant box, relative (default 0.2)")
    parser.add_argument("--disk-margin", type=float, default=0.5, help="least disk margin at tau_m and th_d (0.5)")
    parser.add_argument("--decay", type=float, default=1.0, help="least decay rate of every pole [1/s] (default 1)")
    parser.add_argument("--maxiter", type=int, default=30, help="generations of the search (default 30)")
    parser.add_argument("--popsize", type=int, default=8, help="population per free gain (default 8)")
    parser.add_argument("--mc-runs", type=int, default=1000, help="Monte Carlo runs over the box (0 skips)")


def run(args) -> int:
    scenario = as_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("results") / "tune" / scenario.name
    if out.exists() and not out.is_dir():
        print(f"flexjoint tune: error: --out {out} exists and is not a folder", file=sys.stderr)
        return 2
    settings = Settings(free=tuple(args.free or ()), box=args.box, disk_margin=args.disk_margin, decay=args.decay,
                        seed=args.seed, maxiter=args.maxiter, popsize=args.popsize)
    start = time.monotonic()
    result = tune(scenario, settings, mc_runs=args.mc_runs,
                  progress=lambda text: print(f"[{time.monotonic() - start:6.1f} s] {text}", file=sys.stderr))
    for path in write(result, out):
        print(f"wrote {path}")
    c = result.certificate
    print(f"gains: " + ", ".join(f"{k} = {v:.6g}" for k, v in c["gains"].items()))
    print(f"worst corner: predicted amplitude {c['objective']['worst_amplitude']:.3g} rad, nonlinear RMS e "
          f"{c['nonlinear']['worst_rms_e']:.3g} rad; min disk margins {c['corners']['min_disk_margin_tau_m']:.3g} "
          f"(tau_m), {c['corners']['min_disk_margin_th_d']:.3g} (th_d)")
    if c["search"]["interrupted"]:
        print("search interrupted: the best candidate so far was verified and written")
        return 130
    return 0
