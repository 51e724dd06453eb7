"""What the subcommands share: the scenario argument with its ``--set`` changes, and the checks
of output paths, all made before any computing starts so that a typo costs no time."""

from __future__ import annotations

import argparse
import os
import tomllib
from pathlib import Path

from ..scenario import Scenario, ScenarioError, load_scenario


class InputError(ValueError):
    """A command-line argument that cannot be used (a path, a --set item)."""


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", dest="assignments", action="append", default=[], metavar="KEY=VALUE",
                        help="change a scenario key before running, e.g. --set plant.K=150 --set "
                             "controller.ismc.switching=sat (repeatable; keys as in docs/scenarios.md, "
                             "VALUE a TOML value, or else taken as text)")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _int_at_least(text, 1)


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _int_at_least(text, 0)


def _int_at_least(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed values are integers >= {low}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"{value}: allowed values are integers >= {low}")
    return value


def parse_assignment(item: str) -> tuple[str, object]:
    """``KEY=VALUE`` -> (key, value): VALUE read as a TOML value (150, 1e-4, true, "x",
    [1, 2], {kind = "step"}), or, if it is not one, as the text itself (sat)."""
    key, sep, text = item.partition("=")
    key, text = key.strip(), text.strip()
    if not sep or not key:
        raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. --set plant.K=150")
    try:
        parsed = tomllib.loads(f"value = {text}")
    except tomllib.TOMLDecodeError:
        return key, text
    if set(parsed) != {"value"}:  # the text held a newline and more keys
        raise InputError(f"--set {item!r}: VALUE must be one TOML value")
    return key, parsed["value"]


def assignments(items: list[str]) -> dict:
    """The ``--set`` items as {key: value}; a key given twice keeps its last value."""
    return dict(parse_assignment(item) for item in items)


def with_assignments(scenario: Scenario, values: dict) -> Scenario:
    """``scenario`` with the ``--set`` values, validated like the file's own."""
    if not values:
        return scenario
    try:
        return scenario.with_values(values)
    except ScenarioError as e:
        raise ScenarioError(f"{scenario.path or scenario.name}: --set: {e}") from None


def scenario_argument(path: str, values: dict | None = None) -> Scenario:
    """The scenario file at ``path`` (validated) with the ``--set`` ``values``."""
    return with_assignments(load_scenario(path), values or {})


def check_out_folder(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a folder to write into: an existing folder, or one that can be made, since the
    nearest existing folder above it is writable and nothing on the way is a file."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise InputError(f"{option} {path}: exists and is not a folder")
        _check_writable(path, f"{option} {path}")
        return path
    above = next(p for p in path.absolute().parents if p.exists())
    if not above.is_dir():
        raise InputError(f"{option} {path}: {above} is a file, not a folder")
    _check_writable(above, f"{option} {path}: cannot be made in {above}")
    return path


def check_out_file(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a file to write (or replace): not a folder, in a folder that is or can be made."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path}: is a folder; give the name of a file")
    check_out_folder(path.parent, option)
    return path


def _check_writable(folder: Path, what: str) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{what}: the folder is not writable")
