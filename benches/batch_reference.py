"""The vectorised C+OpenMP reference batch (`benches/batch_reference.c`): compiled here with the
system C compiler, fed the runs of a batch, timed on 1 or 2 threads.

It is the yardstick of the `simulate_batch` rows of `make bench`: the same closed loop, the same
runs (one row of parameters per run, taken from the scenario with the batch's overrides), in the
same run of the benchmark. Only the paper's composition is written in C (proposed controller,
DOB of order 2 on the command, IDA-PBC law "paper", ISMC with sign switching, one sine of one
frequency in each disturbance, a step reference, no sensor model, friction or torque limit);
`parameters` refuses any other by name.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "benches/batch_reference.c"
# What a careful programmer compiles such a loop with: the machine's vector instructions, OpenMP,
# and the two flags without which GCC keeps the loop scalar (errno after sin; comparisons that
# might trap cannot be made unconditional). Not -ffast-math: it reassociates the flat loop's
# arithmetic (and without -fno-finite-math-only drops the NaN checks), and measured no faster.
CFLAGS = ["-std=gnu11", "-O3", "-march=native", "-fopenmp", "-fno-math-errno", "-fno-trapping-math"]
# The metrics the C program writes per run, after the periods run (flat_loop's order).
METRICS = ["rms_e", "max_e", "iae", "peak_tau_m", "rms_track", "max_sigma", "tv_tau_m", "tv_th_d"]


class NotTheReferenceLoop(ValueError):
    """The scenario is not the composition the C reference is written for."""


def compile_command(exe: Path) -> list[str]:
    """The command that compiles the C reference into `exe` ($CC where set and not empty, else cc)."""
    return [os.environ.get("CC") or "cc", *CFLAGS, str(SOURCE), "-o", str(exe), "-lm"]


def build(out_dir: Path) -> Path:
    """The C reference compiled into `out_dir`; again only when the source is newer or the
    command differs (a stamp beside the program keeps the command it was built with).
    RuntimeError with the compiler's message if it fails."""
    exe = out_dir / "batch_reference"
    stamp = out_dir / "batch_reference.command"
    command = compile_command(exe)
    fresh = exe.exists() and exe.stat().st_mtime >= SOURCE.stat().st_mtime
    if fresh and stamp.exists() and stamp.read_text() == " ".join(command):
        return exe
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        done = subprocess.run(command, capture_output=True, text=True)
    except OSError as e:  # no such compiler
        raise RuntimeError(f"{command[0]}: {e.strerror}") from None
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr}")
    stamp.write_text(" ".join(command))
    return exe


def fields(exe: Path) -> list[str]:
    """The per-run fields, in the order the C program reads them."""
    return subprocess.run([str(exe), "--fields"], check=True, capture_output=True, text=True).stdout.split()


def _require(scenario, key: str, allowed) -> None:
    value = scenario.get(key)
    if value != allowed:
        raise NotTheReferenceLoop(f"{key} = {value!r}: the C reference is written for {allowed!r} only")


def _one_sine(scenario, key: str) -> dict:
    terms = scenario.get(key)
    if len(terms) != 1 or terms[0]["kind"] != "sine" or terms[0]["phase"] != 0.0 or terms[0]["t0"] != 0.0:
        raise NotTheReferenceLoop(f"{key}: the C reference is written for one sine term (phase 0, t0 0), got {terms!r}")
    return terms[0]


