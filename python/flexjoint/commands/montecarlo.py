"""Monte Carlo study of a scenario's [montecarlo] declaration on the batch engine.

Prints the share of runs that stay bounded and meet the error bound and the percentiles of RMS
error and peak torque; writes summary.json, histogram.png and the worst runs as scenario files
that `flexjoint simulate` replays exactly.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .. import strictjson
from ..files import staged
from ..montecarlo import histogram, montecarlo, summary_markdown, write_worst
from ._exit import EXIT_INTERRUPTED
from ._inputs import (add_set_argument, assignments, check_out_folder, non_negative_int, positive_int,
                      scenario_argument)


def add_arguments(parser):
    parser.add_argument("scenario", help="scenario TOML with a [montecarlo] table")
    parser.add_argument("--n", type=positive_int, default=1000, help="number of runs (default 1000)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="seed of the draws (default 0)")
    parser.add_argument("--out", default=None, help="output folder (default: results/montecarlo/<scenario name>)")
    add_set_argument(parser)


def run(args) -> int:
    scenario = scenario_argument(args.scenario, assignments(args.assignments))
    out = check_out_folder(args.out or Path("results") / "montecarlo" / scenario.name)
    result = montecarlo(scenario, args.n, args.seed)
    if result.batch.interrupted:
        print(f"flexjoint montecarlo: interrupted after {result.batch.n_completed} of {args.n} runs; nothing written",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = result.summary()
    with staged(out) as stage:
        worst = [out / p.relative_to(stage) for p in write_worst(result, stage / "worst")]
        summary["worst_runs"] = [{"run": i, "rms_e": float(result.per_run("rms_e")[i]),
                                  "diverged": bool(result.batch["diverged"][i]), "scenario": str(p)}
                                 for i, p in zip(result.worst(), worst)]
        summary["seed"] = args.seed
        strictjson.write(stage / "summary.json", summary)  # percentiles of no bounded runs are null
        histogram({scenario.name: result}, stage / "histogram.png")
    print(summary_markdown({scenario.name: result}))
    print("\nworst runs (replay with `flexjoint simulate FILE`):")
    for row in summary["worst_runs"]:
        status = "diverged" if row["diverged"] else f"RMS e = {row['rms_e']:.4g} rad"
        print(f"  run {row['run']}: {status}: {row['scenario']}")
    print(f"wrote {out / 'summary.json'}, {out / 'histogram.png'}")
    return 0
