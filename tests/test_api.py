"""The Python API: simulate, the result object, the per-step Controller, divergence."""

import numpy as np
import pytest

import flexjoint as fj
from flexjoint import _core

from conftest import PAPER

SIGNALS = ["t", "q", "dq", "th", "dth", "q_d", "th_d", "tau", "u0", "u_d", "tau_m", "sigma", "dhat"]
UNSTABLE = {"controller": {"link": {"kd": 0.0}, "dob": {"order": 1, "cutoff": 50.0}}, "sim": {"T": 5.0}}


@pytest.fixture(scope="module")
def both():
    return fj.simulate(PAPER / "proposed_both.toml")


def test_result_has_every_signal_at_the_control_rate(both):
    assert list(both.columns) == SIGNALS
    for name in SIGNALS:
        assert both[name].shape == (100_000,) and both[name].dtype == np.float64
    assert np.allclose(np.diff(both["t"]), 1e-4)
    assert np.array_equal(both.e, both["q"] - both["q_d"])
    assert not both.diverged and both.steps == 100_000


def test_logged_torques_are_consistent_with_eq2(both):
    # tau_m = (B/B0) (u0 + u_d) + (1 - B/B0) tau  (eq. 2)
    ratio = 0.55 / 0.11
    expected = ratio * (both["u0"] + both["u_d"]) + (1 - ratio) * both["tau"]
    assert np.allclose(both["tau_m"], expected, rtol=1e-12, atol=1e-9)
    assert set(np.unique(both["u_d"])) <= {-110.0, 0.0, 110.0}
    assert both["sigma"][0] == 0.0


def test_decimation_keeps_every_nth_row_and_the_same_metrics(both):
    s = fj.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.decimate": 10})
    r = fj.simulate(s)
    assert len(r["t"]) == 10_000
    assert np.array_equal(r["q"], both["q"][::10])
    assert r.metrics() == both.metrics()


def test_metrics_match_the_log(both):
    m, mask = both.metrics(), both["t"] >= 2.0 - 0.5e-4
    e = both.e[mask]
    assert m["rms_e"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-9)
    assert m["max_e"] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
    assert m["iae"] == pytest.approx(np.sum(np.abs(both.e)) * 1e-4, rel=1e-9)
    assert m["peak_tau_m"] == pytest.approx(np.max(np.abs(both["tau_m"])), rel=1e-12)
    tv = np.sum(np.abs(np.diff(both["tau_m"][mask]))) / m["window"]
    assert m["tv_tau_m"] == pytest.approx(tv, rel=1e-9)
    assert m["window"] == pytest.approx(8.0, abs=1e-3)


def test_metrics_only_run_gives_the_same_metrics(both):
    r = fj.simulate(PAPER / "proposed_both.toml", log=False)
    assert r.columns == {} and r.metrics() == both.metrics()


def test_controller_gives_the_simulators_torques(both):
    ctrl = fj.Controller(PAPER / "proposed_both.toml")
    assert ctrl.Ts == 1e-4
    for replay in range(2):
        for k in range(3000):
            tau_m = ctrl.step(both["t"][k], both["q"][k], both["dq"][k], both["th"][k], both["dth"][k])
            assert tau_m == both["tau_m"][k], f"step {k}, replay {replay}"
        assert ctrl.last["sigma"] == both["sigma"][2999] and ctrl.last["dhat"] == both["dhat"][2999]
        ctrl.reset()


def test_dob_filters_are_exposed_with_unit_dc_gain():
    filters = fj.Controller(PAPER / "proposed_both.toml").dob_filters()
    for name, (a, b, c, d) in filters.items():
        a, b, c = np.array(a), np.array(b), np.array(c)
        dc = c @ np.linalg.solve(np.eye(len(b)) - a, b) + d
        assert abs(dc - 1.0) < 1e-12, name
    assert len(filters["Q"][1]) == 2 and len(filters["QGinv"][1]) == 3
    assert fj.Controller(PAPER / "ismc_nodob_mismatched.toml").dob_filters() is None


