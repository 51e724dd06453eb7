"""simulate_batch: rows equal single runs bit for bit, whatever the thread count; validation;
divergence rows; trajectories of chosen runs; Ctrl-C returns the rows finished so far."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint
from flexjoint import ScenarioError, simulate_batch
from flexjoint.batch import METRICS, scenario_for

from conftest import PAPER


def base(T=2.5, Ts=1e-3):
    # The metrics window must start before the horizon ends (sim.metrics_from < sim.T).
    return flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values(
        {"sim.T": T, "sim.Ts": Ts, "sim.metrics_from": min(2.0, T / 2)})


def bits(x) -> bytes:
    return np.asarray(x, dtype=np.float64).tobytes()


def assert_row_is_single_run(result, i, scenario):
    single = flexjoint.simulate(scenario, log=False)
    for name in METRICS:
        assert bits(result[name][i]) == bits(single.metrics()[name]), (i, name)
    assert result["steps"][i] == single.steps
    assert bool(result["diverged"][i]) == single.diverged


OVERRIDES = {
    "plant.K": np.linspace(60.0, 140.0, 11),
    "controller.dob.cutoff": np.linspace(20.0, 80.0, 11),
    "disturbance.tau_f[0].amplitude": np.linspace(0.0, 150.0, 11),
    "initial.q": np.linspace(-0.2, 0.2, 11),
}


def test_rows_equal_single_runs_bit_for_bit():
    s = base()
    result = simulate_batch(s, OVERRIDES, progress=False)
    assert len(result) == 11 and result.completed.all() and not result.interrupted
    np.testing.assert_array_equal(result["plant.K"], OVERRIDES["plant.K"])
    for i in range(11):
        assert_row_is_single_run(result, i, scenario_for(s, OVERRIDES, i))


@pytest.mark.parametrize("path,values", [
    ("controller.dob.order", [1, 2, 3]),
    ("controller.link.kd", [0.1, 0.3, 0.5]),
    ("controller.idapbc.Kp_prime", [-20.0, -10.0, -5.0]),
    ("controller.ismc.d_max", [0.0, 50.0, 110.0]),
    ("model.B", [0.4, 0.55, 0.7]),
    ("disturbance.tau_ext.omega", [2.0, 5.0, 9.0]),
    ("reference.q_d[0].amplitude", [0.5, 1.0, 1.5]),
    ("sim.metrics_from", [0.0, 0.2, 0.4]),
])
def test_every_kind_of_parameter(path, values):
    s = base(T=0.5)
    result = simulate_batch(s, {path: values}, progress=False)
    for i in range(len(values)):
        assert_row_is_single_run(result, i, scenario_for(s, {path: values}, i))


def test_bit_identical_for_1_2_4_threads():
    s = base(T=0.5)
    n = 37  # not a multiple of the lane count
    overrides = {"plant.K": np.linspace(50.0, 150.0, n), "controller.ismc.d_max": np.linspace(80.0, 140.0, n)}
    results = [simulate_batch(s, overrides, threads=t, progress=False) for t in (1, 2, 4)]
    for other in results[1:]:
        for name in METRICS:
            assert bits(other[name]) == bits(results[0][name]), name
        for name in ("steps", "diverged", "completed"):
            np.testing.assert_array_equal(other[name], results[0][name])


def test_list_of_scenarios_with_different_time_grids():
    scenarios = [base(T=0.5, Ts=1e-3), base(T=0.3, Ts=1e-4),
                 flexjoint.load_scenario(PAPER / "idapbc_both.toml").with_values({"sim.T": 0.4, "sim.metrics_from": 0.2}), base(T=0.5, Ts=2e-3)]
    result = simulate_batch(scenarios, threads=2, progress=False)
    assert list(result["scenario"]) == [s.name for s in scenarios]
    for i, s in enumerate(scenarios):
        assert_row_is_single_run(result, i, s)


def test_divergence_is_a_row_not_an_error():
    s = base(T=1.0)
    result = simulate_batch(s, {"sim.max_abs": [1e6, 0.5]}, progress=False)
    assert list(result["diverged"]) == [False, True]
    single = flexjoint.simulate(scenario_for(s, {"sim.max_abs": [1e6, 0.5]}, 1), log=False)
    assert single.diverged and result["steps"][1] == single.steps
    assert result["divergence_signal"][1] == single.divergence["signal"]
    assert result["divergence_t"][1] == single.divergence["t"]
    assert result["divergence_value"][1] == single.divergence["value"]
    assert result["divergence_signal"][0] == ""
    assert np.isnan(result["divergence_t"][0])


def test_trajectories_of_chosen_runs():
    s = base(T=2.5)
    result = simulate_batch(s, OVERRIDES, trajectories=[2, 7], decimate=10, progress=False)
    assert set(result.trajectories) == {2, 7}
    for i, traj in result.trajectories.items():
        assert len(traj["t"]) == 250
        assert bits(list(traj.metrics().values())) == bits(list(result.metrics(i).values()))
        assert traj.scenario.get("plant.K") == OVERRIDES["plant.K"][i]
    with pytest.raises(IndexError, match="run 11 does not exist"):
        simulate_batch(s, OVERRIDES, trajectories=[11], progress=False)


@pytest.mark.parametrize("overrides,message", [
    ({"plant.K": [100.0, 90.0, 80.0, -1.0]}, r"overrides\['plant.K'\]\[3\] = -1.0: allowed values are finite numbers > 0"),
    ({"plant.K": [100.0, float("nan")]}, r"overrides\['plant.K'\]\[1\] = nan: allowed values are finite numbers > 0"),
    ({"controller.dob.order": [2, 2.5]}, r"overrides\['controller.dob.order'\]\[1\] = 2.5: allowed values are integers 1 ..= 6"),
    ({"controller.dob.order": [2, 7]}, r"\[1\] = 7: allowed values are integers 1 ..= 6"),
    ({"plant.stiffness": [1.0]}, r"overrides\['plant.stiffness'\]: unknown key"),
    ({"sim.Ts": [1e-3, 1e-4]}, r"overrides\['sim.Ts'\]: the time grid"),
    ({"controller.idapbc.r4": [1.0]}, r"not a gain of law 'paper'"),
    ({"controller.ismc.phi": [1.0]}, r"only with controller.ismc.switching = 'sat'"),
    ({"controller.dob.input": ["measured"]}, r"is a str, not a number"),
    ({"plant.K": [1.0, 2.0], "plant.B": [1.0]}, r"overrides\['plant.B'\]: 1 values, but 'plant.K' has 2"),
    ({"plant.K": [[1.0, 2.0]]}, r"expected a 1-D array"),
    ({"disturbance.tau_f[1].amplitude": [1.0]}, r"has 1 term\(s\); term 1 does not exist"),
    ({"plant.K": []}, r"the arrays are empty"),
    ({"model.D": [1.2, 0.0]}, r"overrides\['model.D'\]\[1\] = 0 with controller.dob.enabled: allowed values are > 0"),
])
def test_bad_overrides_name_the_key_and_the_range(overrides, message):
    with pytest.raises(ScenarioError, match=message):
        simulate_batch(base(), overrides, progress=False)


def test_bad_arguments():
    with pytest.raises(ValueError, match="threads = 0"):
        simulate_batch(base(), {"plant.K": [100.0]}, threads=0)
    with pytest.raises(ScenarioError, match="either a list of scenarios or one scenario"):
        simulate_batch([base()], {"plant.K": [100.0]})
    with pytest.raises(ScenarioError, match="the list is empty"):
        simulate_batch([])


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    result = simulate_batch(base(T=2.5), {"plant.K": [80.0, 100.0, 120.0]}, progress=False)
    df = result.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == 3
    assert list(df.columns[:2]) == ["plant.K", "rms_e"]
    assert df["rms_e"].tolist() == result["rms_e"].tolist()


def test_progress_callback_sees_every_run():
    calls = []
    result = simulate_batch(base(T=0.3), {"plant.K": np.linspace(80, 120, 20)}, progress=lambda d, n: calls.append((d, n)))
    assert result.completed.all()
    assert calls and calls[-1] == (20, 20)
    assert all(n == 20 and 0 <= d <= 20 for d, n in calls)


def test_ctrl_c_returns_the_rows_finished_so_far():
    s = base(T=10.0, Ts=1e-4)  # about 10 ms per run: 400 runs take seconds
    overrides = {"plant.K": np.linspace(80.0, 120.0, 400)}

    def interrupt(done, total):
        raise KeyboardInterrupt

    result = simulate_batch(s, overrides, threads=2, progress=interrupt)
    assert result.interrupted
    assert result.n_completed < 400
    unfinished = ~result.completed
    assert np.isnan(result["rms_e"][unfinished]).all()
    assert (result["steps"][unfinished] == 0).all()
    for i in np.flatnonzero(result.completed)[:3]:
        assert_row_is_single_run(result, i, scenario_for(s, overrides, i))


def test_mujoco_backend_is_refused():
    s = base().with_values({"sim.backend": "mujoco"})
    with pytest.raises(ScenarioError, match="builtin Rust plant only"):
        simulate_batch(s, {"plant.K": [100.0]}, progress=False)


def realistic():
    return base().with_values({
        "sensor.noise_q": 1e-4, "sensor.noise_dth": 1e-2, "sensor.counts_per_rev": 4096, "sensor.delay": 2,
        "sensor.seed": 3, "friction.viscous": 0.1, "friction.coulomb": 0.5, "actuator.tau_max": 400.0,
        "mismatch.K": 0.9,
    })


@pytest.mark.parametrize("overrides", [
    {"sensor.seed": [0, 1, 2, 2**40], "friction.coulomb": [0.0, 0.5, 1.0, 2.0]},
    {"mismatch.K": [0.8, 1.0, 1.2, 1.5], "plant.K": [90.0, 100.0, 110.0, 120.0]},
    {"mismatch.M": [0.8, 1.0, 1.2, 1.5]},
    {"actuator.tau_max": [50.0, 100.0, 200.0, 1e4], "sensor.delay": [0, 1, 5, 64]},
    {"sensor.noise_q": [0.0, 0.0, 1e-3, 1e-2], "sensor.noise_dth": [0.0, 1e-2, 0.0, 0.1],
     "sensor.counts_per_rev": [0, 0, 0, 1024], "sensor.delay": [0, 0, 0, 0], "friction.viscous": [0.0, 0.0, 0.1, 0.0],
     "friction.coulomb": [0.0, 0.0, 0.0, 0.0]},
])
def test_sensor_friction_actuator_mismatch_rows_equal_single_runs(overrides):
    s = realistic()
    result = simulate_batch(s, overrides, threads=2, progress=False)
    for i in range(4):
        assert_row_is_single_run(result, i, scenario_for(s, overrides, i))


def test_super_twisting_gains():
    s = base().with_values({"controller.ismc.switching": "super_twisting"})
    overrides = {"controller.ismc.k1": [0.5, 1.65, 3.0], "controller.ismc.k2": [50.0, 110.0, 200.0]}
    result = simulate_batch(s, overrides, progress=False)
    for i in range(3):
        assert_row_is_single_run(result, i, scenario_for(s, overrides, i))
    with pytest.raises(ScenarioError, match="k1 is used only with controller.ismc.switching = 'super_twisting'"):
        simulate_batch(base(), {"controller.ismc.k1": [1.0]})


def test_seed_beyond_2_53_is_refused_in_a_batch():
    with pytest.raises(ScenarioError, match=r"overrides\['sensor.seed'\]\[0\] = 9007199254740992: allowed values in a batch"):
        simulate_batch(realistic(), {"sensor.seed": np.array([2**53], dtype=np.int64)})


def test_a_real_sigint_returns_the_rows_finished_so_far(tmp_path):
    """Ctrl-C as the terminal sends it: SIGINT to a process running a long batch."""
    import signal
    import subprocess
    import sys

    script = tmp_path / "batch.py"
    script.write_text(f"""
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
import numpy as np, flexjoint
s = flexjoint.load_scenario({str(PAPER / "proposed_both.toml")!r})
def progress(done, total):
    if done > 0:
        print("running", flush=True)
