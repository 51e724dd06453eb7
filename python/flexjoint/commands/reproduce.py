"""Reproduce the paper's Section IV: Figs. 3-8, metrics.json, REPORT.md with the claim verdicts.

Runs every scenario in scenarios/paper with the printed motor law (eq. 27) and the matched law,
and the tuned presets of scenarios/tuned (their figures in OUT/tuned).
"""

from __future__ import annotations

from pathlib import Path

from ..claims import FAILS
from ..reproduce import COLUMNS, reproduce


def add_arguments(parser):
    parser.add_argument("--out", default="results/paper", help="output folder (default: results/paper)")
    parser.add_argument("--readme", default=None, metavar="README.md",
                        help="also refresh this README's verdict and robustness tables and docs/figures "
                             "(and docs/figures/tuned) beside it")
    parser.add_argument("--mc-runs", type=int, default=1000,
                        help="Monte Carlo runs per controller for the robustness section (default 1000; 0 skips it)")


def run(args) -> int:
    verdicts = reproduce(Path(args.out), Path(args.readme) if args.readme else None, mc_runs=args.mc_runs)
    for column, vs in verdicts.items():
        print(f"{COLUMNS[column]}: " + ", ".join(f"{v.claim} {v.verdict}" for v in vs))
    held = sum(v.verdict != FAILS for vs in verdicts.values() for v in vs)
    print(f"{held} of {sum(len(vs) for vs in verdicts.values())} claim verdicts hold (fully or with conditions)")
    return 0
