"""The ``flexjoint`` command. Each subcommand lives in ``flexjoint.commands.<name>`` and
provides ``add_arguments(parser)`` and ``run(args) -> int``."""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib import metadata

from .commands._exit import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_OK, EXIT_UNSTABLE
from .commands._inputs import InputError
from .result import SimulationDiverged
from .scenario import ScenarioError

#: Subcommands, in the order ``flexjoint --help`` lists them.
COMMANDS = ["analyze", "chattering", "convergence", "montecarlo", "reproduce", "simulate", "tune"]

EPILOG = f"""\
exit status:
  {EXIT_OK}    success
  {EXIT_UNSTABLE}    analyze: the linearised closed loop is unstable; tune: no candidate passed the verification
  {EXIT_BAD_INPUT}    bad input: an argument, a scenario file, an output path (all checked before
       any computing starts), or a file that cannot be read or written
  {EXIT_DIVERGED}    a simulation diverged; the message says when and in which signal
  {EXIT_INTERRUPTED}  interrupted (Ctrl-C); no half-written file is left behind
"""


def version() -> str:
    """The installed package's version (the source tree's when it is not installed)."""
    try:
        return metadata.version("flexjoint")
    except metadata.PackageNotFoundError:
        from . import __version__

        return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flexjoint", description=__import__("flexjoint").__doc__.splitlines()[0],
                                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"flexjoint {version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        module = importlib.import_module(f"flexjoint.commands.{name}")
        p = sub.add_parser(name, help=module.__doc__.splitlines()[0], description=module.__doc__, epilog=EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ScenarioError, InputError) as e:
        return _fail(args, e, EXIT_BAD_INPUT)
    except OSError as e:
        return _fail(args, _os_error_text(e), EXIT_BAD_INPUT)
    except UnicodeDecodeError as e:
        return _fail(args, f"a file is not UTF-8 text: {e}", EXIT_BAD_INPUT)
    except SimulationDiverged as e:
        return _fail(args, e, EXIT_DIVERGED)
    except KeyboardInterrupt:
        print(f"flexjoint {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _fail(args, message, status: int) -> int:
    print(f"flexjoint {args.command}: error: {message}", file=sys.stderr)
    return status


def _os_error_text(e: OSError) -> str:
    """``path: reason`` rather than ``[Errno 21] Is a directory: 'path'``."""
    if e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror}"
    return str(e)


if __name__ == "__main__":
    sys.exit(main())