def parameters(scenario) -> dict[str, float]:
    """The C program's per-run fields for one run of `scenario` (NotTheReferenceLoop, naming
    the key, if the scenario is not the composition it is written for)."""
    import flexjoint

    for key, allowed in [("controller.dob.enabled", True), ("controller.dob.order", 2), ("controller.dob.input", "command"),
                         ("controller.idapbc.law", "paper"), ("controller.ismc.enabled", True),
                         ("controller.ismc.switching", "sign"), ("controller.gravity_ff", False),
                         ("actuator.tau_max", None), ("sim.substeps", 1)]:
        _require(scenario, key, allowed)
    core = scenario.to_core()
    if core["sensor"] is not None or core["friction"] is not None:
        raise NotTheReferenceLoop("sensor, friction: the C reference is written for an ideal sensor and no friction")
    reference = scenario.get("reference.q_d")
    if len(reference) != 1 or reference[0]["kind"] != "step" or reference[0]["t0"] != 0.0:
        raise NotTheReferenceLoop(f"reference.q_d: the C reference is written for one step at t0 = 0, got {reference!r}")
    tau_f, tau_ext = _one_sine(scenario, "disturbance.tau_f"), _one_sine(scenario, "disturbance.tau_ext")
    if tau_f["omega"] != tau_ext["omega"]:
        raise NotTheReferenceLoop("disturbance: the C reference is written for one frequency in both signals")
    plant, model = core["plant"], core["model"]
    filters = flexjoint.Controller(scenario).dob_filters()
    out = {"inv_m": 1.0 / plant["M"], "mgl": plant["mgl"], "k": plant["K"], "d": plant["D"], "inv_b": 1.0 / plant["B"],
           "model_k": model["K"], "model_d": model["D"], "ratio": model["B"] / scenario.get("controller.B0"),
           "b0": scenario.get("controller.B0"), "q_d": reference[0]["amplitude"],
           "link_kp": scenario.get("controller.link.kp"), "link_kd": scenario.get("controller.link.kd"),
           "kp_prime": scenario.get("controller.idapbc.Kp_prime"), "kd": scenario.get("controller.idapbc.Kd"),
           "kf": scenario.get("controller.idapbc.Kf"), "d_max": scenario.get("controller.ismc.d_max"),
           "f_amp": tau_f["amplitude"], "e_amp": tau_ext["amplitude"], "omega": tau_f["omega"]}
    if filters["Q"][3] != 0.0:
        raise NotTheReferenceLoop("controller.dob: the C reference is written for a strictly proper Q (D = 0)")
    for prefix, rest, name in (("q", "qr", "Q"), ("g", "gr", "QGinv")):
        a, b, c, d = (np.asarray(v, dtype=float) for v in filters[name])
        x_rest = np.linalg.solve(np.eye(len(b)) - a, b)  # the filter's state at rest per unit input
        for i in range(len(b)):
            out[f"{prefix}b{i}"], out[f"{prefix}c{i}"], out[f"{rest}{i}"] = b[i], c[i], x_rest[i]
            for j in range(len(b)):
                out[f"{prefix}a{i}{j}"] = a[i, j]
        out[f"{prefix}d"] = float(d)
    for name, value in zip(("q0", "dq0", "th0", "dth0"), core["sim"]["x0"]):
        out[name] = value
    out["max_abs"] = core["sim"]["max_abs"]
    return out


def grid(scenario) -> list[float]:
    """The time grid every run of one C batch shares: Ts, periods, start of the metrics window."""
    sim = scenario.to_core()["sim"]
    return [sim["Ts"], sim["steps"], sim["window_start"]]


def batch_parameters(scenario, overrides: dict[str, np.ndarray], names: list[str]) -> np.ndarray:
    """One row of fields per run: `scenario` with run i's values of `overrides` (the keys of
    `simulate_batch`)."""
    n = len(next(iter(overrides.values())))
    rows = np.empty((n, len(names)))
    shared = grid(scenario)
    for i in range(n):
        one = scenario.with_values({key: float(values[i]) for key, values in overrides.items()})
        if grid(one) != shared:
            keys = ", ".join(key for key in overrides if key.startswith("sim."))
            raise NotTheReferenceLoop(f"{keys}: the C reference runs every run of a batch on one time grid")
        run = parameters(one)
        rows[i] = [run[name] for name in names]
    return rows


def write(path: Path, scenario, rows: np.ndarray) -> None:
    """The C program's parameter file: the header (runs, fields, then `grid`), then the rows."""
    header = [rows.shape[0], rows.shape[1], *grid(scenario)]
    np.concatenate([np.asarray(header, dtype="<f8"), rows.astype("<f8").ravel()]).tofile(path)


def run(exe: Path, params: Path, threads: int) -> tuple[dict, np.ndarray]:
    """The C reference on `params` with `threads` OpenMP threads: its JSON line (wall [s],
    runs, scenario-steps, threads) and per run the periods run and the METRICS."""
    with tempfile.TemporaryDirectory() as tmp:
        metrics = Path(tmp) / "metrics.f64"
        env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
        out = subprocess.run([str(exe), str(params), str(metrics)], check=True, capture_output=True, text=True,
                             env=env).stdout
        result = json.loads(out.strip().splitlines()[-1])
        table = np.fromfile(metrics, dtype="<f8").reshape(result["runs"], 1 + len(METRICS))
    return result, table
