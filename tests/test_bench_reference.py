"""The C+OpenMP reference batch of `make bench` (benches/batch_reference.c) computes the closed
loop the engine computes: its metrics against simulate_batch's on the same runs, stopped runs'
periods and metrics, and the compositions it is not written for refused by name."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexjoint

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benches"))
import batch_reference  # noqa: E402

PAPER = ROOT / "scenarios/paper/proposed_both.toml"


# What the C reference needs of the machine: OpenMP and glibc's vector sine.
PROBE = """#include <math.h>
#pragma omp declare simd notinbranch
extern double sin(double);
int main(void) {
    double x[8] = {0};
#pragma omp simd
    for (int i = 0; i < 8; i++) x[i] = sin(x[i] + i);
#pragma omp parallel
    x[0] += 0.0;
    return x[1] > 1.0;
}
"""


@pytest.fixture(scope="module")
def exe(tmp_path_factory) -> Path:
    """The C reference. Skipped, with the compiler's message, where the machine cannot build a
    program of its kind (no C compiler, no OpenMP, no libmvec); where it can, a failure to build
    the reference itself is an error."""
    out = tmp_path_factory.mktemp("c")
    compiler = batch_reference.compile_command(out / "batch_reference")[0]
    if shutil.which(compiler) is None:
        pytest.skip(f"no C compiler ({compiler}) on this machine")
    (out / "probe.c").write_text(PROBE)
    probe = subprocess.run([compiler, *batch_reference.CFLAGS, str(out / "probe.c"), "-o", str(out / "probe"), "-lm"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"{compiler} cannot build an OpenMP program with libmvec's sine here: {probe.stderr.strip()}")
    return batch_reference.build(out)


def reference_rows(exe: Path, scenario, overrides: dict, tmp_path: Path) -> np.ndarray:
    params = tmp_path / "params.f64"
    rows = batch_reference.batch_parameters(scenario, overrides, batch_reference.fields(exe))
    batch_reference.write(params, scenario, rows)
    result, table = batch_reference.run(exe, params, threads=2)
    assert result["runs"] == len(rows) and result["steps"] == table[:, 0].sum()
    return table


def test_the_reference_batch_has_the_engines_metrics_on_a_monte_carlo(exe, tmp_path):
    scenario = flexjoint.load_scenario(PAPER).with_values({"sim.Ts": 1e-3, "sim.T": 3.0})
    rng = np.random.default_rng(1)
    n = 70  # a full block of 64 runs and a partial one
    overrides = {"plant.K": rng.uniform(80.0, 120.0, n), "controller.dob.cutoff": rng.uniform(30.0, 70.0, n),
                 "disturbance.tau_f[0].amplitude": rng.uniform(50.0, 150.0, n),
                 **{f"initial.{name}": rng.uniform(-0.2, 0.2, n) for name in ("q", "dq", "th", "dth")}}
    table = reference_rows(exe, scenario, overrides, tmp_path)
    engine = flexjoint.simulate_batch(scenario, overrides, threads=2, progress=False)
    np.testing.assert_array_equal(table[:, 0], scenario.steps)
    for j, name in enumerate(batch_reference.METRICS):
        # Not bit for bit: libmvec's sine and fused multiply-adds round differently.
        np.testing.assert_allclose(table[:, 1 + j], engine[name], rtol=1e-9, err_msg=name)


def test_runs_that_leave_their_bounds_stop_in_the_period_the_engine_stops_with_its_metrics(exe, tmp_path):
    scenario = flexjoint.load_scenario(PAPER).with_values({"sim.Ts": 1e-3, "sim.T": 3.0})
    # A run that does not stop; two that stop on the torque (in periods 1 and 0); one whose
    # plant is too stiff for RK4 at this Ts, stopped by its state.
    overrides = {"sim.max_abs": np.array([1e6, 120.0, 3.0, 1e6]), "plant.K": np.array([100.0, 100.0, 100.0, 1e9])}
    table = reference_rows(exe, scenario, overrides, tmp_path)
    engine = flexjoint.simulate_batch(scenario, overrides, threads=1, progress=False)
    assert list(engine["divergence_signal"]) == ["", "tau_m", "tau_m", "dq"]
    np.testing.assert_array_equal(table[:, 0], engine["steps"])
    # What a stopped run recorded before it stopped, and nothing after.
    for j, name in enumerate(batch_reference.METRICS):
        np.testing.assert_allclose(table[:, 1 + j], engine[name], rtol=1e-9, equal_nan=True, err_msg=name)


@pytest.mark.parametrize("key, value", [("controller.ismc.switching", "sat"), ("controller.dob.order", 3),
                                        ("controller.idapbc.law", "matched"), ("actuator.tau_max", 50.0)])
def test_a_composition_the_reference_is_not_written_for_is_refused_by_name(key, value):
    scenario = flexjoint.load_scenario(PAPER).with_values({key: value})
    with pytest.raises(batch_reference.NotTheReferenceLoop, match=key.replace(".", r"\.")):
        batch_reference.parameters(scenario)


def test_runs_on_different_time_grids_are_refused_by_name(exe):
    scenario = flexjoint.load_scenario(PAPER).with_values({"sim.T": 3.0})
    with pytest.raises(batch_reference.NotTheReferenceLoop, match=r"sim\.Ts"):
        batch_reference.batch_parameters(scenario, {"sim.Ts": np.array([1e-3, 1e-4])}, batch_reference.fields(exe))
