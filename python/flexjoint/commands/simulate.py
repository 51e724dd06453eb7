"""Run one scenario; write its log as CSV, a plot and its metrics.

Exits non-zero, with the time and signal, if the simulation diverges.
"""

from __future__ import annotations

from pathlib import Path

from .. import strictjson
from ..api import simulate


def add_arguments(parser):
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--out", default=None, help="output folder (default: results/<scenario name>)")


def run(args) -> int:
    result = simulate(args.scenario)
    out = Path(args.out or Path("results") / result.scenario.name)
    out.mkdir(parents=True, exist_ok=True)
    csv = result.to_csv(out / f"{result.scenario.name}.csv")
    png = out / f"{result.scenario.name}.png"
    result.plot(path=png)
    strictjson.write(out / "metrics.json", result.metrics())  # a metric that does not exist is null
    print(result.message())
    print(f"wrote {csv}, {png}, {out / 'metrics.json'}")
    result.check()
    return 0
