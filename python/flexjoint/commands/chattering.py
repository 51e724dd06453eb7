"""Print the chattering trade-off table: sign, sat and super-twisting switching at Ts = 1e-3 s
and 1e-4 s, for the proposed controller with the paper's matched disturbance and with both.

Columns: total variation of tau_m per second, RMS of tau_m above 50 Hz, RMS link error, max |sigma|.
"""

from __future__ import annotations

from pathlib import Path

from ..chattering import markdown, paper_bases, tradeoff
from ..scenario import load_scenario


def add_arguments(parser):
    parser.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML (default: scenarios/paper/proposed_matched.toml and proposed_both.toml)")
    parser.add_argument("--out", default=None, help="also write the table to this markdown file")


def run(args) -> int:
    bases = [load_scenario(args.scenario)] if args.scenario else paper_bases()
    table = markdown([row for base in bases for row in tradeoff(base)])
    print(table)
    if args.out:
        Path(args.out).write_text(table + "\n")
    return 0
