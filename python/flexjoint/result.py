"""The result of one simulation: labelled arrays, metrics, divergence, plots, CSV."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SimulationDiverged
from .names import METRIC_DOCS, UNITS
from .plots import plot_result
from .scenario import Scenario

__all__ = ["METRIC_DOCS", "NoTrajectoryError", "SimulationDiverged", "SimulationResult", "UNITS"]


class NoTrajectoryError(LookupError):
    """A signal, plot or CSV was asked of a run that kept no trajectory (``simulate(..., log=False)``)."""


@dataclass
class SimulationResult:
    """Arrays by signal name (``result["q"]``, ``result.e``), at the control rate or decimated.

    Attributes
    ----------
    scenario : Scenario
    columns : dict[str, numpy.ndarray]
        t, q, dq, th, dth, q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat (see ``UNITS``).
    divergence : dict or None
        ``{"t", "signal", "value"}`` where the run stopped, None if it ran to the end.

    A run simulated with ``log=False`` keeps its metrics only: asking it for a signal, a plot or
    a CSV raises :class:`NoTrajectoryError`.
    """

    scenario: Scenario
    columns: dict
    _metrics: dict
    steps: int
    divergence: dict | None

    def __repr__(self) -> str:
        kept = (f"{len(self.columns['t'])} samples of {', '.join(self.columns)}" if self.logged
                else "no trajectory (log=False)")
        return f"SimulationResult({self.scenario.name!r}, {self.steps} steps, {kept}, {self._ending()})"

    def _ending(self) -> str:
        if self.divergence is None:
            return "completed"
        return f"diverged at t = {self.divergence['t']:.6g} s in {self.divergence['signal']}"

    @property
    def logged(self) -> bool:
        """True if the run kept its trajectory (``simulate(..., log=True)``, the default)."""
        return bool(self.columns)

    def _require_trajectory(self, asked: str) -> None:
        if not self.logged:
            raise NoTrajectoryError(
                f"{self.scenario.name}: {asked} needs the trajectory, and this run kept none (it was simulated "
                "with log=False; metrics() is all it has); keep one with flexjoint.simulate(scenario, log=True)")

    def __getitem__(self, name: str) -> np.ndarray:
        self._require_trajectory(f"signal {name!r}")
        if name == "e":
            return self.e
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"{name!r}: no such signal; signals are {', '.join(list(self.columns) + ['e'])}") from None

    @property
    def e(self) -> np.ndarray:
        """Link tracking error e = q - q_d (eq. 11)."""
        self._require_trajectory("signal 'e'")
        return self.columns["q"] - self.columns["q_d"]

    @property
    def diverged(self) -> bool:
        return self.divergence is not None

    def message(self) -> str:
        """One line: how the run ended."""
        if self.divergence is None:
            return f"{self.scenario.name}: completed {self.steps} control periods"
        d = self.divergence
        return (f"{self.scenario.name}: diverged at t = {d['t']:.6g} s: {d['signal']} = {d['value']:.6g} "
                f"(limit sim.max_abs = {self.scenario.get('sim.max_abs'):g})")

    def check(self) -> "SimulationResult":
        """Returns self, or raises :class:`SimulationDiverged` if the run stopped early."""
        if self.diverged:
            raise SimulationDiverged(self.message())
        return self

    def metrics(self) -> dict:
        """Metrics at the full control rate (independent of decimation); see ``METRIC_DOCS``."""
        return dict(self._metrics)

    def to_csv(self, path: str | Path, progress=None) -> Path:
        """Writes the log as CSV with a header row ``name [unit]``, a block of rows at a time
        (no copy of the log) and whole or not at all; ``progress`` as in :mod:`flexjoint.progress`."""
        from .csvfile import write_columns

        self._require_trajectory("to_csv")
        header = ",".join(f"{n} [{UNITS[n]}]" for n in self.columns)
        return write_columns(path, self.columns, header, progress)

    def plot(self, panels=("e", ("th_d", "th"), "tau_m", "sigma"), path: str | Path | None = None):
        """Signals against time, one panel per item of ``panels`` (a name, or a tuple of names
        sharing a panel); saves to ``path`` if given (creating its folder). Returns the matplotlib Figure."""
        self._require_trajectory("plot")
        return plot_result(self, panels, path)
