"""Sweep of the gains the paper leaves open — link PD (k_p, k_d), DOB order m and cut-off w — on
the proposed controller with both disturbances. Prints the markdown table of docs/tuning.md.

    .venv/bin/python scripts/sweep_link_dob.py
"""

from __future__ import annotations

import itertools
from pathlib import Path

import flexjoint

ROOT = Path(__file__).resolve().parents[1]
BASE = flexjoint.load_scenario(ROOT / "scenarios/paper/proposed_both.toml")
GRID = {"kp": [0.5, 1.0, 2.0], "kd": [0.1, 0.2, 0.3], "w": [20.0, 35.0, 50.0, 75.0], "m": [1, 2, 3]}


def rms_error(kp, kd, w, m) -> float:
    """RMS link error over [2, 10] s, inf if the run diverges."""
    scenario = BASE.with_values({
        "controller.link.kp": kp, "controller.link.kd": kd, "controller.dob.cutoff": w,
        "controller.dob.order": m, "sim.max_abs": 1e3,
    })
    result = flexjoint.simulate(scenario, log=False)
    return float("inf") if result.diverged else result.metrics()["rms_e"]


def neighbours_stable(kp, kd, w, m) -> bool:
    """Still stable with each of k_p, k_d, w scaled by 1.5 up or down: a margin, not a knife edge."""
    for i, factor in itertools.product(range(3), (1.5, 1 / 1.5)):
        point = [kp, kd, w]
        point[i] *= factor
        if rms_error(*point, m) == float("inf"):
            return False
    return True


def main() -> None:
    rows = []
    for kp, kd, w, m in itertools.product(*GRID.values()):
        rms = rms_error(kp, kd, w, m)
        if rms < float("inf"):
            rows.append((rms, kp, kd, w, m, neighbours_stable(kp, kd, w, m)))
    rows.sort()
    print(f"{len(rows)} of {len(list(itertools.product(*GRID.values())))} grid points stable\n")
    for title, keep in [("m >= 2 (Q G_n^-1 strictly proper)", lambda m: m >= 2), ("m = 1", lambda m: m == 1)]:
        print(f"\n{title}, best 8:\n")
        print("| RMS e [rad] | k_p | k_d [s] | w [rad/s] | m | stable at x1.5 and /1.5 |")
        print("|---|---|---|---|---|---|")
        for rms, kp, kd, w, m, margin in [r for r in rows if keep(r[4])][:8]:
            print(f"| {rms:.4f} | {kp:g} | {kd:g} | {w:g} | {m} | {'yes' if margin else 'no'} |")


if __name__ == "__main__":
    main()
