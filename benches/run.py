"""`make bench`: wall time of the paper's proposed controller, both disturbances, Ts = 1e-4 s,
T = 10 s (100,000 control steps), through the Python API with the full trajectory log."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import flexjoint

ROOT = Path(__file__).resolve().parents[1]


def time_runs(scenario, repeats: int = 15, log: bool = True) -> float:
    """Median wall time of one `flexjoint.simulate` call [s]."""
    flexjoint.simulate(scenario, log=log)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        flexjoint.simulate(scenario, log=log)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    scenario = flexjoint.load_scenario(ROOT / "scenarios/paper/proposed_both.toml")
    wall = time_runs(scenario)
    print(f"proposed controller, both disturbances, {scenario.steps} steps: "
          f"median {wall * 1e3:.2f} ms per run, {wall / scenario.steps * 1e9:.0f} ns per control step")


if __name__ == "__main__":
    main()
