"""Reproduce the paper's Section IV: Figs. 3-8, metrics.json, REPORT.md with the claim verdicts.

Runs every scenario in scenarios/paper (shipped with the package) with the printed motor law
(eq. 27) and the matched law, the tuned presets of scenarios/tuned (their figures in OUT/tuned),
and the Monte Carlo robustness study of scenarios/robustness.
"""

from __future__ import annotations

from pathlib import Path

from ..claims import FAILS
from ..reproduce import COLUMNS, missing_readme_markers, reproduce
from ._inputs import InputError, check_out_folder, non_negative_int


def add_arguments(parser):
    parser.add_argument("--out", default="results/paper", help="output folder (default: results/paper)")
    parser.add_argument("--readme", default=None, metavar="README.md",
                        help="also refresh this README's verdict and robustness tables and docs/figures "
                             "(and docs/figures/tuned) beside it")
    parser.add_argument("--mc-runs", type=non_negative_int, default=1000,
                        help="Monte Carlo runs per controller for the robustness section (default 1000; 0 skips it)")


def run(args) -> int:
    out = check_out_folder(args.out)
    readme = Path(args.readme) if args.readme else None
    if readme is not None:
        _check_readme(readme, robustness=args.mc_runs > 0)
    verdicts = reproduce(out, readme, mc_runs=args.mc_runs)
    for column, vs in verdicts.items():
        print(f"{COLUMNS[column]}: " + ", ".join(f"{v.claim} {v.verdict}" for v in vs))
    held = sum(v.verdict != FAILS for vs in verdicts.values() for v in vs)
    print(f"{held} of {sum(len(vs) for vs in verdicts.values())} claim verdicts hold (fully or with conditions)")
    return 0


def _check_readme(readme: Path, robustness: bool) -> None:
    if not readme.is_file():
        raise InputError(f"--readme {readme}: no such file")
    missing = missing_readme_markers(readme, robustness)
    if missing:
        raise InputError(f"--readme {readme}: the markers {', '.join(missing)} are missing; "
                         "the tables are written between them")
    check_out_folder(readme.parent / "docs" / "figures", "--readme (its docs/figures)")
