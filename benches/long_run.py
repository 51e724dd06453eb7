"""Long runs in constant memory: one hour of simulated time at Ts = 1e-3 s (3.6 million control
periods) with decimated logging, its peak memory measured at several horizons, each in a fresh
process (peak resident set size, `ru_maxrss`). Memory must grow with the kept log only, not
with simulated time.

    .venv/bin/python benches/long_run.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

HORIZONS_S = (360.0, 1200.0, 2400.0, 3600.0)
DECIMATE = 1000
CHILD = r"""
import json, resource, sys, time
import flexjoint
s = flexjoint.load_scenario("scenarios/paper/proposed_both.toml").with_values(
    {"sim.Ts": 1e-3, "sim.T": float(sys.argv[1]), "sim.decimate": int(sys.argv[2])})
log = sys.argv[3] == "log"
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
r = flexjoint.simulate(s, log=log).check()
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"steps": r.steps, "rows": len(r["t"]) if log else 0, "wall_s": wall,
                  "rss_before_kib": before, "rss_peak_kib": peak}))
"""


def measure(horizon: float, log: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(horizon), str(DECIMATE), "log" if log else "metrics"],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main() -> None:
    print(f"Long runs at Ts = 1e-3 s, proposed controller, both disturbances; log every {DECIMATE}th period")
    print("| simulated time | control periods | log rows | wall [s] | peak RSS, log [MiB] | peak RSS, metrics only [MiB] | "
          "log size [MiB] |")
    print("|---|---|---|---|---|---|---|")
    for horizon in HORIZONS_S:
        with_log, metrics_only = measure(horizon, True), measure(horizon, False)
        log_mib = with_log["rows"] * 13 * 8 / 2**20
        print(f"| {horizon / 60:g} min | {with_log['steps']:,} | {with_log['rows']:,} | {with_log['wall_s']:.2f} | "
              f"{with_log['rss_peak_kib'] / 1024:.1f} | {metrics_only['rss_peak_kib'] / 1024:.1f} | {log_mib:.2f} |")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"({time.perf_counter() - t0:.1f} s)")
