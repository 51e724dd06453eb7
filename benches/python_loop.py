"""What a period of the Python plant loop (``flexjoint.backends.run_loop``, docs/backends.md) costs,
and how much of it is the core's bookkeeping (``_core.Metrics``, ``_core.DivergenceCheck``,
``_core.Disturbances``), measured in one run, rounds interleaved, medians:

- the loop with a plant that does nothing (the loop's own cost per period), and with MuJoCo;
- the parts of a period on their own: the controller's step and signals, the core's checks and
  metrics, the two disturbances of one MuJoCo step.

    .venv/bin/python benches/python_loop.py [--periods N] [--rounds R]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import flexjoint
from flexjoint import _core
from flexjoint.backends import run_loop

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper" / "proposed_both.toml"


class StillPlant:
    """A plant that never moves: what remains is the loop's own cost."""

    def reset(self, x0):
        self.x = np.array(x0, dtype=float)

    def state(self):
        return self.x

    def advance(self, t, tau_m):
        pass


def per_period(run, periods: int) -> float:
    start = time.perf_counter()
    run()
    return (time.perf_counter() - start) / periods


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=10_000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    ts = 1e-4
    s = flexjoint.load_scenario(SCENARIO).with_values({"sim.T": args.periods * ts, "sim.metrics_from": 0.0})
    n = s.steps
    ctrl = flexjoint.Controller(s)
    x = [0.1, 0.2, 0.3, 0.4]

    def controller():
        ctrl.reset()
        for k in range(n):
            ctrl.step(k * ts, *x)
            ctrl.last

    out = {**ctrl.last, "status": 0}

    def bookkeeping():
        check, metrics = _core.DivergenceCheck(1e6, ts), _core.Metrics(0.0, ts)
        for k in range(n):
            check.torque(k, 1.0)
            metrics.record(k * ts, x, out)
            check.state(k + 1, x)
        metrics.summary()

    disturbances = _core.Disturbances(s.to_toml_dict())

    def disturbance():
        for k in range(n):
            disturbances.at(k * ts)

    parts = {
        "run_loop, plant that does nothing": lambda: run_loop(s, StillPlant()),
        "run_loop, MuJoCo plant": lambda: flexjoint.simulate(s.with_values({"sim.backend": "mujoco"})),
        "  Controller.step + Controller.last": controller,
        "  core checks + metrics (DivergenceCheck x2, Metrics.record)": bookkeeping,
        "  Disturbances.at (once per MuJoCo step)": disturbance,
    }
    times: dict[str, list[float]] = {name: [] for name in parts}
    for _ in range(args.rounds):
        for name, run in parts.items():
            times[name].append(per_period(run, n))
    print(f"{n} periods, {args.rounds} rounds, medians [us/period]")
    for name, t in times.items():
        print(f"{name:<64} {statistics.median(t) * 1e6:7.2f}")


if __name__ == "__main__":
    main()
