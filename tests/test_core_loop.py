"""The core's bookkeeping of a closed loop as the Python plant loop uses it (``_core.Metrics``,
``_core.DivergenceCheck``, ``_core.Signal``, ``_core.Disturbances``; docs/backends.md): the same
numbers, bit for bit, as the built-in simulator's, and the same rules."""

import math
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint import _core
from flexjoint.backends import run_loop
from flexjoint.batch import METRICS
from flexjoint.names import LOG_COLUMNS, METRIC_DOCS, METRIC_NAMES, STATE_NAMES as STATE, UNITS

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper"
SCENARIOS = sorted(p.stem for p in PAPER.glob("*.toml"))

#: A reference with every kind of term (a quintic move, a step, a delayed sine, a constant).
MIXED_REFERENCE = [
    {"kind": "quintic", "amplitude": 0.8, "t0": 0.1, "duration": 0.4},
    {"kind": "step", "amplitude": 0.2, "t0": 0.7},
    {"kind": "sine", "amplitude": 0.05, "omega": 7.0, "phase": 0.3, "t0": 0.5},
    {"kind": "constant", "amplitude": 0.01},
]


def _bits(a):
    return np.asarray(a, dtype=float).view(np.uint64)


def _same_metrics(a: dict, b: dict) -> None:
    assert list(a) == list(b) == list(METRIC_NAMES)
    for name in METRIC_NAMES:
        assert _bits(a[name]) == _bits(b[name]), f"{name}: {a[name]!r} != {b[name]!r}"


class ReplayPlant:
    """A plant that replays the built-in simulator's trajectory: the loop then measures what the
    core measured, so everything it computes must be the core's, bit for bit."""

    def __init__(self, run):
        self.x = np.column_stack([run[n] for n in STATE])
        self.tau_m = run["tau_m"]
        self.k = 0

    def reset(self, x0):
        assert np.array_equal(x0, self.x[0])
        self.k = 0

    def state(self):
        return self.x[min(self.k, len(self.x) - 1)]

    def advance(self, t, tau_m):
        assert _bits(tau_m) == _bits(self.tau_m[self.k]), f"period {self.k}: the torque differs"
        self.k += 1


# -- names, once ------------------------------------------------------------------------------


def test_metric_names_are_the_cores_everywhere():
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 0.1, "sim.metrics_from": 0.05})
    assert list(flexjoint.simulate(s, log=False).metrics()) == list(METRIC_NAMES)
    assert list(METRIC_DOCS) == list(METRIC_NAMES) and METRICS == METRIC_NAMES
    batch = flexjoint.simulate_batch(s, {"plant.K": [100.0, 120.0]})
    assert all(len(batch[name]) == 2 for name in METRIC_NAMES)
    assert list(flexjoint.simulate(s).columns) == list(LOG_COLUMNS)
    assert set(UNITS) == set(LOG_COLUMNS) | {"e"}  # every column has a unit, e = q - q_d too


# -- metrics ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_python_loop_is_the_core_loop_bit_for_bit(name):
    # The loop measures what the core measured (the replayed states), so its controller, log,
    # metrics and order of checks give the core's numbers exactly.
    s = flexjoint.load_scenario(PAPER / f"{name}.toml").with_values({"sim.T": 3.0, "sim.metrics_from": 1.0})
    core = flexjoint.simulate(s).check()
    replayed = run_loop(s, ReplayPlant(core)).check()
    assert replayed.steps == core.steps
    for column in LOG_COLUMNS:
        assert np.array_equal(_bits(replayed[column]), _bits(core[column])), column
    _same_metrics(replayed.metrics(), core.metrics())


