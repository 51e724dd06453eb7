"""The sampled-data loop in Python, for plant backends: controller at Ts, torque held (ZOH).

Each period k (t_k = k Ts): measure x(t_k) from the plant, call the project's controller,
record, let the plant integrate to t_{k+1} with tau_m held. The same order, divergence rule and
metric definitions as the core (``crates/flexjoint-core/src/sim.rs`` and ``metrics.rs``), so a
backend's :class:`~flexjoint.result.SimulationResult` compares column by column with the
built-in simulator's.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ..result import SimulationResult

#: Logged columns, in the core's order (``TrajectoryLog::NAMES``).
NAMES = ["t", "q", "dq", "th", "dth", "q_d", "th_d", "tau", "u0", "u_d", "tau_m", "sigma", "dhat"]
_SIGNALS = NAMES[5:]
_STATE_NAMES = ["q", "dq", "th", "dth"]


class Plant(Protocol):
    """What :func:`run_loop` needs from a plant backend."""

    def reset(self, x0: np.ndarray) -> None:
        """Sets the state (q, q', th, th') at t = 0."""

    def state(self) -> np.ndarray:
        """The current state (q, q', th, th') [rad, rad/s]."""

    def advance(self, t: float, tau_m: float) -> None:
        """Integrates one control period from ``t`` with the motor torque ``tau_m`` held."""


class _Metrics:
    """The core's online metrics (``metrics.rs``), accumulated at the control rate."""

    def __init__(self, window_start: float, ts: float):
        self.window_start, self.ts = window_start, ts
        self.n = 0
        self.sum_e2 = self.max_e = self.iae = self.peak = self.sum_track2 = self.max_sigma = 0.0
        self.tv_tau_m = self.tv_th_d = 0.0
        self.previous = None

    def record(self, t, x, out):
        e = x[0] - out["q_d"]
        self.iae += abs(e) * self.ts
        self.peak = max(self.peak, abs(out["tau_m"]))
        if t + 0.5 * self.ts < self.window_start:
            return
        self.n += 1
        self.sum_e2 += e * e
        self.max_e = max(self.max_e, abs(e))
        track = x[2] - out["th_d"]
        self.sum_track2 += track * track
        self.max_sigma = max(self.max_sigma, abs(out["sigma"]))
        if self.previous is not None:
            self.tv_tau_m += abs(out["tau_m"] - self.previous[0])
            self.tv_th_d += abs(out["th_d"] - self.previous[1])
        self.previous = (out["tau_m"], out["th_d"])

    def summary(self) -> dict:
        n, window = self.n, self.n * self.ts
        rms = (lambda v: math.sqrt(v / n)) if n else (lambda v: math.nan)
        per_s = (lambda v: v / window) if window > 0 else (lambda v: math.nan)
        return {"rms_e": rms(self.sum_e2), "max_e": self.max_e if n else math.nan, "iae": self.iae,
                "peak_tau_m": self.peak, "tv_tau_m": per_s(self.tv_tau_m), "rms_track": rms(self.sum_track2),
                "max_sigma": self.max_sigma if n else math.nan, "tv_th_d": per_s(self.tv_th_d), "window": window}


def run_loop(scenario, plant: Plant, log: bool = True, controller=None) -> SimulationResult:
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
    from ..api import Controller

    # The simulated controller is the one sim.rs runs: the per-step checks never bound a state
    # (sim.max_abs does) nor limit the torque's rate; a non-finite signal is a divergence.
    ctrl = controller or Controller(scenario.with_values({
        "safety.policy": "zero", "safety.tau_rate_max": None,
        **{f"safety.max_{k}": math.inf for k in _STATE_NAMES}}))
    ctrl.reset()
    ts, steps = scenario.get("sim.Ts"), scenario.steps
    decimate, max_abs = scenario.get("sim.decimate"), scenario.get("sim.max_abs")
    x0 = np.array([scenario.get(f"initial.{k}") for k in _STATE_NAMES], dtype=float)
    plant.reset(x0)
    metrics = _Metrics(scenario.get("sim.metrics_from"), ts)
    rows = []
    divergence = None
    done = steps
    for k in range(steps):
        t = k * ts
        x = plant.state()
        tau_m = ctrl.step(t, *x)
        out = ctrl.last
        if out["status"] or not abs(tau_m) <= max_abs:
            # A fault (a non-finite signal) is where the bare step would have returned NaN.
            value = float(tau_m) if not out["status"] else math.nan
            divergence, done = {"t": t, "signal": "tau_m", "value": value}, k
            break
        metrics.record(t, x, out)
        if log and k % decimate == 0:
            rows.append([t, *x, *(out[n] for n in _SIGNALS)])
        plant.advance(t, tau_m)
        x = plant.state()
        bad = [i for i in range(4) if not abs(x[i]) <= max_abs]
        if bad:
            divergence, done = {"t": (k + 1) * ts, "signal": _STATE_NAMES[bad[0]], "value": float(x[bad[0]])}, k + 1
            break
    data = np.array(rows, dtype=float).reshape(-1, len(NAMES)) if log else np.empty((0, len(NAMES)))
    columns = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(NAMES)} if log else {}
    return SimulationResult(scenario, columns, metrics.summary(), done, divergence)
