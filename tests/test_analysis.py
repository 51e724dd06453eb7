"""Linear analysis (flexjoint.analysis, docs/theory.md "Linear analysis") checked against the
nonlinear simulation, against analytic static gains and against the core's discretised filters."""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import flexjoint
from flexjoint import analysis as A
from flexjoint.cli import main
from flexjoint.commands.analyze import steady_amplitude

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper"


def _base(**values):
    s = flexjoint.load_scenario(PAPER / "idapbc_none.toml")  # DOB + IDA-PBC, no ISMC, no disturbance
    return s.with_values(values) if values else s


def _sine(amplitude, omega=5.0):
    return [{"kind": "sine", "amplitude": amplitude, "omega": omega}]


def test_linearize_names_and_shape():
    sys = A.linearize(_base())
    assert sys.input_labels == ["q_d", "tau_f", "tau_ext"]
    assert sys.output_labels == ["e", "th_d", "tau_m"]
    assert sys.nstates == 4 + 3 + 2  # plant, Q G_n^-1 (order 2 + 1), Q (order 2)
    assert sys.isctime()


@pytest.mark.parametrize("law,key,amplitude,extra", [
    ("paper", "tau_ext", 0.5, {}), ("paper", "tau_f", 5.0, {}), ("matched", "tau_ext", 0.5, {}),
    ("paper", "tau_ext", 0.5, {"controller.dob.input": "measured"}),
    ("paper", "tau_ext", 0.5, {"controller.dob.enabled": False, "controller.gravity_ff": True}),
])
def test_nonlinear_steady_state_amplitude_matches_linear_prediction(law, key, amplitude, extra):
    s = _base(**{f"disturbance.{key}": _sine(amplitude), "controller.idapbc.law": law, **extra})
    predicted = A.predicted_error_amplitude(s)
    predicted_discrete = A.predicted_error_amplitude(s, A.linearize(s, discrete=True))
    r = flexjoint.simulate(s).check()
    measured = steady_amplitude(r, 5.0, 6.0)  # the slowest pole decays as e^(-2.4 t)
    assert measured == pytest.approx(predicted, rel=0.05)
    # The sampled-data linearisation (core filters, ZOH plant) is closer still.
    assert measured == pytest.approx(predicted_discrete, rel=2e-3)


def test_discrete_poles_converge_to_continuous_poles_at_first_order_in_ts():
    # The ZOH loop delays the control by about Ts/2, so log(z)/Ts differs from the continuous
    # pole by O(Ts |p|) relatively: ten times smaller at Ts = 1e-5 than at 1e-4.
    def mismatch(ts):
        s = _base(**{"sim.Ts": ts})
        pc = np.linalg.eigvals(np.asarray(A.linearize(s).A))
        pd = np.linalg.eigvals(np.asarray(A.linearize(s, discrete=True).A))
        return max(np.min(np.abs(pc - np.log(z) / ts)) / abs(np.log(z) / ts) for z in pd)

    coarse, fine = mismatch(1e-4), mismatch(1e-5)
    assert coarse < 1e-2
    assert 7 < coarse / fine < 13


def test_closing_the_broken_loop_gives_the_closed_loop_poles():
    s = _base()
    loop = A.motor_reference_loop(s)
    a, b, c = (np.asarray(m) for m in (loop.A, loop.B, loop.C))
    i = loop.output_labels.index("th_d")
    assert abs(np.asarray(loop.D)[i, 0]) < 1e-12
    closed = a + b @ c[i:i + 1]  # th_d_in = th_d
    want = np.sort_complex(np.linalg.eigvals(np.asarray(A.linearize(s).A)))
    got = np.sort_complex(np.linalg.eigvals(closed))
    assert np.allclose(got, want, rtol=1e-8, atol=1e-6)


def test_motor_dc_gains_are_the_analytic_ones():
    # Link held: |K_p'|/(K + |K_f| + |K_p'|) = 10/115 (paper gains); K_p/(K_p + K) for T-eq. 15, r5 = 0.
    held, free = A.motor_dc_gains(_base())
    assert held == pytest.approx(10 / 115, rel=1e-12)
    kg = 41.16 * np.cos(1.0)
    spring = 100 * kg / (100 + kg)  # link free: the spring in series with the gravity stiffness
    assert free == pytest.approx(10 / (10 + 105 * spring / 100), rel=1e-12)
    held_m, _ = A.motor_dc_gains(_base(**{"controller.idapbc.law": "matched"}))
    assert held_m == pytest.approx(10 / 110, rel=1e-12)


def test_dob_removes_constant_disturbance_and_reference_error_at_dc():
    sys = A.linearize(_base())
    for inp in ("q_d", "tau_ext", "tau_f"):
        assert abs(A.gain(sys, inp, "e", 1e-7)) < 1e-6


