"""Run one scenario; write its log as CSV, a plot and its metrics.

Exits with status 3, with the time and signal, if the simulation diverges. A long run and a
large CSV show a progress bar on a terminal; the CSV is written a block of rows at a time, so a
long log needs no second copy in memory, and the files appear only once all are written.
"""

from __future__ import annotations

from pathlib import Path

from .. import strictjson
from ..api import simulate
from ..files import staged
from ._inputs import add_set_argument, assignments, check_out_folder, positive_int, scenario_argument


def add_arguments(parser):
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--out", default=None, help="output folder (default: results/<scenario name>)")
    add_set_argument(parser)
    parser.add_argument("--decimate", type=positive_int, default=None, metavar="N",
                        help="log every N-th control period (sets sim.decimate; the metrics use every period)")
    parser.add_argument("--no-csv", action="store_true", help="do not write the log as CSV")


def run(args) -> int:
    values = assignments(args.assignments)
    if args.decimate is not None:
        values["sim.decimate"] = args.decimate
    scenario = scenario_argument(args.scenario, values)
    out = check_out_folder(args.out or Path("results") / scenario.name)
    result = simulate(scenario)
    name = scenario.name
    with staged(out) as stage:
        written = [] if args.no_csv else [result.to_csv(stage / f"{name}.csv")]
        written.append(stage / f"{name}.png")
        result.plot(path=written[-1])
        written.append(stage / "metrics.json")
        strictjson.write(written[-1], result.metrics())  # a metric that does not exist is null
    print(result.message())
    print("wrote " + ", ".join(str(out / p.name) for p in written))
    result.check()
    return 0
