"""`make bench`: one table, measured in one run, of what a step of the paper's closed loop costs.

The closed loop throughout: proposed controller (DOB + IDA-PBC eq. 27 + ISMC), both
disturbances, `scenarios/paper/proposed_both.toml`. Rows:

- the flat reference loop (`benches/src/lib.rs`, one plain Rust function with the engine's
  arithmetic, bit-identical to it), the same loop keeping its 13-value rows in a reused buffer,
  and the engine with a full trajectory log (fresh buffers, as `flexjoint.simulate` allocates
  them; reused buffers) and with metrics only, Ts = 1e-4 s, 100,000 periods, interleaved round
  by round, medians (`target/release/flexjoint-bench`);
- one controller step alone (Rust), and `flexjoint.Controller.step` called from Python;
- the loop's own sine (`flexjoint-bench ROUNDS sine`): ns per value against the platform's
  `f64::sin`, one at a time and per lane of `Wide<4>` and `Wide<8>`;
- one step through the C ABI, timed from C (`examples/c/bench_step.c`, compiled here with the
  system C compiler against the static library): the guarded controller of the ABI, as a
  ratio to the Rust step above; the static library's size and the controller's footprint;
- `flexjoint.simulate` through the Python API with the result arrays (median wall per run);
- `flexjoint.simulate_batch`: N = 10^4 runs of 10 s at Ts = 1e-3 s (10^8 scenario-steps), a
  Monte Carlo over plant stiffness, DOB cut-off and matched-disturbance amplitude, on 1 and 2
  threads, each in a fresh process that also reports its peak resident memory, and the batch
  engine alone without Python (`flexjoint-bench 5 batch RUNS`); as their yardstick, the same
  runs through a vectorised C+OpenMP batch of the same loop (`benches/batch_reference.c`,
  compiled here with the system C compiler; `batch_reference.py`);
- the peers (`benches/peers.py`): a per-step NumPy/Python loop of the same sampled-data loop,
  SciPy `solve_ivp` on the continuous-time loop with a Python right-hand side, and the MuJoCo
  plant backend with the controller called from Python — each timed on a short horizon and
  scaled to 10 s, as the table says.

Every cost is also given as a ratio to the flat loop's cost per control period.

    .venv/bin/python benches/run.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios/paper/proposed_both.toml"
sys.path.insert(0, str(ROOT / "benches"))

BATCH_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, "benches")
import flexjoint
from run import monte_carlo
threads, n = int(sys.argv[1]), int(sys.argv[2])
s, overrides = monte_carlo(flexjoint.load_scenario(sys.argv[3]), n)
flexjoint.simulate_batch(s, {k: v[:16] for k, v in overrides.items()}, threads=threads, progress=False)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
r = flexjoint.simulate_batch(s, overrides, threads=threads, progress=False)
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"wall": wall, "steps": r.scenario_steps(), "runs": len(r), "completed": r.n_completed,
                  "diverged": int(r["diverged"].sum()), "rss_before_kib": before, "rss_peak_kib": peak}))
"""


def monte_carlo(scenario, n: int):
    """The batch of the simulate_batch rows: `scenario` at Ts = 1e-3 s for 10 s, and n runs'
    values of plant stiffness, DOB cut-off and matched-disturbance amplitude (seed 5)."""
    import numpy as np

    s = scenario.with_values({"sim.Ts": 1e-3, "sim.T": 10.0})
    rng = np.random.default_rng(5)
    return s, {"plant.K": rng.uniform(80.0, 120.0, n), "controller.dob.cutoff": rng.uniform(30.0, 70.0, n),
               "disturbance.tau_f[0].amplitude": rng.uniform(50.0, 150.0, n)}


def reference_batch(s, overrides: dict) -> tuple[Path, Path]:
    """The C+OpenMP reference (`benches/batch_reference.c`) compiled, and the parameter file of
    the runs of the simulate_batch rows (`monte_carlo`'s scenario and draws): (program, parameters)."""
    import batch_reference

    exe = batch_reference.build(target_dir() / "c")
    params = target_dir() / "c/batch_reference_params.f64"
    batch_reference.write(params, s, batch_reference.batch_parameters(s, overrides, batch_reference.fields(exe)))
    return exe, params


