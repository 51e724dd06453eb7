"""Scenarios with n joints from Python: loading and its errors, the run and its per-joint log
and metrics, and a chain of one joint against the one-link scenario it is."""

import math

import numpy as np
import pytest

import flexjoint
from flexjoint.chain import ChainResult, ChainScenario
from flexjoint.scenario import ScenarioError
from flexjoint.shipped import shipped_scenarios

N_JOINTS = shipped_scenarios("n_joints")
TWO_LINK = N_JOINTS / "two_link.toml"
SEVEN_JOINT = N_JOINTS / "seven_joint.toml"


@pytest.fixture(scope="module")
def two_link() -> ChainScenario:
    return flexjoint.load_scenario(TWO_LINK)


def test_a_file_with_joints_loads_as_a_chain(two_link):
    assert isinstance(two_link, ChainScenario)
    assert (two_link.n_joints, two_link.steps, two_link.ts) == (2, 5000, 1e-3)
    assert flexjoint.load_scenario(SEVEN_JOINT).n_joints == 7


def test_a_run_logs_every_joint_and_measures_each(two_link):
    result = flexjoint.simulate(two_link)
    assert isinstance(result, ChainResult)
    result.check()
    assert list(result.columns)[:3] == ["t", "q[0]", "dq[0]"]
    assert {f"tau_m[{j}]" for j in range(2)} <= set(result.columns)
    assert len(result["t"]) == two_link.steps
    np.testing.assert_array_equal(result["e[1]"], result["q[1]"] - result["q_d[1]"])
    metrics = result.metrics()
    assert len(metrics["rms_e"]) == 2 and all(math.isfinite(v) for v in metrics["rms_e"])
    # The metrics are the log's, joint by joint (T-eq. 21 over the window [2, 5] s).
    t = result["t"]
    window = t >= 2.0 - 0.5e-3
    for joint in range(2):
        rms = float(np.sqrt(np.mean(result.e(joint)[window] ** 2)))
        assert metrics["rms_e"][joint] == pytest.approx(rms, rel=1e-12)
    with pytest.raises(KeyError, match="no such signal"):
        result["q[2]"]


def test_each_joint_follows_its_reference(two_link):
    result = flexjoint.simulate(two_link).check()
    for joint in range(2):
        # The references move by 0.9 and 0.4 rad; the controllers keep within a few percent.
        assert max(abs(result.e(joint))) < 0.1 * (0.9, 0.4)[joint] + 0.05, joint


@pytest.mark.parametrize(("key", "value", "message"), [
    ("joints[1].mass", -1.0, r"joints\[1\]\.mass = -1\.0: allowed values are finite numbers > 0"),
    ("joints[0].K", 0.0, r"joints\[0\]\.K = 0\.0: allowed values are finite numbers > 0"),
    ("joints[1].controller.dob.cutoff", -5.0, r"joints\[1\]\.controller\.dob\.cutoff = -5\.0"),
    ("controller.link.kd", -1.0, r"^controller\.link\.kd = -1\.0"),
    ("joints[0].controller.gravity_ff", True, r"joints\[0\]\.controller\.gravity_ff"),
    ("joints[1].controller.ismc.enabled", False, r"joints\[1\]\.controller: its composition .* differs from joints\[0\]'s"),
    ("joints[0].sim.T", 2.0, r"joints\[0\]\.sim: not allowed in a joint's table"),
    ("joints[0].colour", "red", r"joints\[0\]\.colour: unknown key"),
])
def test_errors_name_the_joint_and_the_key(two_link, key, value, message):
    with pytest.raises(ScenarioError, match=message):
        two_link.with_values({key: value})


def test_a_file_with_joints_and_a_plant_table_is_refused(two_link):
    with pytest.raises(ScenarioError, match=r"^plant: not used with \[\[joints\]\]"):
        two_link.with_values({"plant.K": 100.0})


def test_a_shared_change_reaches_every_joint_that_does_not_override_it(two_link):
    no_ismc = flexjoint.simulate(two_link.with_values({"controller.ismc.enabled": False})).check()
    assert all(v == 0.0 for v in no_ismc.metrics()["max_sigma"])


def pendulum_chain(plant: dict) -> dict:
    """A chain of one joint whose link is the one-link plant: a pendulum about z hanging along
    +x under gravity along +x, M = izz + m l^2, mgl = m g0 l; the mass puts half of M in m l^2."""
    g0 = 9.81
    mass = 2 * plant["mgl"] ** 2 / (plant["M"] * g0**2)
    length = plant["mgl"] / (mass * g0)
    izz = plant["M"] - mass * length**2
    return {"gravity": [g0, 0.0, 0.0], "joint": {
        "axis": [0.0, 0.0, 1.0], "mass": mass, "com": [length, 0.0, 0.0], "inertia": [0.1, 0.1, izz, 0.0, 0.0, 0.0],
        "K": plant["K"], "D": plant["D"], "B": plant["B"]}}


def test_a_chain_of_one_joint_is_the_one_link_scenario():
    """The paper's proposed_both as a chain of one joint: the same trajectories within 1e-9 rad
    (ABA rounds differently from eq. 1; the nominal model is the same M and no gravity
    feed-forward is on)."""
    one_link = flexjoint.load_scenario(shipped_scenarios("paper") / "proposed_both.toml").with_values({"sim.T": 3.0})
    raw = one_link.to_toml_dict()
    plant = raw.pop("plant")
    raw.pop("model")
    raw.pop("mismatch", None)  # all factors 1: the plant is the model
    plant.pop("preset", None)
    chain = pendulum_chain(plant)
    raw["robot"] = {"gravity": chain["gravity"]}
    raw["joints"] = [chain["joint"]]
    as_chain = flexjoint.simulate(ChainScenario.from_dict(raw)).check()
    reference = flexjoint.simulate(one_link).check()
    for signal in ("q", "th", "tau_m", "dhat"):
        scale = max(1.0, float(np.max(np.abs(reference[signal]))))
        assert float(np.max(np.abs(as_chain[f"{signal}[0]"] - reference[signal]))) <= 1e-9 * scale, signal


def test_a_joints_motor_friction_acts_on_that_joint(two_link):
    rubbing = two_link.with_values({"joints[1].friction.viscous": 0.5, "joints[1].friction.coulomb": 1.0,
                                    "joints[1].friction.speed": 0.05})
    plain, rubbed = flexjoint.simulate(two_link, log=False).metrics(), flexjoint.simulate(rubbing, log=False).metrics()
    assert rubbed["rms_e"][1] != plain["rms_e"][1]
    # The elbow's friction reaches the shoulder only through the links: a small change there.
    assert abs(rubbed["rms_e"][0] / plain["rms_e"][0] - 1) < abs(rubbed["rms_e"][1] / plain["rms_e"][1] - 1)


def test_a_sensor_on_the_joints_is_reproducible_by_its_seed(two_link):
    noisy = two_link.with_values({"sensor.noise_q": 1e-4, "sensor.counts_per_rev": 65536, "sensor.seed": 3})
    exact, first, again = (flexjoint.simulate(s, log=False).metrics() for s in (two_link, noisy, noisy))
    assert first == again
    assert first["rms_e"] != exact["rms_e"]
    other = flexjoint.simulate(noisy.with_values({"sensor.seed": 4}), log=False).metrics()
    assert other["rms_e"] != first["rms_e"]
