"""flexjoint: robust control of flexible-joint robots.

Backstepping disturbance observer on the link side, IDA-PBC on the motor side, integral sliding
mode control around it — a Rust engine behind a Python API and the ``flexjoint`` command.

``flexjoint.montecarlo`` is the function that runs a study (as the command of the same name);
its module's other names are imported from it: ``from flexjoint.montecarlo import draw``.
"""

from .api import Controller, FaultStatus, simulate
from .batch import BatchResult, simulate_batch
from .montecarlo import MonteCarloResult, montecarlo
from .result import NoTrajectoryError, SimulationDiverged, SimulationResult
from .scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict

__all__ = [
    "Analysis", "BatchResult", "Controller", "FaultStatus", "MonteCarloResult", "NoTrajectoryError", "Scenario", "ScenarioError",
    "SimulationDiverged", "SimulationResult", "analyze", "load_scenario", "montecarlo", "scenario_from_dict",
    "simulate", "simulate_batch", "tune", "TuneSettings",
]
__version__ = "0.1.0"

#: Imported on first use: the linear analysis loads python-control and SciPy, which would
#: otherwise slow down every ``import flexjoint`` (and every command) by about a second.
_LAZY = {"Analysis": "analysis", "analyze": "linear_analysis", "tune": "certificate"}


def __getattr__(name: str):
    if name == "TuneSettings":
        from .tuning import Settings

        return Settings
    return _lazy(name)


def _lazy(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'flexjoint' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
