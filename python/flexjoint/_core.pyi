"""Type stubs of the compiled module ``flexjoint._core`` (crates/flexjoint-py): thin bindings of
the Rust core. The Python API (``flexjoint.simulate``, ``flexjoint.Controller``, ...) validates
scenarios and arguments before calling these; ``make test`` checks the stubs against the module
with ``python -m mypy.stubtest flexjoint._core``."""

from collections.abc import Callable, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "simulate", "CoreController", "BatchJob", "schema", "check_scenario", "describe_run", "number_kind", "run_parts",
    "METRIC_NAMES", "LOG_COLUMNS", "Metrics", "DivergenceCheck", "Signal", "Disturbances", "_elementary",
    "chain_dynamics", "simulate_chain", "check_chain", "CoreChainController", "ChainBatchJob",
]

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

#: The metrics of a run, in the order of the core's ``MetricsSummary``.
METRIC_NAMES: tuple[str, ...]
#: The columns of a trajectory log, in the core's order (``TrajectoryLog::NAMES``).
LOG_COLUMNS: tuple[str, ...]

def simulate(
    scenario: dict[str, Any],
    log: bool = True,
    decimate: int = 1,
    progress: Callable[[int, int], object] | None = None,
    chunk_periods: int = 0,
) -> dict[str, Any]:
    """Runs one scenario (nested tables, ``Scenario.to_toml_dict``): ``columns``, ``metrics``,
    ``steps``, ``divergence``."""

def chain_dynamics(
    robot: dict[str, Any],
    q: Sequence[float],
    dq: Sequence[float],
    ddq: Sequence[float],
    tau: Sequence[float],
) -> dict[str, npt.NDArray[np.float64]]:
    """A chain's rigid-body dynamics at one state: ``M``, ``nle`` (C dq + g), ``g``, ``rnea``
    (M ddq + C dq + g) and ``aba`` (the ddq that ``tau`` gives)."""

def simulate_chain(
    scenario: dict[str, Any],
    log: bool = True,
    decimate: int = 1,
    progress: Callable[[int, int], object] | None = None,
) -> dict[str, Any]:
    """Runs a scenario with ``[[joints]]``: ``names``, ``columns`` (``t``, ``q[0]``, ...),
    ``metrics`` (one dict per joint), ``steps``, ``divergence`` (with ``joint``)."""

def check_chain(scenario: dict[str, Any]) -> dict[str, Any]:
    """Checks a scenario with ``[[joints]]`` as a run would: ``n``, ``steps``, ``ts``."""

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
class CoreChainController:
    """The fault-safe per-step controller of a scenario with ``[[joints]]`` (``ChainController``:
    one guarded controller per joint, one fault for the robot)."""

    def __new__(cls, scenario: dict[str, Any]) -> CoreChainController: ...
    @property
    def n(self) -> int:
        """Number of joints."""
    def reset(self) -> None:
        """Every joint back to its initial state with no fault; the next step is t0."""
    def step(
        self, t: float, q: Sequence[float], dq: Sequence[float], th: Sequence[float], dth: Sequence[float]
    ) -> npt.NDArray[np.float64]:
        """One period: tau_m per joint [N m], always finite."""
    def status(self) -> int:
        """The latched fault's code: 0 ok, 1 bad measurement, 2 bad time, 3 bad signal."""
    def fault_joint(self) -> int | None:
        """The joint that caused the latched fault, or None."""
    def last(self) -> dict[str, Any]:
        """The last step's signals (one array per signal, a value per joint) and its ``status``."""
    def dob_filters(
        self, joint: int
    ) -> dict[str, tuple[list[list[float]], list[float], list[float], float]] | None:
        """One joint's discretised DOB filters, or None."""

@final
class ChainBatchJob:
    """A checked batch of chain runs (one scenario with ``[[joints]]`` per run), run on all
    cores with the GIL released."""

    @staticmethod
    def from_list(scenarios: list[dict[str, Any]]) -> ChainBatchJob: ...
    def __len__(self) -> int: ...
    def done(self) -> int:
        """Runs finished so far."""
    def cancel(self) -> None:
        """Asks the running batch to stop; runs not finished come back with ``completed = False``."""
    def run(self, threads: int = 0) -> dict[str, Any]:
        """Runs the batch: ``n_joints``, each metric as a (runs, joints) array, steps, completed,
        ``divergence_joint`` and the divergence columns."""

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

@final
class Metrics:
    """The core's metrics accumulator (``flexjoint_core::Metrics``), one period or a block at a time."""

    def __new__(cls, window_start: float, ts: float) -> Metrics: ...
    def record(self, t: float, x: Sequence[float] | npt.NDArray[np.float64], out: dict[str, Any]) -> None:
        """Records one period: the state measured at ``t`` and the controller's signals (``Controller.last``)."""
    def record_columns(self, columns: dict[str, npt.NDArray[np.float64]]) -> None:
        """Records consecutive periods given as the 13 columns of an undecimated log."""
    @property
    def periods(self) -> int:
        """Periods recorded so far."""
    def summary(self) -> dict[str, float]:
        """The metrics so far, keyed by ``METRIC_NAMES``."""

@final
class DivergenceCheck:
    """The divergence rule of the core's loop: ``|v| <= max_abs`` (NaN is not) for tau_m and the state."""

    def __new__(cls, max_abs: float, ts: float) -> DivergenceCheck: ...
    def torque(self, k: int, tau_m: float) -> dict[str, Any] | None:
        """None, or the divergence ``{t, signal, value}`` of period ``k``'s torque at t = k Ts."""
    def state(self, periods: int, x: Sequence[float] | npt.NDArray[np.float64]) -> dict[str, Any] | None:
        """None, or the divergence of the state after ``periods`` periods, at t = periods Ts."""

@final
class Signal:
    """The signal ``field`` of a scenario (``flexjoint_core::Signal``), read through the schema
    from the scenario's tables (``Scenario.to_toml_dict()``)."""

    def __new__(cls, scenario: dict[str, Any], field: str) -> Signal: ...
    def value(self, t: float) -> float:
        """The value at ``t`` [s]."""
    def derivative(self, t: float) -> float:
        """The time derivative at ``t`` (steps contribute 0)."""
    def values(self, t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The values at the times of ``t``."""

@final
class Disturbances:
    """A scenario's tau_f and tau_ext, evaluated as the core's loop evaluates them."""

    def __new__(cls, scenario: dict[str, Any]) -> Disturbances:
        """From the scenario's tables (``Scenario.to_toml_dict()``)."""
    def at(self, t: float) -> tuple[float, float]:
        """(tau_f(t), tau_ext(t)) [N m]."""