def test_without_dob_static_error_matches_hand_solution():
    s = flexjoint.load_scenario(PAPER / "ismc_nodob_none.toml")
    g = A.gain(A.linearize(s), "tau_ext", "e", 0.0).real
    # Statics (deviations, q_d = 0): K (th - q) - kg q + tau_ext = 0;
    # motor at rest: u0 = tau, u0 = K_p' (th - th_d) + K_f (th - q), th_d = -k_p q.
    # Gravity is linearised at the rest point q* (T-eq. 33), not at q_d: this loop does not reach q_d.
    q_star = A.equilibrium(s)["q"]
    assert q_star < 0.5
    kp, kg, k = s.get("controller.link.kp"), 41.16 * np.cos(q_star), 100.0
    a = np.array([[-(k + kg), k], [-10 * kp + 5 + k, -10 - 5 - k]])
    q, _ = np.linalg.solve(a, [-1.0, 0.0])
    assert g == pytest.approx(q, rel=1e-10)
    assert abs(g) > 1e-3


def test_continuous_filters_discretised_match_the_core_filters():
    s = _base()
    core = flexjoint.Controller(s).dob_filters()
    dob = s.data["controller.dob"]
    cq, cg = A.dob_filters_continuous(dob["order"], dob["cutoff"], 0.441, 1.232, 100.0)
    ts = s.get("sim.Ts")
    for name, (a, b, c, d) in (("Q", cq), ("QGinv", cg)):
        ad, bd = A._zoh(a, b, ts)
        ka, kb, kc, kd = (np.atleast_2d(np.array(v, dtype=float)) for v in core[name])
        for w in (0.3, 5.0, 50.0, 500.0):
            z = np.exp(1j * w * ts)
            mine = (c @ np.linalg.solve(z * np.eye(len(ad)) - ad, bd))[0, 0] + d[0, 0]
            theirs = (kc @ np.linalg.solve(z * np.eye(len(ka)) - ka, kb.reshape(-1, 1)))[0, 0] + kd[0, 0]
            assert abs(mine - theirs) < 1e-6 * abs(theirs), (name, w)
        # ...and the ZOH step response at the first sample is the exact one of the continuous filter.
        expm = scipy.linalg.expm(np.block([[a, b], [np.zeros((1, len(a) + 1))]]) * ts)
        assert np.allclose(expm[:-1, -1], bd[:, 0])