def reference_difference(s, overrides: dict, table) -> float:
    """The largest relative difference of the C reference's metrics (`table`) from
    simulate_batch's on the same runs (`monte_carlo`'s scenario and draws); a RuntimeError if
    they do not run the same periods or have NaN in different places (the two would not compute
    the same loop)."""
    import numpy as np

    import batch_reference
    import flexjoint

    engine = flexjoint.simulate_batch(s, overrides, threads=2, progress=False)
    if not np.array_equal(table[:, 0], engine["steps"]):
        raise RuntimeError("the C reference and simulate_batch ran different numbers of periods")
    worst = 0.0
    for j, name in enumerate(batch_reference.METRICS):
        ours, theirs = engine[name], table[:, 1 + j]
        if not np.array_equal(np.isnan(ours), np.isnan(theirs)):
            raise RuntimeError(f"{name}: the C reference and simulate_batch have NaN in different runs")
        both = ~np.isnan(ours)
        worst = max(worst, float(np.max(np.abs(theirs[both] - ours[both]) / np.maximum(np.abs(ours[both]), 1e-300),
                                        initial=0.0)))
    return worst


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kib = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f", {kib / 2**20:.0f} GiB RAM"
    except (OSError, ValueError, IndexError):
        pass
    return f"{cpu}, {os.cpu_count()} logical CPUs{mem}; {platform.system()} {platform.release()}, Python {platform.python_version()}"


def target_dir() -> Path:
    """Cargo's target directory: $CARGO_TARGET_DIR if set, else the checkout's `target`."""
    return Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target")