def test_divergence_is_reported_with_time_and_signal():
    r = fj.simulate(fj.scenario_from_dict(UNSTABLE))
    assert r.diverged
    assert r.divergence["signal"] in {"q", "dq", "th", "dth", "tau_m"}
    assert 0 < r.divergence["t"] < 5.0
    assert len(r["t"]) == r.steps < 50_000
    assert np.all(np.isfinite(r["q"]))
    with pytest.raises(fj.SimulationDiverged, match=r"diverged at t = .* s: (q|dq|th|dth|tau_m) = "):
        r.check()


def test_bad_core_input_is_a_value_error_not_a_crash():
    # The core reads the scenario's nested tables itself, with the schema's checks.
    raw = fj.scenario_from_dict({}).to_toml_dict()
    raw["sim"]["Ts"] = "fast"
    with pytest.raises(ValueError, match="sim.Ts: expected float, got str 'fast'"):
        _core.simulate(raw)
    raw = fj.scenario_from_dict({}).to_toml_dict()
    raw["controller"]["dob"]["order"] = 9
    with pytest.raises(ValueError, match=r"controller.dob.order = 9: allowed values are integers 1 ..= 6"):
        _core.CoreController(raw)
    with pytest.raises(TypeError, match="scenario"):
        fj.simulate(42)


def test_plot_and_csv(tmp_path, both):
    fig = both.plot(path=tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 10_000 and len(fig.axes) == 4
    path = both.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0]
    assert header.startswith("t [s],q [rad],dq [rad/s]")
    data = np.loadtxt(path, delimiter=",", skiprows=1, max_rows=5)
    assert np.allclose(data[:, 1], both["q"][:5])


def test_a_run_without_its_trajectory_says_so_and_how_to_keep_one(tmp_path, both):
    r = fj.simulate(PAPER / "proposed_both.toml", log=False)
    assert not r.logged and both.logged
    asks = {"signal 'q'": lambda: r["q"], "signal 'e'": lambda: r.e, "signal 't'": lambda: r["t"],
            "plot": lambda: r.plot(), "to_csv": lambda: r.to_csv(tmp_path / "run.csv")}
    for asked, ask in asks.items():
        with pytest.raises(fj.NoTrajectoryError) as info:
            ask()
        message = str(info.value)
        assert message.startswith(f"proposed_both: {asked} needs the trajectory, and this run kept none")
        assert "flexjoint.simulate(scenario, log=True)" in message
    assert not (tmp_path / "run.csv").exists(), "no empty CSV is written"
    assert r.metrics() == both.metrics()


def test_results_have_short_reprs(both):
    diverged = fj.simulate(fj.scenario_from_dict(UNSTABLE))
    metrics_only = fj.simulate(PAPER / "proposed_both.toml", log=False)
    assert repr(both) == ("SimulationResult('proposed_both', 100000 steps, 100000 samples of "
                          f"{', '.join(SIGNALS)}, completed)")
    assert repr(metrics_only) == "SimulationResult('proposed_both', 100000 steps, no trajectory (log=False), completed)"
    assert repr(diverged).endswith(f"diverged at t = {diverged.divergence['t']:.6g} s in {diverged.divergence['signal']})")
    assert all(len(repr(r)) < 200 for r in (both, diverged, metrics_only))


def test_analyze_and_montecarlo_are_exported_as_the_commands_are_named():
    from flexjoint.linear_analysis import analyze  # one-link scenarios and robots
    from flexjoint.montecarlo import MonteCarloResult, draw, montecarlo

    assert fj.analyze is analyze and fj.montecarlo is montecarlo and fj.MonteCarloResult is MonteCarloResult
    assert callable(draw), "the module's other names stay importable"
    assert {"analyze", "montecarlo", "Analysis", "NoTrajectoryError"} <= set(fj.__all__) <= set(dir(fj)) | {"TuneSettings"}
