"""flexjoint: robust control of flexible-joint robots.

Backstepping disturbance observer on the link side, IDA-PBC on the motor side, integral sliding
mode control around it — a Rust engine behind a Python API and the ``flexjoint`` command.
"""

from .api import Controller, simulate
from .batch import BatchResult, simulate_batch
from .result import NoTrajectoryError, SimulationDiverged, SimulationResult
from .scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict

__all__ = [
    "BatchResult", "Controller", "Scenario", "ScenarioError", "SimulationDiverged", "SimulationResult",
    "load_scenario", "scenario_from_dict", "simulate", "simulate_batch",
]
__version__ = "0.1.0"
