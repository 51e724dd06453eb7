"""No windup under an actuator limit (docs/theory.md, "Actuator limit", T-eqs. 49-50) and the
quintic reference (T-eq. 48).

Each limited run is compared with the same gains without the limit: a loop that winds up while
the motor is clipped either falls into a limit cycle of several radians or keeps an offset after
the limit is released, and both show against the unlimited run.
"""

import numpy as np
import pytest

import flexjoint
from flexjoint.reproduce import LIMIT_TOL, limit_stats
from flexjoint.scenario import Scenario, ScenarioError, validate

from conftest import ROOT

PAPER_BOTH = ROOT / "scenarios" / "paper" / "proposed_both.toml"
TUNED = ROOT / "scenarios" / "tuned"
TAU_MAX = 700.0


def unlimited(scenario: Scenario) -> Scenario:
    """The scenario without actuator.tau_max (and a divergence threshold above the ~1e6 N m a
    stiff motor law asks for at a step, so that the unlimited run is a run, not a divergence)."""
    raw = scenario.to_toml_dict()
    raw.get("actuator", {}).pop("tau_max", None)
    raw.setdefault("sim", {})["max_abs"] = 1e9
    return Scenario(validate(raw), scenario.path)


def between(result, t0, t1=None):
    t = result["t"]
    ts = result.scenario.get("sim.Ts")
    return (t + 0.5 * ts >= t0) & (t <= (t1 if t1 is not None else np.inf) + 0.5 * ts)


def rms(x) -> float:
    return float(np.sqrt(np.mean(x**2)))


def minimum_jerk(t, amplitude, t0, duration):
    """T-eq. 48, written out here independently of the core."""
    r = np.clip((np.asarray(t, dtype=float) - t0) / duration, 0.0, 1.0)
    return amplitude * (10 * r**3 - 15 * r**4 + 6 * r**5)


def smooth_reference():
    """The smooth reference the tuned presets use (read from the file, whatever it is)."""
    return flexjoint.load_scenario(TUNED / "proposed_both.toml").get("reference.q_d")


# (a) a step under the limit stays bounded and settles like the smooth, unlimited run


@pytest.mark.parametrize("path", [PAPER_BOTH, TUNED / "proposed_both.toml"], ids=["paper", "tuned"])
def test_limited_step_is_bounded_and_settles(path):
    preset = flexjoint.load_scenario(path)
    step = flexjoint.simulate(preset.with_values({"reference.q_d": 1.0, "actuator.tau_max": TAU_MAX}))
    best = flexjoint.simulate(unlimited(preset.with_values({"reference.q_d": smooth_reference()})))
    assert not step.diverged and not best.diverged
    assert np.max(np.abs(step["q"])) < 3.0
    assert np.max(np.abs(step["tau_m"])) <= TAU_MAX
    # The window [2, 10] s is dominated by the disturbances, which the limit does not change: the
    # limited step settles to the same motion as the smooth unlimited run (ratio ~1, measured).
    # 2x leaves room for what is left of the transient; a wound-up loop is off by orders of
    # magnitude (7.5 rad against 2.3e-4 rad in docs/theory.md).
    window = between(step, 2.0)
    assert rms(step.e[window]) <= 2.0 * rms(best.e[between(best, 2.0)])
    end = between(step, 9.0)
    assert np.max(np.abs(step.e[end])) <= 2.0 * np.max(np.abs(best.e[between(best, 9.0)])) + 1e-9


@pytest.mark.parametrize("path", [PAPER_BOTH, TUNED / "proposed_both.toml"], ids=["paper", "tuned"])
def test_limit_never_reached_leaves_the_step_unchanged(path):
    """Unclipped, the conditioning must change nothing: with a limit above the unlimited peak the
    run is the unlimited one bit for bit."""
    step = flexjoint.load_scenario(path).with_values({"reference.q_d": 1.0})
    free = flexjoint.simulate(unlimited(step))
    peak = float(np.max(np.abs(free["tau_m"])))
    limited = flexjoint.simulate(step.with_values({"actuator.tau_max": 2.0 * peak, "sim.max_abs": 1e9}))
    assert limit_stats(limited)["time_at_limit"] == 0.0
    assert np.array_equal(limited["tau_m"], free["tau_m"])
    assert np.array_equal(limited["q"], free["q"])


