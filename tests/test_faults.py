"""The fault-safe per-step controller from Python (docs/deploy_faults.md): a bad measurement is a
status and a finite torque, the fault latches until reset, the scenario's [safety] table, and
arguments that are not numbers refused by name."""

import math

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import FaultStatus

TS = 1e-4  # the default scenario's period


def controller(**safety):
    return fj.Controller(fj.scenario_from_dict({"safety": safety} if safety else {}))


def run(ctrl, steps, t0=0.0, x=(0.0, 0.0, 0.0, 0.0)):
    return [ctrl.step(t0 + k * TS, *x) for k in range(steps)]


def test_a_nan_measurement_gives_a_finite_torque_and_a_status_that_latches():
    ctrl = controller()
    assert ctrl.Ts == TS
    run(ctrl, 10)
    assert ctrl.status == FaultStatus.OK and ctrl.last["status"] == FaultStatus.OK
    tau = ctrl.step(10 * TS, 0.0, math.nan, 0.0, 0.0)
    assert math.isfinite(tau) and tau == 0.0  # the default policy, zero
    assert ctrl.status == FaultStatus.BAD_MEASUREMENT and ctrl.last["status"] == FaultStatus.BAD_MEASUREMENT
    assert all(math.isfinite(v) for v in ctrl.last.values())
    tau = ctrl.step(11 * TS, 0.0, 0.0, 0.0, 0.0)  # a good measurement: the fault holds
    assert tau == 0.0 and ctrl.last["status"] == FaultStatus.LATCHED and ctrl.status == FaultStatus.BAD_MEASUREMENT
    for bad in ([math.inf, 0, 0, 0], [0, 0, 0, -math.inf], [0, 0, 2e3, 0]):
        c = controller()
        c.step(0.0, [0.0] * 4)
        assert math.isfinite(c.step(TS, bad)) and c.status == FaultStatus.BAD_MEASUREMENT, bad


def test_reset_clears_the_fault_and_the_loop_resumes_as_from_new():
    ctrl = controller()
    run(ctrl, 5)
    ctrl.step(5 * TS, [math.nan] * 4)
    ctrl.reset()
    assert ctrl.status == FaultStatus.OK
    x = (0.1, 0.0, 0.2, 0.0)
    assert run(ctrl, 50, t0=3.0, x=x) == run(controller(), 50, t0=3.0, x=x)
    assert ctrl.last["status"] == FaultStatus.OK


def test_a_time_that_does_not_advance_by_ts_is_a_fault():
    ctrl = controller()
    ctrl.step(0.0, [0.0] * 4)
    assert math.isfinite(ctrl.step(0.0, [0.0] * 4)) and ctrl.status == FaultStatus.BAD_TIME
    ctrl = controller(time_tolerance=0.1)
    ctrl.step(0.0, [0.0] * 4)
    ctrl.step(1.2 * TS, [0.0] * 4)
    assert ctrl.status == FaultStatus.BAD_TIME


def test_hold_and_ramp_and_the_limits():
    hold = controller(policy="hold")
    good = run(hold, 3)[-1]
    assert hold.step(3 * TS, [math.nan] * 4) == good != 0.0
    rate = 1e6  # N m/s: 100 N m a period
    scenario = fj.scenario_from_dict({"safety": {"policy": "ramp", "tau_rate_max": rate}, "actuator": {"tau_max": 250.0}})
    ramp = fj.Controller(scenario)
    torques = run(ramp, 20) + [ramp.step((20 + k) * TS, [math.nan] * 4) for k in range(5)]
    assert all(abs(t) <= 250.0 for t in torques)
    assert all(abs(b - a) <= rate * TS * (1 + 1e-12) for a, b in zip([0.0] + torques, torques))
    assert torques[-1] == 0.0 and ramp.status == FaultStatus.BAD_MEASUREMENT


def test_x_as_a_sequence_or_an_array_is_the_same_step():
    x = (0.3, -0.1, 0.35, 0.2)
    by_name, as_list, as_array, as_keyword = controller(), controller(), controller(), controller()
    for k in range(5):
        t = k * TS
        expected = by_name.step(t, q=x[0], dq=x[1], th=x[2], dth=x[3])
        assert as_list.step(t, list(x)) == expected
        assert as_array.step(np.float64(t), np.array(x)) == expected
        assert as_keyword.step(t, x=x) == expected