def rust_bench(*args: str) -> dict:
    """The JSON line that `target/release/flexjoint-bench ARGS` ends with (built first)."""
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "flexjoint-bench", "--bin", "flexjoint-bench"],
                   cwd=ROOT, check=True)
    out = subprocess.run([str(target_dir() / "release/flexjoint-bench"), *args], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def time_runs(scenario, repeats: int = 15, log: bool = True) -> float:
    """Median wall time of one `flexjoint.simulate` call [s]."""
    import flexjoint

    flexjoint.simulate(scenario, log=log)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        flexjoint.simulate(scenario, log=log)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def controller_step_python(scenario, calls: int = 200_000) -> float:
    """Cost of one `flexjoint.Controller.step` call from Python [s], median of 5 loops."""
    import flexjoint

    ctrl = flexjoint.Controller(scenario)
    step = ctrl.step
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for k in range(calls):
            step(k * 1e-4, 0.98, 0.01, 1.05, -0.02)
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def c_abi_step(rounds: int) -> dict:
    """`examples/c/bench_step.c` built against `target/release/libflexjoint.a` and run: the median
    cost of one `flexjoint_controller_step` [ns] and `flexjoint_controller_footprint()`."""
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "flexjoint-c"], cwd=ROOT, check=True)
    lib = target_dir() / "release/libflexjoint.a"
    exe = ROOT / "target/c/bench_step"
    exe.parent.mkdir(parents=True, exist_ok=True)
    cc = os.environ.get("CC") or "cc"
    subprocess.run([cc, "-std=c99", "-O2", f"-I{ROOT / 'crates/flexjoint-c/include'}", str(ROOT / "examples/c/bench_step.c"),
                    str(lib), "-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl", "-lc", "-o", str(exe)], check=True)
    out = subprocess.run([str(exe), str(SCENARIO), str(rounds)], check=True, capture_output=True, text=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    result["lib_bytes"] = lib.stat().st_size
    return result


def batch(threads: int, n: int) -> dict:
    out = subprocess.run([sys.executable, "-c", BATCH_CHILD, str(threads), str(n), str(SCENARIO)],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def sine_rows(row, sine: dict) -> None:
    """The loop's sine (T-eq. 56) against the platform's, per value, in the same run."""
    platform_ns = sine["platform_sin_ns"]
    where = f"{sine['values']} arguments uniform in [-50, 50]"
    row("sin: the platform's f64::sin (Rust)", f"{platform_ns:.1f} ns/value", platform_ns * 1e-9, where)
    labels = {"sin_f64": "sin: the loop's own, one at a time (f64)", "sin_wide4": "sin: the loop's own, Wide<4>, per lane",
              "sin_wide8": "sin: the loop's own, Wide<8>, per lane",
              "sin_wide4_avx2": "sin: the loop's own, Wide<4> compiled for AVX2, per lane",
              "sin_wide8_avx2": "sin: the loop's own, Wide<8> compiled for AVX2, per lane"}
    for key, label in labels.items():
        if f"{key}_ns" in sine:
            ns = sine[f"{key}_ns"]
            row(label, f"{ns:.1f} ns/value", ns * 1e-9, f"{ns / platform_ns:.2f}x the platform's sine; the same bits at every width")


# ---- chains: our ABA against Pinocchio's, the seven-joint closed loop, the n-joint batch ----

CHAIN_SCENARIO = ROOT / "scenarios/n_joints/seven_joint.toml"
# Pinocchio's benchmarks are built as CMake Release builds: -O3 -DNDEBUG, no -march (so is our
# Rust build: generic x86-64, no target-cpu). The same flags here.
PINOCCHIO_CXXFLAGS = ["-std=c++17", "-O3", "-DNDEBUG"]
EIGEN_INCLUDE = Path("/usr/include/eigen3")
ABA_PAIRS = 7  # alternations of our ABA timing with Pinocchio's


def scenario_urdf(path: Path) -> tuple[str, list[float]]:
    """The `[[joints]]` of a chain scenario as URDF text (revolute joints with limits: continuous
    joints would make Pinocchio's nq differ from n), and the scenario's gravity."""
    scenario = tomllib.loads(path.read_text())
    gravity = scenario.get("robot", {}).get("gravity", [0.0, 0.0, -9.81])

    def v(x):
        return " ".join(repr(float(c)) for c in x)

    parts = [f'<robot name="{scenario.get("name", path.stem)}">', '  <link name="link0"/>']
    for i, joint in enumerate(scenario["joints"], start=1):
        ixx, iyy, izz, ixy, ixz, iyz = joint["inertia"]
        parts += [
            f'  <joint name="joint{i}" type="revolute">',
            f'    <parent link="link{i - 1}"/><child link="link{i}"/>',
            f'    <origin xyz="{v(joint.get("origin_xyz", [0, 0, 0]))}" rpy="{v(joint.get("origin_rpy", [0, 0, 0]))}"/>',
            f'    <axis xyz="{v(joint.get("axis", [0, 0, 1]))}"/>',
            '    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>',
            "  </joint>",
            f'  <link name="link{i}"><inertial>',
            f'    <origin xyz="{v(joint.get("com", [0, 0, 0]))}" rpy="0 0 0"/><mass value="{float(joint["mass"])!r}"/>',
            f'    <inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyz="{iyz!r}"/>',
            "  </inertial></link>",
        ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n", [float(g) for g in gravity]


def pinocchio_prefix() -> Path:
    """The `pin` wheel's C++ prefix (cmeel.prefix: include/, lib/)."""
    import importlib.util

    spec = importlib.util.find_spec("pinocchio")
    if spec is None or spec.origin is None:
        raise RuntimeError("the pin wheel (Pinocchio) is not installed: pip install pin")
    prefix = Path(spec.origin).resolve().parents[4]  # .../cmeel.prefix/lib/python3.X/site-packages/pinocchio
    if not (prefix / "include/pinocchio/algorithm/aba.hpp").exists():
        raise RuntimeError(f"no Pinocchio headers under {prefix}/include")
    return prefix


def build_pinocchio_aba() -> Path:
    """benches/pinocchio_aba.cpp compiled against the wheel's headers and libraries (rpath), with
    the compile definitions of its CMake targets (pinocchio::pinocchio_parsers): the algorithms
    come precompiled from libpinocchio_default.so (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)."""
    if not (EIGEN_INCLUDE / "Eigen/Core").exists():
        raise RuntimeError("Eigen's headers are needed (the pin wheel does not ship them): "
                           "apt-get install libeigen3-dev")
    prefix = pinocchio_prefix()
    urdf_headers = Path(os.environ.get("URDFDOM_HEADERS") or prefix / "include/urdfdom_headers")
    if not (urdf_headers / "urdf_model/model.h").exists():
        raise RuntimeError("urdfdom's headers are needed (a build dependency of the pin wheel, not installed "
                           "with it): pip install cmeel-urdfdom-headers==3.0.0, or URDFDOM_HEADERS=<dir>")
    exe = target_dir() / "c/pinocchio_aba"
    exe.parent.mkdir(parents=True, exist_ok=True)
    cxx = os.environ.get("CXX", "c++")
    lib = prefix / "lib"
    defines = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
               "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DPINOCCHIO_WITH_URDFDOM",
               "-DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3", "-DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0",
               "-DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0"]
    cmd = [cxx, *PINOCCHIO_CXXFLAGS, *defines, f"-I{EIGEN_INCLUDE}", f"-I{prefix / 'include'}", f"-I{urdf_headers}",
           str(ROOT / "benches/pinocchio_aba.cpp"), f"-L{lib}", f"-Wl,-rpath,{lib}", "-lpinocchio_parsers",
           "-lpinocchio_default", "-lurdfdom_model", "-lconsole_bridge", "-ltinyxml2", "-o", str(exe)]
    stamp = exe.with_suffix(".cmd")  # the command of the last build: rebuilt when it or the source changes
    source = ROOT / "benches/pinocchio_aba.cpp"
    if exe.exists() and stamp.exists() and stamp.read_text() == " ".join(cmd) and exe.stat().st_mtime > source.stat().st_mtime:
        return exe
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{cxx} failed: {done.stderr.strip()[-3000:]}")
    stamp.write_text(" ".join(cmd))
    return exe


def aba_state(k: int, i: int) -> tuple[float, float, float]:
    """State k of joint i of the ABA timings (benches/src/chain.rs, `state`)."""
    return (1.2 * math.sin(0.7 * k + 1.3 * i), math.cos(0.3 * k + 0.9 * i + 0.5), 5.0 * math.sin(0.11 * k + 2.1 * i + 1.0))


def pinocchio_python_aba(urdf: str, gravity: list[float], rounds: int, states: int = 1000) -> dict:
    """The fallback: `pinocchio.aba` through its Python binding at the same states [ns per call,
    the binding's overhead included]."""
    import numpy as np
    import pinocchio

    model = pinocchio.buildModelFromXML(urdf)
    model.gravity.linear = np.array(gravity)
    data = model.createData()
    n = model.nv
    xs = [tuple(np.array([aba_state(k, i)[c] for i in range(n)]) for c in range(3)) for k in range(states)]
    ddq0 = pinocchio.aba(model, data, *xs[0]).copy()
    times = []
    for _ in range(rounds + 1):
        t0 = time.perf_counter()
        for q, dq, tau in xs:
            pinocchio.aba(model, data, q, dq, tau)
        times.append((time.perf_counter() - t0) / states)
    return {"aba_ns": statistics.median(times[1:]) * 1e9, "ddq0": list(ddq0), "pinocchio": pinocchio.__version__}


def chain_rows(row, rounds: int) -> dict:
    """The chain rows: our ABA and Pinocchio's (C++, alternated process by process, medians),
    the seven-joint and one-joint control periods and the n-joint batch (`flexjoint-bench
    ROUNDS chain`). Returns the chain JSON (its `flat_ns` is the flat loop of the same run)."""
    urdf, gravity = scenario_urdf(CHAIN_SCENARIO)
    urdf_path = target_dir() / "c" / f"{CHAIN_SCENARIO.stem}.urdf"
    urdf_path.parent.mkdir(parents=True, exist_ok=True)
    urdf_path.write_text(urdf)
    inner = str(max(3, rounds // 3))
    try:
        exe = build_pinocchio_aba()
        how = f"C++, pinocchio::aba, {' '.join(PINOCCHIO_CXXFLAGS[1:])} against the pin wheel's libraries"

        def pinocchio_run():
            out = subprocess.run([str(exe), str(urdf_path), inner, *map(repr, gravity)], check=True,
                                 capture_output=True, text=True).stdout
            return json.loads(out.strip().splitlines()[-1])
    except RuntimeError as why:
        print(f"Pinocchio's C++ library could not be used ({why}); timing pinocchio.aba from Python", file=sys.stderr)
        how = f"Python binding pinocchio.aba, nothing subtracted (C++ not built: {str(why).splitlines()[0]})"

        def pinocchio_run():
            return pinocchio_python_aba(urdf, gravity, int(inner))

    ours, theirs, ratios = [], [], []
    for _ in range(ABA_PAIRS):
        a = rust_bench(inner, "chain", str(CHAIN_SCENARIO), "aba")
        b = pinocchio_run()
        ours.append(a["aba_ns"])
        theirs.append(b["aba_ns"])
        ratios.append(a["aba_ns"] / b["aba_ns"])
    agree = max(abs(x - y) / max(1.0, abs(y)) for x, y in zip(a["ddq0"], b["ddq0"]))
    ours_ns, theirs_ns, ratio = statistics.median(ours), statistics.median(theirs), statistics.median(ratios)
    n = a["joints"]
    where = f"{n}-joint chain ({CHAIN_SCENARIO.stem}), {a['states']} varying states"
    row(f"ABA, {n} joints (Rust, ours)", f"{ours_ns:.1f} ns", ours_ns * 1e-9, f"{where}; median of {ABA_PAIRS} processes")
    row(f"ABA, {n} joints (Pinocchio {b.get('pinocchio', '')})", f"{theirs_ns:.1f} ns", theirs_ns * 1e-9,
        f"{how}; the same states, alternated with ours; q'' agrees to {agree:.1e}")
    rows_note = f"target <= 1.5x; median of {ABA_PAIRS} pairs (range {min(ratios):.2f}-{max(ratios):.2f}x)"
    row("ABA, ours / Pinocchio's", f"{ratio:.2f}x", None, rows_note)

    c = rust_bench(str(rounds), "chain", str(CHAIN_SCENARIO))
    gains = ("the scenario's gains" if c["gains"] != "shared" else
             f"the scenario's own gains leave its bounds ({c['scenario_diverges']}): timed with every joint "
             "on the shared [controller.idapbc] gains, the same law and work per period")
    row(f"{n}-joint closed loop, one control period", f"{c['period_ns'] / 1e3:.2f} us", c["period_ns"] * 1e-9,
        f"target <= 3 us; RK4 (4 ABA) + {n} controllers, metrics only; {c['periods']} periods at Ts = {c['ts']:g} s; {gains}")
    row("1-joint chain, one control period", f"{c['one_joint_ns']:.1f} ns", c["one_joint_ns"] * 1e-9,
        f"the flat loop's closed loop as a chain of one joint (Ts = 1e-4 s, 100,000 periods): "
        f"{c['one_joint_over_flat']:.2f}x the flat loop measured in the same rounds ({c['flat_ns']:.1f} ns)")
    rate = c["batch_steps_per_s"]
    row(f"{n}-joint batch, {c['batch_threads']} threads", f"{rate / 1e6:.2f} M scenario-steps/s", 1.0 / rate,
        f"{c['batch_runs']} runs x {c['periods'] * c['ts']:g} s at Ts = {c['ts']:g} s (initial q varied), metrics only, "
        f"median of {c['batch_rounds']} ({c['batch_wall_s']:.2f} s); {c['batch_over_one_thread']:.2f}x the one-run period above")
    return c


def print_table(rows, flat_s: float) -> None:
    print("| measurement | cost | per control period | x flat loop | note |")
    print("|---|---|---|---|---|")
    for name, value, per_step, note in rows:
        if per_step is None:
            print(f"| {name} | {value} | | | {note} |")
            continue
        per = f"{per_step * 1e9:,.1f} ns" if per_step < 1e-6 else f"{per_step * 1e6:,.2f} us"
        print(f"| {name} | {value} | {per} | {per_step / flat_s:,.2f} | {note} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds and runs (a smoke test, not for the docs)")
    parser.add_argument("--only", choices=["chain"], help="only these rows (chain: ABA against Pinocchio, "
                        "the seven-joint loop, the n-joint batch), with the flat loop of their own run")
    args = parser.parse_args()
    rounds, n_batch = (5, 1000) if args.quick else (21, 10_000)
    rows = []

    def row(name, value, per_step_s, note=""):
        rows.append((name, value, per_step_s, note))

    if args.only == "chain":
        c = chain_rows(row, rounds)
        print(f"flexjoint bench (chain rows) — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
        print(f"machine: {machine()}")
        print(f"chain: {CHAIN_SCENARIO.relative_to(ROOT)}; x flat loop: the flat reference loop of the same run "
              f"({c['flat_ns']:.1f} ns per period)\n")
        print_table(rows, c["flat_ns"] * 1e-9)
        return

    import flexjoint

    scenario = flexjoint.load_scenario(SCENARIO)
    steps = scenario.steps

    rust = rust_bench(str(rounds))
    flat_s = rust["flat_ns"] * 1e-9
    row("flat reference loop (Rust)", f"{rust['flat_ns'] * steps * 1e-6:.2f} ms/run", flat_s,
        "yardstick; Ts = 1e-4 s, 100,000 periods")
    row("flat loop, same 13-value log (reused buffer)", f"{rust['flat_log_ns'] * steps * 1e-6:.2f} ms/run",
        rust["flat_log_ns"] * 1e-9, "what keeping the trajectory costs a hand-written loop")
    row("engine, full log, fresh buffers", f"{rust['engine_log_ns'] * steps * 1e-6:.2f} ms/run",
        rust["engine_log_ns"] * 1e-9, "the log's buffer allocated per run, as flexjoint.simulate does")
    row("engine, full log, reused buffers", f"{rust['engine_log_reused_ns'] * steps * 1e-6:.2f} ms/run",
        rust["engine_log_reused_ns"] * 1e-9,
        f"target <= 1.10x; {rust['engine_log_reused_ns'] / rust['flat_log_ns']:.2f}x the flat loop with the same log")
    row("engine, metrics only", f"{rust['engine_metrics_ns'] * steps * 1e-6:.2f} ms/run",
        rust["engine_metrics_ns"] * 1e-9, "target <= 1.05x")
    wall = time_runs(scenario)
    row("flexjoint.simulate (Python API, result arrays)", f"{wall * 1e3:.2f} ms/run", wall / steps, "target < 30 ms/run")
    row("controller step alone (Rust)", f"{rust['controller_step_ns']:.1f} ns", rust["controller_step_ns"] * 1e-9,
        "no plant; target <= 100 ns")
    c_step = c_abi_step(rounds)
    row("one step through the C ABI (from C)", f"{c_step['c_abi_step_ns']:.1f} ns", c_step["c_abi_step_ns"] * 1e-9,
        f"target <= 30 ns; {c_step['c_abi_step_ns'] / rust['controller_step_ns']:.2f}x the Rust step above "
        "(the ABI steps the guarded controller: time, measurement and signal checks)")
    rows.append(("C ABI: static library, controller footprint",
                 f"{c_step['lib_bytes'] / 2**20:.1f} MiB, {c_step['footprint_bytes']} B", None,
                 "libflexjoint.a as built (Rust std included; a linked program keeps what it uses: docs/deploy.md); "
                 "flexjoint_controller_footprint(), the bytes one handle owns"))
    py_step = controller_step_python(scenario)
    row("flexjoint.Controller.step from Python", f"{py_step * 1e6:.2f} us/call", py_step, "per call, no plant")
    sine_rows(row, rust_bench(str(rounds), "sine"))
    chain_rows(row, rounds)

    # Fresh processes, 1 and 2 threads alternated three times, each followed by the C+OpenMP
    # reference on the same runs and threads; the median run of each counts (neighbours on a
    # shared machine disturb single runs).
    import batch_reference

    draws = monte_carlo(scenario, n_batch)
    try:
        c_exe, c_params = reference_batch(*draws)
    except RuntimeError as why:  # no C compiler with OpenMP and libmvec here: the rows say so
        c_exe, c_missing = None, str(why).splitlines()[-1]
        print(f"The C+OpenMP reference could not be built ({c_missing}); its rows are left out", file=sys.stderr)
    trials, c_trials = {1: [], 2: []}, {1: [], 2: []}
    for _ in range(1 if args.quick else 3):
        for threads in (1, 2):
            trials[threads].append(batch(threads, n_batch))
            if c_exe is not None:
                c_result, c_table = batch_reference.run(c_exe, c_params, threads)
                c_trials[threads].append(c_result["steps"] / c_result["wall"])
    b1, b2 = (sorted(trials[t], key=lambda b: b["wall"])[len(trials[t]) // 2] for t in (1, 2))
    small = batch(2, n_batch // 10)
    for threads, b in ((1, b1), (2, b2)):
        rate = b["steps"] / b["wall"]
        against_c = (f"; {rate / statistics.median(c_trials[threads]):.2f}x the C+OpenMP reference's rate below"
                     if c_exe is not None else "")
        row(f"simulate_batch, {threads} thread{'s' if threads > 1 else ''}",
            f"{rate / 1e6:.1f} M scenario-steps/s", 1.0 / rate,
            f"{b['runs']} runs x 10 s at Ts = 1e-3 s in {b['wall']:.2f} s"
            + (f"; {b1['wall'] / b2['wall']:.2f}x one thread" if threads > 1 else "")
            + f"{against_c}; wall time per scenario-step")
    if c_exe is None:
        rows.append(("C+OpenMP reference batch", "n/a", None, f"benches/batch_reference.c not built: {c_missing}"))
    else:
        c_difference = reference_difference(*draws, c_table)
        for threads in (1, 2):
            c_rate = statistics.median(c_trials[threads])
            row(f"C+OpenMP reference batch, {threads} thread{'s' if threads > 1 else ''}",
                f"{c_rate / 1e6:.1f} M scenario-steps/s", 1.0 / c_rate,
                f"benches/batch_reference.c ({' '.join(batch_reference.CFLAGS)}, libmvec's vector sine): the same "
                f"{c_result['runs']} runs, metrics within {c_difference:.0e} of simulate_batch's; "
                + (f"{statistics.median(c_trials[2]) / statistics.median(c_trials[1]):.2f}x one thread; "
                   if threads > 1 else "") + "trials alternated with simulate_batch's")
    # The batch engine alone, without Python: what simulate_batch adds shows as the difference.
    engine = rust_bench("5", "batch", "2000")
    row("batch engine alone (Rust), 2 threads", f"{1e3 / engine['batch_2_ns']:.1f} M scenario-steps/s",
        engine["batch_2_ns"] * 1e-9,
        f"the same engine without Python: {engine['runs']} runs, plant.K varied, best of 5; "
        f"{engine['batch_1_ns'] / engine['batch_2_ns']:.2f}x one thread")
    rows.append(("peak memory of that simulate_batch (2 threads)", f"{b2['rss_peak_kib'] / 1024:.1f} MiB", None,
                 f"peak RSS of the whole Python process; {small['rss_peak_kib'] / 1024:.1f} MiB for "
                 f"{small['runs']} runs: memory does not grow with the number of runs beyond their rows"))

    import peers

    short = 2_000
    t0 = time.perf_counter()
    peers.numpy_loop(scenario, short)
    numpy_step = (time.perf_counter() - t0) / short
    row("per-step NumPy/Python loop", f"{numpy_step * steps:.1f} s/run", numpy_step,
        f"timed on {short} periods (0.2 s), scaled to 10 s")
    w_a, _, _ = peers.solve_ivp_run(scenario, 0.5)
    w_b, evals, _ = peers.solve_ivp_run(scenario, 1.5)
    ivp_run = w_a + (w_b - w_a) / 1.0 * 9.5
    row("SciPy solve_ivp (RK45, Python RHS)", f"{ivp_run:.0f} s/run", ivp_run / steps,
        f"continuous-time loop; 0.5 s of it took {w_a:.1f} s, 1.5 s took {w_b:.1f} s ({evals} RHS calls); "
        "10 s = first 0.5 s + 9.5 x the rate between")
    try:
        import mujoco  # noqa: F401

        mj = scenario.with_values({"sim.backend": "mujoco", "sim.T": 0.5, "sim.metrics_from": 0.0})
        flexjoint.simulate(mj.with_values({"sim.T": 0.01}))
        t0 = time.perf_counter()
        flexjoint.simulate(mj)
        mj_step = (time.perf_counter() - t0) / mj.steps
        row("MuJoCo plant, controller from Python", f"{mj_step * steps:.2f} s/run", mj_step,
            f"sim.backend = mujoco; timed on {mj.steps} periods (0.5 s), scaled to 10 s")
    except ImportError:
        rows.append(("MuJoCo plant, controller from Python", "n/a", None, "mujoco not installed"))

    print(f"flexjoint bench — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"machine: {machine()}")
    print(f"closed loop: {scenario.name} (proposed controller, both disturbances)\n")
    print_table(rows, flat_s)
    # The one-line summary of the Python API run, kept for scripts that read it.
    print(f"\nproposed controller, both disturbances, {steps} steps: "
          f"median {wall * 1e3:.2f} ms per run, {wall / steps * 1e9:.0f} ns per control step")


if __name__ == "__main__":
    main()
