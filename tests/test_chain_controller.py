"""The per-step controller of a robot with n joints (``flexjoint.Controller`` of a scenario
with ``[[joints]]``): the simulated chain's torques from its logged measurements, bit for bit;
one fault for the robot; arguments checked by name."""

import numpy as np
import pytest

import flexjoint
from flexjoint.controller import ChainController
from flexjoint.shipped import shipped_scenarios

TWO_LINK = shipped_scenarios("n_joints") / "two_link.toml"
SIGNALS = ("q", "dq", "th", "dth")


@pytest.fixture(scope="module")
def two_link():
    # 1 s: through the start of the reference's rise, both disturbances on.
    return flexjoint.load_scenario(TWO_LINK).with_values({"sim.T": 1.0, "sim.metrics_from": 0.5})


def test_a_chain_scenario_gives_the_robots_controller(two_link):
    ctrl = flexjoint.Controller(two_link)
    assert isinstance(ctrl, ChainController)
    assert (ctrl.n_joints, ctrl.Ts) == (2, two_link.ts)
    assert isinstance(flexjoint.Controller(TWO_LINK), ChainController)
    assert type(flexjoint.Controller(shipped_scenarios("paper") / "proposed_both.toml")) is flexjoint.Controller


def test_the_logged_measurements_give_the_logged_torques_bit_for_bit(two_link):
    result = flexjoint.simulate(two_link).check()
    ctrl = flexjoint.Controller(two_link)
    t = result["t"]
    measured = {s: np.column_stack([result[f"{s}[{j}]"] for j in range(2)]) for s in SIGNALS}
    tau_m = np.column_stack([result[f"tau_m[{j}]"] for j in range(2)])
    for k in range(len(t)):
        out = ctrl.step(t[k], *(measured[s][k] for s in SIGNALS))
        assert out.tobytes() == tau_m[k].tobytes(), f"period {k}: {out} against {tau_m[k]}"
    assert ctrl.status is flexjoint.FaultStatus.OK
    assert ctrl.last["dhat"].shape == (2,)
    np.testing.assert_array_equal(ctrl.last["dhat"], [result[f"dhat[{j}]"][-1] for j in range(2)])


def test_x_of_shape_4_by_n_is_the_same_call(two_link):
    a, b = flexjoint.Controller(two_link), flexjoint.Controller(two_link)
    x = np.array([[0.3, 0.2], [0.0, 0.0], [0.4, 0.25], [0.0, 0.0]])
    np.testing.assert_array_equal(a.step(0.0, *x), b.step(0.0, x))
    np.testing.assert_array_equal(a.step(a.Ts, *x), b.step(b.Ts, x=x.tolist()))


def test_one_joints_bad_measurement_stops_the_robot_until_reset(two_link):
    ctrl = flexjoint.Controller(two_link)
    good = dict(q=[0.3, 0.2], dq=[0.0, 0.0], th=[0.35, 0.25], dth=[0.0, 0.0])
    assert np.all(ctrl.step(0.0, **good) != 0.0)
    bad = {**good, "dth": [0.0, float("nan")]}
    # The default policy is zero torque, on every joint.
    np.testing.assert_array_equal(ctrl.step(ctrl.Ts, **bad), [0.0, 0.0])
    assert (ctrl.status, ctrl.fault_joint) == (flexjoint.FaultStatus.BAD_MEASUREMENT, 1)
    np.testing.assert_array_equal(ctrl.step(2 * ctrl.Ts, **good), [0.0, 0.0])
    assert ctrl.last["status"] is flexjoint.FaultStatus.LATCHED
    ctrl.reset()
    assert np.all(ctrl.step(7.0, **good) != 0.0)
    assert (ctrl.status, ctrl.fault_joint) == (flexjoint.FaultStatus.OK, None)


@pytest.mark.parametrize("call, message", [
    (dict(q=[0.0], dq=[0.0, 0.0], th=[0.0, 0.0], dth=[0.0, 0.0]), "q must hold 2 numbers"),
    (dict(q=[0.0, 0.0], dq="00", th=[0.0, 0.0], dth=[0.0, 0.0]), "dq must be a sequence of 2 real numbers"),
    (dict(q=[0.0, 0.0], dq=[0.0, 0.0], th=[True, False], dth=[0.0, 0.0]), "th must hold real numbers"),
    (dict(q=[0.0, 0.0], dq=[0.0, 0.0], th=[0.0, 0.0]), "missing dth"),
    (dict(q=np.zeros((3, 2))), "x must hold 4 rows"),
])
def test_bad_arguments_are_named(two_link, call, message):
    with pytest.raises(TypeError, match=message):
        flexjoint.Controller(two_link).step(0.0, **call)


def test_each_joints_dob_filters(two_link):
    ctrl = flexjoint.Controller(two_link)
    first, second = ctrl.dob_filters(0), ctrl.dob_filters(1)
    assert set(first) == {"Q", "QGinv"}
    # The joints see different link inertias M_ii(q(0)), so their Q G_n^-1 differ.
    assert first["QGinv"] != second["QGinv"]
    with pytest.raises(ValueError, match="joint = 2: allowed values are 0 ..= 1"):
        ctrl.dob_filters(2)