@pytest.mark.parametrize("decimate", [1, 7])
def test_metrics_fed_by_period_or_by_block_equal_the_cores(decimate):
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values(
        {"sim.T": 2.0, "sim.metrics_from": 0.5, "reference.q_d": MIXED_REFERENCE})
    core = flexjoint.simulate(s).check()
    block = _core.Metrics(0.5, s.get("sim.Ts"))
    block.record_columns(core.columns)
    assert block.periods == s.steps
    _same_metrics(block.summary(), core.metrics())
    # One period at a time, in two blocks, from a log kept every `decimate`-th period: the
    # metrics count every period whatever the log keeps.
    logged = run_loop(s.with_values({"sim.decimate": decimate}), ReplayPlant(core))
    _same_metrics(logged.metrics(), core.metrics())
    assert len(logged["t"]) == -(-s.steps // decimate)
    halves = _core.Metrics(0.5, s.get("sim.Ts"))
    cut = s.steps // 3
    halves.record_columns({n: c[:cut] for n, c in core.columns.items()})
    halves.record_columns({n: c[cut:] for n, c in core.columns.items()})
    _same_metrics(halves.summary(), core.metrics())


def test_metrics_follow_their_definitions():
    # Hand-computed (docs/theory.md, Metrics): Ts = 0.1 s, window t >= 0.2 s with half a period
    # of slack, so periods 2 and 3 are in it; e = q - q_d with q_d = 1.
    m = _core.Metrics(0.2, 0.1)
    periods = [  # q, th, th_d, tau_m, sigma
        (3.0, 0.0, 0.0, -9.0, 5.0), (1.0, 0.0, 0.0, 2.0, -1.0), (2.0, 3.0, 0.0, -1.0, 0.5), (-1.0, 1.0, 0.5, 4.0, -2.0)]
    for k, (q, th, th_d, tau_m, sigma) in enumerate(periods):
        out = {"q_d": 1.0, "th_d": th_d, "tau": 0.0, "u0": 0.0, "u_d": 0.0, "tau_m": tau_m, "sigma": sigma, "dhat": 0.0}
        m.record(0.1 * k, [q, 0.0, th, 0.0], out)
    want = {"rms_e": math.sqrt((1 + 4) / 2), "max_e": 2.0, "iae": 0.1 * (2 + 0 + 1 + 2), "peak_tau_m": 9.0,
            "tv_tau_m": 5.0 / 0.2, "rms_track": math.sqrt((9 + 0.25) / 2), "max_sigma": 2.0, "tv_th_d": 0.5 / 0.2,
            "window": 0.2}
    assert m.summary() == pytest.approx(want, rel=1e-15)
    assert m.periods == 4


def test_an_empty_window_gives_nan_not_zero():
    m = _core.Metrics(5.0, 0.1)
    m.record(0.0, [0.5, 0.0, 0.0, 0.0], dict.fromkeys(("q_d", "th_d", "tau", "u0", "u_d", "tau_m", "sigma", "dhat"), 0.0))
    got = m.summary()
    assert math.isnan(got["rms_e"]) and math.isnan(got["max_e"]) and math.isnan(got["tv_tau_m"])
    assert got["window"] == 0.0 and got["iae"] == pytest.approx(0.05)


def test_metrics_refuse_bad_input_by_name():
    with pytest.raises(ValueError, match=r"sim\.Ts = 0"):
        _core.Metrics(0.0, 0.0)
    with pytest.raises(ValueError, match=r"sim\.metrics_from = NaN: allowed values are finite"):
        _core.Metrics(math.nan, 1e-3)
    m = _core.Metrics(0.0, 1e-3)
    with pytest.raises(ValueError, match=r"out\[\"sigma\"\]: missing"):
        m.record(0.0, [0.0] * 4, {"q_d": 0.0, "th_d": 0.0, "tau": 0.0, "u0": 0.0, "u_d": 0.0, "tau_m": 0.0, "dhat": 0.0})
    columns = {n: np.zeros(3) for n in LOG_COLUMNS}
    with pytest.raises(ValueError, match=r"columns\[\"dhat\"\]: 2 rows, but t has 3"):
        m.record_columns({**columns, "dhat": np.zeros(2)})
    with pytest.raises(ValueError, match=r"columns\[\"u0\"\]: missing"):
        m.record_columns({n: c for n, c in columns.items() if n != "u0"})
    assert m.periods == 0  # nothing was recorded by the refused calls


# -- divergence -------------------------------------------------------------------------------


def test_divergence_check_is_the_cores_rule():
    check = _core.DivergenceCheck(10.0, 0.25)
    assert check.torque(3, 10.0) is None and check.torque(3, -10.0) is None  # |v| <= max_abs
    assert check.torque(3, 10.5) == {"t": 0.75, "signal": "tau_m", "value": 10.5}
    nan = check.torque(4, math.nan)
    assert nan["signal"] == "tau_m" and nan["t"] == 1.0 and math.isnan(nan["value"])
    assert check.state(2, [10.0, -10.0, 0.0, 0.0]) is None
    assert check.state(2, [0.0, 11.0, math.inf, 0.0]) == {"t": 0.5, "signal": "dq", "value": 11.0}  # the first
    bad = check.state(8, np.array([0.0, 0.0, 0.0, math.nan]))
    assert bad["signal"] == "dth" and bad["t"] == 2.0 and math.isnan(bad["value"])
    with pytest.raises(ValueError, match=r"sim\.max_abs = -1"):
        _core.DivergenceCheck(-1.0, 0.25)


@pytest.mark.parametrize("stop", ["tau_m", "state"])
def test_the_python_loop_stops_where_and_as_the_core_stops(stop):
    # Runs that blow up, in the torque (an unstable link gain) or in the state (a constant tau_f
    # beyond the actuator limit spins the motor up): replaying the core's states, the loop must
    # stop at the same period, in the same signal, with the same value and metrics.
    s = flexjoint.load_scenario(PAPER / "idapbc_none.toml").with_values({"sim.T": 5.0})
    s = s.with_values({"controller.link.kp": 5.0, "sim.max_abs": 1e4} if stop == "tau_m" else
                      {"actuator.tau_max": 100.0, "sim.max_abs": 150.0,
                       "disturbance.tau_f": [{"kind": "constant", "amplitude": 1000.0}]})
    core = flexjoint.simulate(s)
    assert core.diverged and (core.divergence["signal"] == "tau_m") == (stop == "tau_m")
    assert 0 < core.steps < s.steps

    # The state that ends the run is not in its log; a run with a wider bound has the same
    # trajectory up to there and goes on.
    wider = flexjoint.simulate(s.with_values({"sim.max_abs": 1e9}))
    assert wider.steps > core.steps + 1
    replayed = run_loop(s, ReplayPlant(wider))
    assert replayed.divergence == core.divergence and replayed.steps == core.steps
    assert len(replayed["t"]) == core.steps
    _same_metrics(replayed.metrics(), core.metrics())


# -- signals ----------------------------------------------------------------------------------


def _reference(t):
    """MIXED_REFERENCE written out (T-eq. 48 for the quintic)."""
    r = np.clip((t - 0.1) / 0.4, 0.0, 1.0)
    quintic = 0.8 * (10 * r**3 - 15 * r**4 + 6 * r**5)
    return quintic + np.where(t >= 0.7, 0.2, 0.0) + np.where(t >= 0.5, 0.05 * np.sin(7.0 * (t - 0.5) + 0.3), 0.0) + 0.01


def test_signal_is_the_reference_the_controller_follows():
    s = flexjoint.load_scenario(PAPER / "proposed_none.toml").with_values(
        {"sim.T": 1.5, "sim.metrics_from": 0.5, "reference.q_d": MIXED_REFERENCE})
    q_d = _core.Signal(s.to_toml_dict(), "reference.q_d")
    run = flexjoint.simulate(s)
    assert np.array_equal(_bits(q_d.values(run["t"])), _bits(run["q_d"]))
    t = np.linspace(0.0, 1.5, 1001)
    assert np.allclose(q_d.values(t), _reference(t), rtol=0, atol=1e-14)
    assert q_d.value(0.3) == q_d.values(np.array([0.3]))[0]
    h = 1e-6
    for tt in (0.2, 0.45, 0.9):  # away from the step at 0.7, whose impulse is left out
        assert q_d.derivative(tt) == pytest.approx((_reference(tt + h) - _reference(tt - h)) / (2 * h), rel=1e-6)


def test_disturbances_are_the_signals_as_the_loop_sums_them():
    s = flexjoint.load_scenario(PAPER / "proposed_both.toml")
    d = _core.Disturbances(s.to_toml_dict())
    tau_f, tau_ext = (_core.Signal(s.to_toml_dict(), f"disturbance.{k}") for k in ("tau_f", "tau_ext"))
    for t in np.linspace(0.0, 10.0, 257):
        f, e = d.at(t)
        assert (_bits(f), _bits(e)) == (_bits(tau_f.value(t)), _bits(tau_ext.value(t)))  # one sine each
        assert f == pytest.approx(100 * math.sin(5 * t), abs=1e-12) and e == pytest.approx(10 * math.sin(5 * t), abs=1e-13)
    mixed = s.with_values({"disturbance.tau_f": [{"kind": "constant", "amplitude": 2.0}, {"kind": "sine", "amplitude": 3.0, "omega": 5.0}],
                           "disturbance.tau_ext": [{"kind": "step", "amplitude": -1.0, "t0": 0.5}]})
    d = _core.Disturbances(mixed.to_toml_dict())
    for t in (0.0, 0.3, 0.5, 2.0):
        assert d.at(t) == pytest.approx((2.0 + 3.0 * math.sin(5 * t), -1.0 if t >= 0.5 else 0.0), abs=1e-14)


def test_signals_refuse_bad_terms_by_name():
    paper = flexjoint.load_scenario(PAPER / "proposed_both.toml").to_toml_dict()
    with pytest.raises(ValueError, match='field = "q_d": allowed values are reference.q_d, disturbance.tau_f, disturbance.tau_ext$'):
        _core.Signal(paper, "q_d")
    quintic = {"kind": "quintic", "amplitude": 1.0, "t0": 0.0, "duration": 0.0}
    bad = {**paper, "reference": {"q_d": [quintic]}}
    with pytest.raises(ValueError, match=r"reference\.q_d\[0\]\.duration = 0"):
        _core.Signal(bad, "reference.q_d")
    ramp = {**paper, "disturbance": {**paper["disturbance"], "tau_f": [{**quintic, "kind": "ramp"}]}}
    with pytest.raises(ValueError, match=r"disturbance\.tau_f\[0\]\.kind = 'ramp'"):
        _core.Disturbances(ramp)