def test_unstable_linearisation_is_reported_before_simulating(tmp_path, monkeypatch, capsys):
    bad = _base(**{"controller.link.kp": 5.0, "disturbance.tau_ext": _sine(1.0)})
    a = A.analyze(bad)
    assert not a.stable and not a.discrete_stable
    path = tmp_path / "bad.toml"
    text = (PAPER / "idapbc_none.toml").read_text()
    text = text.replace("\nkp = 1.0", "\nkp = 5.0").replace(
        "tau_ext = 0.0", 'tau_ext = [{ kind = "sine", amplitude = 1.0, omega = 5.0 }]')
    path.write_text(text)
    assert flexjoint.load_scenario(path).data == bad.data

    def refuse(*args, **kwargs):
        raise AssertionError("simulated an unstable scenario")

    monkeypatch.setattr("flexjoint.commands.analyze.simulate", refuse)
    rc = main(["analyze", str(path), "--simulate", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 1
    assert out.splitlines()[0].endswith("UNSTABLE; sampled at Ts = 0.0001 s: spectral radius "
                                        f"{a.discrete_radius:.9f} (UNSTABLE)")
    assert "nothing simulated" in out


def test_unstable_verdict_agrees_with_the_nonlinear_simulation():
    # kp = 5 linearises unstable; the nonlinear run does not settle, while kp = 1 does.
    ok = flexjoint.simulate(_base(**{"sim.T": 6.0})).check()
    bad = flexjoint.simulate(_base(**{"controller.link.kp": 5.0, "sim.T": 6.0}))
    assert np.abs(ok.e[-5000:]).max() < 1e-5
    assert bad.diverged


def test_analyze_command_writes_bode_png(tmp_path, capsys):
    rc = main(["analyze", str(PAPER / "idapbc_mismatched.toml"), "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "STABLE" in out.splitlines()[0] and "UNSTABLE" not in out
    assert "gain margin" in out and "|e/tau_ext|" in out
    png = tmp_path / "idapbc_mismatched_bode.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("ts", [1e-4, 1e-3])
def test_ismc_chattering_band_of_t_eq_18(ts):
    # |sigma| <= Ts (d_max + |d|)/B0^2 with d = (B0/B) tau_f (E6), and the band is reached.
    from flexjoint.claims import sliding_band

    s = flexjoint.load_scenario(PAPER / "proposed_matched.toml").with_values({"sim.Ts": ts, "sim.T": 4.0})
    r = flexjoint.simulate(s).check()
    band = sliding_band(s)
    assert band == pytest.approx(ts * (110 + 0.11 / 0.55 * 100) / 0.11**2)
    assert 0.98 * band < r.metrics()["max_sigma"] <= band * 1.001


def test_convergence_report_tables_every_ts_and_substep():
    from flexjoint.commands.convergence import SUBSTEPS, TS, report

    s = flexjoint.load_scenario(PAPER / "proposed_matched.toml").with_values({"sim.T": 3.0})
    text = report([s])
    rows = [line for line in text.splitlines() if line.startswith("| 1e-05") or line.startswith("| 0.00")]
    assert len(rows) == len(TS) * len(SUBSTEPS)
    assert "scales as Ts^0.9" in text or "scales as Ts^1.0" in text


def test_stiff_motor_loop_approaches_the_dobs_nominal_rejection():
    # With a stiff motor law (T-eq. 15, K_p large) th follows th_d and the closed loop tends to
    # the DOB's nominal design (T-eq. 35); with the paper's soft motor loop it is far from it.
    s = flexjoint.load_scenario(PAPER / "idapbc_mismatched.toml")
    ideal = abs(A.ideal_motor_gain(s, 5.0))
    stiff = s.with_values({"controller.idapbc.law": "matched", "controller.idapbc.Kp": 1e4})
    a = A.analyze(stiff)
    assert a.stable and a.discrete_stable
    assert abs(A.gain(A.linearize(stiff), "tau_ext", "e", 5.0)) == pytest.approx(ideal, rel=0.03)
    paper = abs(A.gain(A.linearize(s), "tau_ext", "e", 5.0))
    assert paper > 5 * ideal


@pytest.mark.parametrize("values", [
    {}, {"controller.dob.input": "measured"}, {"controller.dob.enabled": False, "controller.gravity_ff": True},
    {"controller.gravity_ff": True}, {"controller.idapbc.law": "matched", "disturbance.tau_ext": 3.0,
                                      "disturbance.tau_f": 10.0},
])
def test_rest_point_matches_the_end_of_the_nonlinear_run(values):
    # T-eq. 33 against the simulation after the transients (20 s, slowest pole about -2.8/s).
    s = _base(**{"sim.T": 20.0, **values})
    rest = A.equilibrium(s)
    r = flexjoint.simulate(s).check()
    assert r["q"][-1] == pytest.approx(rest["q"], abs=1e-7)
    assert r["th"][-1] == pytest.approx(rest["th"], abs=1e-7)
    assert r["th_d"][-1] == pytest.approx(rest["th_d"], abs=1e-6)


def test_static_offset_of_t_eq_32_and_the_baselines_static_error():
    # Command-fed DOB: q = q_d, th - th_d = -g(q_d)(1 + |K_f|/K)/|K_p'| (T-eq. 32).
    rest = A.equilibrium(_base())
    assert rest["e"] == pytest.approx(0.0, abs=1e-10)
    assert rest["th"] - rest["th_d"] == pytest.approx(-41.16 * np.sin(1.0) * 1.05 / 10, rel=1e-9)
    # Without the DOB, g(q_d)/K feed-forward does not cover the motor's offset: a static error remains.
    nodob = A.equilibrium(flexjoint.load_scenario(PAPER / "ismc_nodob_none.toml"))
    assert nodob["e"] < -0.5


def test_stability_is_not_monotone_in_the_motor_stiffness():
    # docs/theory.md: T-eq. 15 with K_p = 10 and 1e4 is stable, K_p = 100 is not.
    s = _base(**{"controller.idapbc.law": "matched"})
    verdicts = {kp: A.analyze(s.with_values({"controller.idapbc.Kp": kp})).stable for kp in (10.0, 100.0, 1e4)}
    assert verdicts == {10.0: True, 100.0: False, 1e4: True}


def test_an_unstable_loop_predicts_no_amplitude():
    a = A.analyze(_base(**{"controller.link.kp": 5.0, "disturbance.tau_ext": _sine(1.0)}))
    assert a.predicted_amplitude is None
    assert a.lines()[-1] == "predicted steady-state amplitude of e (no ISMC): unstable: no steady-state amplitude"


def test_a_loop_without_crossover_or_dob_is_described_as_such():
    a = A.analyze(_base(**{"controller.dob.enabled": False, "controller.gravity_ff": True}))
    assert not np.isfinite(a.margins["w_pm"]), "this loop has no gain crossover"
    text = "\n".join(a.lines())
    assert "no gain crossover" in text
    assert "nan rad/s" not in text and "inf deg" not in text
    assert "DOB" not in text, "no DOB wording for a loop without a DOB"
    assert text.endswith("0 rad (no sine disturbance)")


def test_analysis_repr_gives_the_headline_numbers():
    a = A.analyze(_base(**{"disturbance.tau_ext": _sine(1.0)}))
    text = repr(a)
    assert len(text) < 300
    assert text.startswith("Analysis('idapbc_none': stable, spectral radius ")
    assert f"phase margin {a.margins['pm_deg']:.4g} deg" in text and f"{a.predicted_amplitude:.5g} rad" in text


def test_analyze_simulate_without_a_sine_disturbance_says_there_is_nothing_to_compare(tmp_path, capsys):
    rc = main(["analyze", str(PAPER / "idapbc_none.toml"), "--simulate", "--out", str(tmp_path)])
    assert rc == 0
    assert "this scenario has none" in capsys.readouterr().out
