"""The ``flexjoint`` command. Each subcommand lives in ``flexjoint.commands.<name>`` and
provides ``add_arguments(parser)`` and ``run(args) -> int``."""

from __future__ import annotations

import argparse
import importlib
import sys

from .result import SimulationDiverged
from .scenario import ScenarioError

#: Subcommands, in the order ``flexjoint --help`` lists them.
COMMANDS = ["analyze", "chattering", "convergence", "montecarlo", "reproduce", "simulate", "tune"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flexjoint", description=__import__("flexjoint").__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        module = importlib.import_module(f"flexjoint.commands.{name}")
        p = sub.add_parser(name, help=module.__doc__.splitlines()[0], description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ScenarioError, SimulationDiverged) as e:
        print(f"flexjoint {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
