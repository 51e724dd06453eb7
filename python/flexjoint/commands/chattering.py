"""Print the chattering trade-off table: sign, sat and super-twisting switching at Ts = 1e-3 s
and 1e-4 s, for the proposed controller with the paper's matched disturbance and with both.

Columns: total variation of tau_m per second, RMS of tau_m above 50 Hz, RMS link error, max |sigma|.
"""

from __future__ import annotations

from ..chattering import markdown, paper_bases, tradeoff
from ..files import write_text
from ._inputs import add_set_argument, assignments, check_out_file, scenario_argument, with_assignments


def add_arguments(parser):
    parser.add_argument("scenario", nargs="?", default=None,
                        help="scenario TOML (default: the shipped scenarios/paper/proposed_matched.toml and "
                             "proposed_both.toml)")
    parser.add_argument("--out", default=None, help="also write the table to this markdown file")
    add_set_argument(parser)


def run(args) -> int:
    values = assignments(args.assignments)
    if args.scenario:
        bases = [scenario_argument(args.scenario, values)]
    else:
        bases = [with_assignments(base, values) for base in paper_bases()]
    if args.out:
        check_out_file(args.out)
    table = markdown([row for base in bases for row in tradeoff(base)])
    print(table)
    if args.out:
        write_text(args.out, table + "\n")
    return 0