def test_limit_never_reached_leaves_a_fast_smooth_reference_unchanged():
    preset = flexjoint.load_scenario(TUNED / "proposed_none.toml")
    free = flexjoint.simulate(unlimited(preset))
    peak = float(np.max(np.abs(free["tau_m"])))
    limited = flexjoint.simulate(preset.with_values({"actuator.tau_max": 2.0 * peak}))
    assert np.array_equal(limited["tau_m"], free["tau_m"])


# (b) a limit hit for a while and released leaves no lasting offset

#: preset, tau_max [N m] low enough that a 1 rad step is clipped for a while, and the time at the
#: limit that shows it is [s]. Below some limit (with the tuned gains of this writing about 500 N m
#: for the proposed controller, 350 N m for IDA-PBC) the loop no longer comes off the limit at all.
RELEASED = [("proposed_none", 540.0, 0.03), ("idapbc_none", 400.0, 0.1)]


@pytest.mark.parametrize("name, tau_max, min_time", RELEASED, ids=[r[0] for r in RELEASED])
def test_released_limit_leaves_no_offset(name, tau_max, min_time):
    preset = flexjoint.load_scenario(TUNED / f"{name}.toml").with_values({"reference.q_d": 1.0})
    free = flexjoint.simulate(unlimited(preset))
    limited = flexjoint.simulate(preset.with_values({"actuator.tau_max": tau_max}))
    assert not limited.diverged
    at_limit = np.abs(limited["tau_m"]) >= tau_max - LIMIT_TOL
    assert limit_stats(limited)["time_at_limit"] > min_time, "the limit is hit for a while"
    assert np.max(np.abs(free["tau_m"])) > tau_max, "the unlimited run needs more than the limit"
    assert not at_limit[between(limited, 2.0)].any(), "and released before the metrics window"
    late = between(limited, 8.0)
    assert np.max(np.abs(limited.e[late] - free.e[late])) < 1e-6
    assert abs(limited.e[-1]) < 1e-6 + abs(free.e[-1])


# (c) the quintic reference


@pytest.mark.parametrize("amplitude, t0, duration", [(1.0, 0.0, 0.5), (-0.8, 0.2, 0.6)])
def test_controller_reports_the_minimum_jerk_reference(amplitude, t0, duration):
    scenario = flexjoint.load_scenario(TUNED / "proposed_none.toml").with_values(
        {"reference.q_d": [{"kind": "quintic", "amplitude": amplitude, "t0": t0, "duration": duration}]})
    ctrl = flexjoint.Controller(scenario)
    times = [0.0, t0 + 0.1 * duration, t0 + 0.25 * duration, t0 + 0.5 * duration, t0 + 0.8 * duration,
             t0 + duration, t0 + duration + 1.0]
    for t in times:
        ctrl.reset()  # a step must follow the last by Ts; after a reset, any time is t0
        ctrl.step(t, q=0.0, dq=0.0, th=0.0, dth=0.0)
        assert ctrl.last["status"] == flexjoint.FaultStatus.OK
        assert ctrl.last["q_d"] == pytest.approx(minimum_jerk(t, amplitude, t0, duration), abs=1e-12), t
    # half-way the move is at half its amplitude; the logged q_d is the same curve throughout
    assert minimum_jerk(t0 + 0.5 * duration, amplitude, t0, duration) == pytest.approx(amplitude / 2)
    run = flexjoint.simulate(scenario)
    np.testing.assert_allclose(run["q_d"], minimum_jerk(run["t"], amplitude, t0, duration), rtol=0, atol=1e-12)


@pytest.mark.parametrize("term", [{"kind": "quintic", "amplitude": 1.0},
                                  {"kind": "quintic", "amplitude": 1.0, "duration": 0.0}],
                         ids=["missing", "zero"])
def test_quintic_without_duration_is_refused(term):
    preset = flexjoint.load_scenario(TUNED / "proposed_none.toml")
    with pytest.raises(ScenarioError, match=r"reference\.q_d\[0\]\.duration"):
        preset.with_values({"reference.q_d": [term]})


def test_quintic_without_duration_is_refused_in_a_file(write_toml):
    with pytest.raises(ScenarioError, match=r"reference\.q_d\[0\]\.duration"):
        flexjoint.load_scenario(write_toml('[reference]\nq_d = [{ kind = "quintic", amplitude = 1.0 }]\n'))