r = flexjoint.simulate_batch(s, {{"plant.K": np.linspace(80, 120, 4000)}}, threads=2, progress=progress)
print("interrupted", r.interrupted, r.n_completed, flush=True)
""")
    child = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "running"
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=60)
    assert child.returncode == 0
    last = out.strip().splitlines()[-1].split()
    assert last[:2] == ["interrupted", "True"] and 0 < int(last[2]) < 4000


def test_progress_bar_and_silence(capsys):
    pytest.importorskip("tqdm")
    s = base(T=0.3)
    shown = simulate_batch(s, {"plant.K": [90.0, 110.0]}, progress=True)
    assert "flexjoint batch" in capsys.readouterr().err
    quiet = simulate_batch(s, {"plant.K": [90.0, 110.0]}, progress=False)
    assert capsys.readouterr().err == ""
    assert bits(shown["iae"]) == bits(quiet["iae"])


def test_a_plant_override_keeps_the_model_also_when_the_scenario_sets_none():
    # No [model] table: the model follows the plant in a scenario, but a batch override of the
    # plant changes the true plant only; the rerun scenario of a row must do the same.
    s = flexjoint.scenario_from_dict({"sim": {"T": 0.5, "Ts": 1e-3, "metrics_from": 0.25},
                                      "disturbance": {"tau_ext": 10.0}})
    overrides = {"plant.K": [80.0, 120.0]}
    result = simulate_batch(s, overrides, progress=False)
    for i in range(2):
        rerun = scenario_for(s, overrides, i)
        assert rerun.get("plant.K") == overrides["plant.K"][i] and rerun.get("model.K") == 100.0
        assert_row_is_single_run(result, i, rerun)


def test_a_metrics_window_override_past_the_horizon_is_refused():
    with pytest.raises(ScenarioError, match=r"overrides\['sim.metrics_from'\]\[1\] = 2.5: allowed values are < sim.T = 2.5"):
        simulate_batch(base(T=2.5), {"sim.metrics_from": [1.0, 2.5]}, progress=False)
