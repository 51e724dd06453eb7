"""Robots with n flexible joints: scenarios with ``[robot]`` and ``[[joints]]`` tables, their
runs and their results (docs/scenarios.md, "n joints"; docs/theory.md, "n joints").

A chain scenario is a one-link scenario's tables (shared by every joint) plus one ``[[joints]]``
table per joint, base to tip: the joint's link and transmission, and tables that override the
shared ones for that joint only (``[joints.reference]``, ``[joints.controller.ismc]``, ...). The
core reads and checks it (``crates/flexjoint-core/src/schema/joints.rs``); errors name the joint
(``joints[1].controller.dob.cutoff = -1.0: ...``).
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .names import UNITS
from .errors import ScenarioError, SimulationDiverged

__all__ = ["ChainResult", "ChainScenario", "JOINT_SIGNAL", "is_chain", "one_link", "simulate_chain"]

#: A per-joint column of a chain's log: ``q[0]``, ``tau_m[2]``.
JOINT_SIGNAL = re.compile(r"^(\w+)\[(\d+)\]$")
#: A key of one joint's table: ``joints[1].controller.ismc.d_max``.
JOINT_KEY = re.compile(r"^joints\[(\d+)\]\.(.+)$")
#: One step of a key's path: a table or key, or a signal's term (``tau_f[0]``).
PATH_PART = re.compile(r"^(\w+)(?:\[(\d+)\])?$")


def _tables_of(raw: dict, key: str) -> tuple[dict, list[str]]:
    """The table a key starts in (the scenario's, or its joint's) and the steps of its path."""
    match = JOINT_KEY.match(key)
    node, path = raw, key
    if match:
        joints = raw.get("joints", [])
        if int(match.group(1)) >= len(joints):
            raise ScenarioError(f"{key}: there are {len(joints)} joints (joints[0] ... joints[{len(joints) - 1}])")
        node, path = joints[int(match.group(1))], match.group(2)
    return node, path.split(".")


def _step(node: Any, part: str, key: str, create: bool) -> Any:
    """The child ``part`` of ``node`` (a table, or a term of a signal's list); None if absent
    (tables are made where ``create``; a term must exist)."""
    match = PATH_PART.match(part)
    if match is None or not isinstance(node, dict):
        raise ScenarioError(f"{key}: {part!r} is not a table or a key of this scenario")
    name, index = match.group(1), match.group(2)
    if index is None:
        return node.setdefault(name, {}) if create else node.get(name)
    terms = node.get(name)
    if not isinstance(terms, list) or int(index) >= len(terms):
        if create:
            count = len(terms) if isinstance(terms, list) else 0
            raise ScenarioError(f"{key}: {name} has {count} terms here; a key can set a number of a term the scenario has")
        return None
    return terms[int(index)]


def get_key(raw: dict, key: str) -> Any:
    """The value of a dotted key (``sim.T``, ``joints[1].K``, ``disturbance.tau_f[0].amplitude``)
    in a chain's tables; None if they leave it to its default."""
    node, parts = _tables_of(raw, key)
    for part in parts:
        node = _step(node, part, key, create=False)
        if node is None:
            return None
    return node


def set_key(raw: dict, key: str, value: Any) -> None:
    """Sets a dotted key (as :func:`get_key` reads it) in a chain's tables, making its tables."""
    node, parts = _tables_of(raw, key)
    for part in parts[:-1]:
        node = _step(node, part, key, create=True)
    if not isinstance(node, dict) or PATH_PART.match(parts[-1]) is None:
        raise ScenarioError(f"{key}: not a key of this scenario")
    node[parts[-1]] = value


def one_link(scenario, what: str) -> None:
    """Raises ScenarioError if ``scenario`` is a chain: ``what`` (an API or a command) takes
    one-link scenarios only, for now."""
    if isinstance(scenario, ChainScenario):
        raise ScenarioError(f"{scenario.path or scenario.name}: {what} takes one-link scenarios; a scenario with "
                            "[[joints]] runs with flexjoint.simulate, simulate_batch, montecarlo, analyze and Controller "
                            "(flexjoint simulate, montecarlo, analyze, reproduce), for now")


def is_chain(raw: dict) -> bool:
    """Whether a scenario's tables describe a chain (it has ``[[joints]]``)."""
    return "joints" in raw


@dataclass(frozen=True)
class ChainScenario:
    """A checked chain scenario: its tables as the TOML file holds them (``raw``), and what the
    core found in them (``n_joints``, ``steps``, ``ts``)."""

    raw: dict
    path: Path | None = field(default=None, compare=False)
    n_joints: int = 0
    steps: int = 0
    ts: float = 0.0

    @classmethod
    def from_dict(cls, raw: dict, path: Path | None = None) -> "ChainScenario":
        """Checks the tables in the core (every joint, as a run would) and keeps them."""
        raw = copy.deepcopy(raw)
        try:
            info = _core.check_chain(raw)
        except ValueError as e:
            raise ScenarioError(str(e)) from None
        return cls(raw, path, info["n"], info["steps"], info["ts"])

    @property
    def substeps(self) -> int:
        return self.raw.get("sim", {}).get("substeps", 1)

    @property
    def decimate(self) -> int:
        return self.raw.get("sim", {}).get("decimate", 1)

    @property
    def name(self) -> str:
        return self.raw.get("name") or (self.path.stem if self.path else "chain")

    @property
    def description(self) -> str:
        return self.raw.get("description", "")

    def get(self, key: str) -> Any:
        """A value the file sets, by dotted path (``sim.T``, ``joints[1].K``,
        ``joints[0].disturbance.tau_f[0].amplitude``); None if the file leaves it to its default."""
        try:
            return get_key(self.raw, key)
        except ScenarioError:
            if JOINT_KEY.match(key):
                raise
            return None

    def with_values(self, values: dict[str, Any]) -> "ChainScenario":
        """A copy with some keys set, checked again: a shared key by its dotted path
        (``controller.ismc.enabled``) applies to every joint that does not override it; a
        joint's key is ``joints[i].`` and the path in its table (``joints[1].controller.ismc.d_max``)."""
        raw = copy.deepcopy(self.raw)
        for key, value in values.items():
            set_key(raw, key, value)
        return ChainScenario.from_dict(raw, self.path)

    def to_toml_dict(self) -> dict:
        return copy.deepcopy(self.raw)


@dataclass
class ChainResult:
    """A chain's run: arrays by column name (``t``, ``q[0]``, ``tau_m[2]``; ``e[i]`` = q[i] - q_d[i]),
    metrics per joint, how it ended."""

    scenario: ChainScenario
    columns: dict
    joint_metrics: list
    steps: int
    divergence: dict | None

    @property
    def n_joints(self) -> int:
        return self.scenario.n_joints

    @property
    def logged(self) -> bool:
        return bool(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        if not self.logged:
            raise LookupError(f"{self.scenario.name}: signal {name!r} needs the trajectory, and this run kept none (log=False)")
        match = JOINT_SIGNAL.match(name)
        if match and match.group(1) == "e":
            return self.e(int(match.group(2)))
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"{name!r}: no such signal; signals are t and, per joint i, "
                           f"{', '.join(s + '[i]' for s in JOINT_SIGNALS)}, e[i] (i < {self.n_joints})") from None

    def e(self, joint: int) -> np.ndarray:
        """Link tracking error of one joint, q[i] - q_d[i] (eq. 11)."""
        return self[f"q[{joint}]"] - self[f"q_d[{joint}]"]

    @property
    def diverged(self) -> bool:
        return self.divergence is not None

    def message(self) -> str:
        if self.divergence is None:
            return f"{self.scenario.name}: completed {self.steps} control periods ({self.n_joints} joints)"
        d = self.divergence
        return (f"{self.scenario.name}: diverged at t = {d['t']:.6g} s: joint {d['joint']}, {d['signal']} = {d['value']:.6g} "
                f"(limit sim.max_abs)")

    def check(self) -> "ChainResult":
        """Returns self, or raises :class:`flexjoint.SimulationDiverged` if the run stopped early."""
        if self.diverged:
            raise SimulationDiverged(self.message())
        return self

    def metrics(self) -> dict:
        """Each metric per joint: ``{"rms_e": [joint 0, joint 1, ...], ...}`` (docs/theory.md,
        section Metrics, joint by joint)."""
        return {name: [m[name] for m in self.joint_metrics] for name in self.joint_metrics[0]}

    def to_csv(self, path: str | Path, progress=None) -> Path:
        """The log as CSV with a header row ``name [unit]`` (as :meth:`SimulationResult.to_csv`)."""
        from .csvfile import write_columns

        base = r"\1"  # outside the f-string: Python < 3.12 allows no backslash inside one
        header = ",".join(f"{n} [{UNITS[JOINT_SIGNAL.sub(base, n)]}]" for n in self.columns)
        return write_columns(path, self.columns, header, progress)

    def plot(self, panels=("e", "tau_m"), path: str | Path | None = None):
        """One panel per signal, every joint in it (``e`` is the tracking error); saves to
        ``path`` if given. Returns the matplotlib Figure."""
        from .plots import plot_joints

        return plot_joints(self, panels, path)


#: The per-joint signals of the log, as the core names them.
JOINT_SIGNALS: tuple[str, ...] = tuple(_core.LOG_COLUMNS[1:])


def simulate_chain(scenario: ChainScenario, log: bool = True, report=None) -> ChainResult:
    """Runs a chain scenario in the Rust core (GIL released, in chunks: Ctrl-C raises
    ``KeyboardInterrupt``); ``report(periods_done, periods_total)`` is called after each chunk.
    :func:`flexjoint.simulate` calls this for a chain, with its progress bar."""
    try:
        raw = _core.simulate_chain(scenario.raw, log, scenario.decimate, report)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    return ChainResult(scenario, raw["columns"], raw["metrics"], raw["steps"], raw["divergence"])