@pytest.mark.parametrize("call, name", [
    (lambda c: c.step("0", 0.0, 0.0, 0.0, 0.0), "t"),
    (lambda c: c.step(0.0, "1.0", 0.0, 0.0, 0.0), "q"),
    (lambda c: c.step(0.0, 0.0, None, 0.0, 0.0), "dq"),
    (lambda c: c.step(0.0, 0.0, 0.0, True, 0.0), "th"),
    (lambda c: c.step(0.0, 0.0, 0.0, 0.0, np.bool_(False)), "dth"),
    (lambda c: c.step(0.0, 0.0, 0.0, 0.0), "dth"),
    (lambda c: c.step(0.0, [0.0, "x", 0.0, 0.0]), r"x\[1\]"),
    (lambda c: c.step(0.0, np.array(["0", "0", "0", "0"])), r"x\[0\]"),
    (lambda c: c.step(0.0, "0000"), "x"),
    (lambda c: c.step(0.0, [0.0, 0.0, 0.0]), "x"),
    (lambda c: c.step(0.0, [1.0 + 0j, 0.0, 0.0, 0.0]), r"x\[0\]"),
])
def test_what_is_not_a_number_is_refused_by_name(call, name):
    ctrl = controller()
    with pytest.raises(TypeError, match=rf"Controller.step: {name} must"):
        call(ctrl)
    assert ctrl.step(0.0, 0, 0, 0, 0) == controller().step(0.0, 0.0, 0.0, 0.0, 0.0)  # integers are numbers


@pytest.mark.parametrize("safety, match", [
    ({"policy": "ramp"}, r"safety.policy = 'ramp': needs safety.tau_rate_max"),
    ({"policy": "brake"}, r"safety.policy = 'brake': allowed values are hold, zero, ramp"),
    ({"max_q": 0.0}, r"safety.max_q = 0.0: allowed values are numbers > 0 \(inf: no bound\)"),
    ({"max_dth": math.nan}, r"safety.max_dth = nan"),
    ({"time_tolerance": 1.0}, r"safety.time_tolerance = 1.0: allowed values are finite numbers in \[0, 1\)"),
    ({"tau_rate_max": -5.0}, r"safety.tau_rate_max = -5.0"),
    ({"tau_max": 1.0}, r"safety.tau_max: unknown key"),
])
def test_bad_safety_keys_are_refused(safety, match):
    with pytest.raises(fj.ScenarioError, match=match):
        fj.scenario_from_dict({"safety": safety})


def test_the_safety_table_reaches_the_core_and_infinite_bounds_are_no_bounds():
    ctrl = controller(max_q=math.inf, max_dq=math.inf, max_th=math.inf, max_dth=math.inf)
    ctrl.step(0.0, [0.0] * 4)
    assert ctrl.step(TS, [1e5, 0.0, 1e5, 0.0]) != 0.0 and ctrl.status == FaultStatus.OK
    tight = controller(max_th=0.5)
    tight.step(0.0, [0.0] * 4)
    tight.step(TS, [0.0, 0.0, 0.6, 0.0])
    assert tight.status == FaultStatus.BAD_MEASUREMENT
    with pytest.raises(fj.ScenarioError, match="safety.max_q"):
        fj.simulate_batch(fj.scenario_from_dict({"sim": {"T": 0.01, "metrics_from": 0.0}}), {"safety.max_q": [1.0, 2.0]})


def test_the_python_examples_of_docs_deploy_faults_run(monkeypatch):
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    text = (root / "docs" / "deploy_faults.md").read_text(encoding="utf-8")
    # The blocks in order, as one program: the robot's example uses the first one's imports.
    code = "\n".join(block.split("```", 1)[0] for block in text.split("```python\n")[1:])
    monkeypatch.chdir(root)
    exec(compile(code, "docs/deploy_faults.md", "exec"), {})
