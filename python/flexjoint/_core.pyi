"""Type stubs of the compiled module ``flexjoint._core`` (crates/flexjoint-py): thin bindings of
the Rust core. The Python API (``flexjoint.simulate``, ``flexjoint.Controller``, ...) validates
scenarios and arguments before calling these; ``make test`` checks the stubs against the module
with ``python -m mypy.stubtest flexjoint._core``."""

from collections.abc import Callable, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = ["simulate", "CoreController", "BatchJob", "schema", "check_scenario", "describe_run", "number_kind", "run_parts", "_elementary"]

def schema() -> dict[str, Any]:
    """The scenario schema of the core: ``keys`` (path, kind, default, allowed, choices, doc,
    front_end, overridable), ``terms``, ``law_keys``, ``presets``, ``grid_keys``."""

def check_scenario(scenario: dict[str, Any]) -> None:
    """Checks a scenario (nested tables, as its TOML file); ValueError naming the key."""

def describe_run(scenario: dict[str, Any]) -> str:
    """The typed specification of the scenario's run, as text (equal text: equal run)."""

def number_kind(scenario: dict[str, Any], path: str) -> str:
    """``"float"`` or ``"int"``: a number of the scenario that batch runs may vary; ValueError why not."""

def run_parts(scenario: dict[str, Any]) -> dict[str, Any]:
    """What one run integrates: plant, model, sensor, friction, sim, tau_max."""

def simulate(
    scenario: dict[str, Any],
    log: bool = True,
    decimate: int = 1,
    progress: Callable[[int, int], object] | None = None,
    chunk_periods: int = 0,
) -> dict[str, Any]:
    """Runs one scenario (nested tables, ``Scenario.to_toml_dict``): ``columns``, ``metrics``,
    ``steps``, ``divergence``."""

@final
class CoreController:
    """The fault-safe per-step controller of a scenario (``GuardedController``)."""

    def __new__(cls, scenario: dict[str, Any]) -> CoreController: ...
    def reset(self) -> None:
        """Back to the initial state with no fault; the next step is t0."""
    def step(self, t: float, q: float, dq: float, th: float, dth: float) -> float:
        """One period: tau_m [N m], always finite."""
    def status(self) -> int:
        """The latched fault's code: 0 ok, 1 bad measurement, 2 bad time, 3 bad signal."""
    def last(self) -> dict[str, float]:
        """The last step's signals and its ``status`` code (0-4)."""
    def dob_filters(
        self,
    ) -> dict[str, tuple[list[list[float]], list[float], list[float], float]] | None:
        """The discretised DOB filters ``{"Q": (A, B, C, D), "QGinv": (A, B, C, D)}``, or None."""

@final
class BatchJob:
    """A checked batch of runs, run on all cores with the GIL released."""

    @staticmethod
    def from_overrides(
        scenario: dict[str, Any], paths: Sequence[str], columns: Sequence[npt.NDArray[np.float64]]
    ) -> BatchJob: ...
    @staticmethod
    def from_list(scenarios: list[dict[str, Any]]) -> BatchJob: ...
    def describe_run(self, index: int) -> str:
        """The typed specification of run ``index``, as text (``describe_run`` of a scenario)."""
    def __len__(self) -> int: ...
    def done(self) -> int:
        """Runs finished so far."""
    def cancel(self) -> None:
        """Asks the running batch to stop; runs not finished come back with ``completed = False``."""
    def run(self, threads: int = 0) -> dict[str, Any]:
        """Runs the batch: numpy arrays, one entry per run (metrics, steps, completed, divergence)."""

def _elementary(name: str, x: npt.NDArray[np.float64], width: int) -> npt.NDArray[np.float64]:
    """The core's own ``sin``, ``cos`` or ``tanh`` of every element of ``x``, evaluated at lane
    width 1, 4 or 8 (private: the accuracy tests)."""
