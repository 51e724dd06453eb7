"""Batches and Monte Carlo studies of a robot with n joints: rows equal to single runs bit for
bit, whatever the threads; overrides by the keys of ``ChainScenario.with_values``, which change
the true robot only; errors that name the run and the key."""

import numpy as np
import pytest

import flexjoint
from flexjoint.chain import ChainScenario
from flexjoint.chain_batch import chain_scenario_for
from flexjoint.montecarlo import montecarlo
from flexjoint.scenario import ScenarioError
from flexjoint.shipped import shipped_scenarios

TWO_LINK = shipped_scenarios("n_joints") / "two_link.toml"
METRICS = ("rms_e", "max_e", "peak_tau_m", "tv_tau_m")


@pytest.fixture(scope="module")
def two_link() -> ChainScenario:
    return flexjoint.load_scenario(TWO_LINK).with_values({"sim.T": 2.5})


@pytest.fixture(scope="module")
def overrides():
    return {"joints[1].K": np.array([100.0, 80.0, 130.0]), "controller.dob.cutoff": np.array([30.0, 20.0, 40.0])}


@pytest.fixture(scope="module")
def batch(two_link, overrides):
    return flexjoint.simulate_batch(two_link, overrides, threads=2, trajectories=[1])


def test_rows_are_per_joint_and_equal_the_single_runs(two_link, overrides, batch):
    assert (len(batch), batch.n_joints) == (3, 2)
    assert {"rms_e[0]", "rms_e[1]", "divergence_joint"} <= set(batch.columns)
    assert batch.parameters == list(overrides)
    for i in range(3):
        single = flexjoint.simulate(chain_scenario_for(two_link, overrides, i), log=False).metrics()
        assert batch.metrics(i) == single, f"run {i}"
    assert batch.trajectories[1].metrics() == batch.metrics(1)
    # The overrides act: the elbow's stiffness and the observers' cut-off change the errors.
    assert len({batch["rms_e[1]"][i] for i in range(3)}) == 3


def test_rows_do_not_depend_on_the_threads(two_link, overrides, batch):
    one = flexjoint.simulate_batch(two_link, overrides, threads=1)
    for name in METRICS:
        for j in range(2):
            assert one[f"{name}[{j}]"].tobytes() == batch[f"{name}[{j}]"].tobytes()


def test_an_override_of_the_robot_leaves_the_controllers_model(two_link):
    run = chain_scenario_for(two_link, {"joints[1].K": [80.0]}, 0)
    assert (run.get("joints[1].K"), run.get("joints[1].model.K")) == (80.0, 100.0)
    frozen = flexjoint.simulate(run, log=False).metrics()
    known = flexjoint.simulate(two_link.with_values({"joints[1].K": 80.0}), log=False).metrics()
    assert frozen["rms_e"][1] != known["rms_e"][1]
    # The base run itself, its model written out, is the scenario's run.
    same = chain_scenario_for(two_link, {"joints[1].K": [100.0]}, 0)
    assert flexjoint.simulate(same, log=False).metrics() == flexjoint.simulate(two_link, log=False).metrics()


def test_a_list_of_chains_runs_and_a_mixed_list_is_refused(two_link):
    other = two_link.with_values({"joints[0].controller.ismc.d_max": 2.0})
    rows = flexjoint.simulate_batch([two_link, other], threads=1)
    assert list(rows["scenario"]) == [two_link.name, other.name]
    assert rows.metrics(1) == flexjoint.simulate(other, log=False).metrics()
    with pytest.raises(ScenarioError, match=r"scenarios\[1\]: a batch runs one-link scenarios or scenarios with \[\[joints\]\]"):
        flexjoint.simulate_batch([two_link, shipped_scenarios("paper") / "proposed_both.toml"])


@pytest.mark.parametrize("overrides, message", [
    ({"joints[1].K": [100.0, -1.0]}, r"run 1: joints\[1\]\.K = -1\.0: allowed values are"),
    ({"joints[2].K": [100.0]}, r"there are 2 joints"),
    ({"sim.Ts": [1e-3]}, r"one time grid"),
    ({"joints[0].K": [1.0, 2.0], "joints[1].K": [1.0]}, r"every array needs one value per run"),
])
def test_bad_overrides_name_the_run_and_the_key(two_link, overrides, message):
    with pytest.raises(ScenarioError, match=message):
        flexjoint.simulate_batch(two_link, overrides)


def test_a_monte_carlo_study_of_the_robot_replays_its_runs(two_link, tmp_path):
    study = two_link.with_values({"montecarlo.vary": [
        {"key": "joints[0].K", "dist": "uniform", "fraction": 0.2},
        {"key": "joints[1].mass", "dist": "normal", "fraction": 0.1},
        {"key": "joints[0].disturbance.tau_f[0].amplitude", "dist": "uniform", "fraction": 0.5},
        {"key": "joints[1].controller.ismc.phi", "dist": "uniform", "fraction": 0.5},  # the shared value's
    ], "montecarlo.error_bound": 0.05})
    result = montecarlo(study, 6, seed=3)
    assert np.all(np.abs(result.draws["joints[0].K"] / study.get("joints[0].K") - 1.0) <= 0.2)
    assert np.all(np.abs(result.draws["joints[1].controller.ismc.phi"] - 1.0) <= 0.5)
    summary = result.summary()
    assert summary["runs"] == 6 and summary["error_bound"] == 0.05
    worst_rms = np.maximum(result.batch["rms_e[0]"], result.batch["rms_e[1]"])
    np.testing.assert_array_equal(result.per_run("rms_e"), worst_rms)
    assert summary["meets_bound"] == np.mean(worst_rms <= 0.05)
    worst = result.worst()
    assert worst[0] == int(np.argmax(worst_rms))
    replay = flexjoint.simulate(result.run_scenario(worst[0]), log=False).metrics()
    assert replay == result.batch.metrics(worst[0])


def test_a_monte_carlo_key_the_file_does_not_set_is_refused(two_link):
    study = two_link.with_values({"montecarlo.vary": [{"key": "joints[0].actuator.tau_max", "dist": "uniform", "fraction": 0.1}]})
    with pytest.raises(ScenarioError, match=r"montecarlo.vary\[0\].key = 'joints\[0\].actuator.tau_max': not a number this scenario's file sets"):
        montecarlo(study, 2, seed=0)


def test_the_montecarlo_command_writes_a_robots_worst_runs_that_replay(two_link, tmp_path):
    import json

    import tomli_w

    from flexjoint.cli import main

    raw = two_link.to_toml_dict()
    raw["montecarlo"] = {"vary": [{"key": "joints[1].B", "dist": "uniform", "fraction": 0.3}], "worst": 1}
    path = tmp_path / "arm.toml"
    path.write_text(tomli_w.dumps(raw))
    assert main(["montecarlo", str(path), "--n", "4", "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    (worst,) = summary["worst_runs"]
    replay = flexjoint.simulate(flexjoint.load_scenario(worst["scenario"]), log=False).metrics()
    assert max(replay["rms_e"]) == worst["rms_e"]
