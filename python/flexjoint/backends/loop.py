"""The sampled-data loop in Python, for plant backends: controller at Ts, torque held (ZOH).

Each period k (t_k = k Ts): measure x(t_k) from the plant, call the project's controller,
check tau_m, record, let the plant integrate to t_{k+1} with tau_m held, check the state. The
order is the core's (``crates/flexjoint-core/src/sim.rs``); the checks, the metrics and the
names are the core's own code (``_core.DivergenceCheck``, ``_core.Metrics``), so a backend's
:class:`~flexjoint.result.SimulationResult` compares column by column with the built-in
simulator's and is measured and stopped by the same rules.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from .. import _core
from ..controller import Controller
from ..names import LOG_COLUMNS, STATE_NAMES
from ..result import SimulationResult

#: The controller's signals of a log row, after t and the state.
_SIGNALS = LOG_COLUMNS[1 + len(STATE_NAMES):]


class Plant(Protocol):
    """What :func:`run_loop` needs from a plant backend."""

    def reset(self, x0: np.ndarray) -> None:
        """Sets the state (q, q', th, th') at t = 0."""

    def state(self) -> np.ndarray:
        """The current state (q, q', th, th') [rad, rad/s]."""

    def advance(self, t: float, tau_m: float) -> None:
        """Integrates one control period from ``t`` with the motor torque ``tau_m`` held."""


def run_loop(scenario, plant: Plant, log: bool = True, controller: Controller | None = None) -> SimulationResult:
    """Runs ``scenario``'s controller against ``plant`` for ``sim.T`` seconds.

    Parameters
    ----------
    scenario : Scenario
    plant : Plant
        The backend; it is reset to the scenario's initial state.
    log : bool
        Keep the trajectory (every ``sim.decimate``-th period).
    controller : flexjoint.Controller, optional
        Default: a fresh ``Controller(scenario)``.

    Returns
    -------
    SimulationResult
        Stops early, with ``divergence`` set, where |tau_m| or a state exceeds ``sim.max_abs``.
    """
    # The simulated controller is the one sim.rs runs: the per-step checks never bound a state
    # (sim.max_abs does) nor limit the torque's rate; a non-finite signal is a divergence.
    ctrl = controller or Controller(scenario.with_values({
        "safety.policy": "zero", "safety.tau_rate_max": None,
        **{f"safety.max_{k}": math.inf for k in STATE_NAMES}}))
    ctrl.reset()
    ts, steps = scenario.get("sim.Ts"), scenario.steps
    decimate = scenario.get("sim.decimate")
    check = _core.DivergenceCheck(scenario.get("sim.max_abs"), ts)
    metrics = _core.Metrics(scenario.get("sim.metrics_from"), ts)
    plant.reset(np.array([scenario.get(f"initial.{k}") for k in STATE_NAMES], dtype=float))
    rows = []
    divergence = None
    done = steps
    # Python floats (tolist): the controller's fast path, and what the core's checks take.
    x = np.asarray(plant.state(), dtype=float).tolist()
    for k in range(steps):
        t = k * ts
        tau_m = ctrl.step(t, *x)
        out = ctrl.last
        # A fault of the fault-safe step (a non-finite signal) is where the bare step of sim.rs
        # would have returned a NaN torque: the same divergence.
        divergence = check.torque(k, math.nan if out["status"] else tau_m)
        if divergence is not None:
            done = k
            break
        metrics.record(t, x, out)
        if log and k % decimate == 0:
            rows.append([t, *x, *(out[n] for n in _SIGNALS)])
        plant.advance(t, tau_m)
        x = np.asarray(plant.state(), dtype=float).tolist()
        divergence = check.state(k + 1, x)
        if divergence is not None:
            done = k + 1
            break
    data = np.array(rows, dtype=float).reshape(-1, len(LOG_COLUMNS)) if log else np.empty((0, len(LOG_COLUMNS)))
    columns = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(LOG_COLUMNS)} if log else {}
    return SimulationResult(scenario, columns, metrics.summary(), done, divergence)
