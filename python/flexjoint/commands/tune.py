"""Tune the gains of a scenario and certify them: worst case over a box of plant parameters.

Searches the free gains (default: the motor law's, the link PD, the DOB order and cut-off) with
seeded differential evolution on the linearised sampled-data loop at the corners of a +-BOX box
of M, mgl, K, D, B; requires stability with a decay margin, disk margins at the motor input and
the motor reference, and a noise torque within the actuator limit; then verifies the best
candidates on a grid inside the box and in nonlinear simulation at every corner, and runs a
Monte Carlo over the box. A robot ([[joints]]) is searched joint by joint and verified whole,
at the corners of a box of every joint's K, D, B and link mass, with each loop's disk margin
taken with the other loops closed. Writes the tuned scenario, certificate.json and bode.png
(docs/tuning.md). Ctrl-C during the search keeps the best candidate so far.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..certificate import TuningFailed, tune, write
from ..files import staged
from ..tuning import Settings
from ._exit import EXIT_INTERRUPTED, EXIT_UNSTABLE
from ._inputs import add_set_argument, assignments, check_out_folder, non_negative_int, positive_int, scenario_argument


def add_arguments(parser):
    parser.add_argument("scenario", help="scenario TOML file: plant, disturbances, Ts, actuator limit, sensor")
    add_set_argument(parser)
    parser.add_argument("--out", default=None, help="output folder (default: results/tune/<scenario name>)")
    parser.add_argument("--free", action="append", default=None, metavar="KEY",
                        help="a gain to tune (repeatable; default: motor law, link PD, DOB order and cut-off; for a robot, every joint's, without the DOB order)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="optimiser seed (default 0)")
    parser.add_argument("--box", type=float, default=0.2, help="half-width of the plant box, relative (default 0.2)")
    parser.add_argument("--disk-margin", type=float, default=0.5, help="least disk margin at tau_m and th_d (0.5)")
    parser.add_argument("--multiloop-disk-margin", type=float, default=0.0,
                        help="robots: least disk margin with every joint's loop perturbed at once (default 0: reported, not required)")
    parser.add_argument("--decay", type=float, default=1.0, help="least decay rate of every pole [1/s] (default 1)")
    parser.add_argument("--maxiter", type=positive_int, default=30, help="generations of the search (default 30)")
    parser.add_argument("--popsize", type=positive_int, default=8, help="population per free gain (default 8)")
    parser.add_argument("--mc-runs", type=non_negative_int, default=1000, help="Monte Carlo runs over the box (0 skips)")


def run(args) -> int:
    scenario = scenario_argument(args.scenario, assignments(args.assignments))
    out = check_out_folder(args.out or Path("results") / "tune" / scenario.name)
    settings = Settings(free=tuple(args.free or ()), box=args.box, disk_margin=args.disk_margin,
                        multiloop_disk_margin=args.multiloop_disk_margin, decay=args.decay,
                        seed=args.seed, maxiter=args.maxiter, popsize=args.popsize)
    settings.check()
    start = time.monotonic()
    try:
        result = tune(scenario, settings, mc_runs=args.mc_runs,
                      progress=lambda text: print(f"[{time.monotonic() - start:6.1f} s] {text}", file=sys.stderr))
    except TuningFailed as e:
        print(f"flexjoint tune: {e}", file=sys.stderr)
        return EXIT_UNSTABLE
    with staged(out) as stage:
        written = [out / p.name for p in write(result, stage)]
    for path in written:
        print(f"wrote {path}")
    for line in result.summary():
        print(line)
    if result.certificate["search"]["interrupted"]:
        print("search interrupted: the best candidate so far was verified and written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0
