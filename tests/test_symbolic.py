"""Symbolic checks of the IDA-PBC derivation (paper eqs. 15-27, docs/theory.md T-eqs. 11-16)
and of the core's implementation of it, at random states and gains."""

import itertools

import numpy as np
import pytest
import sympy as sp

import flexjoint
from flexjoint import symbolic as S


def test_matching_rows_1_to_3_hold_identically_with_corrected_rd():
    # (a) eq. 15 with J_d, R_d of eq. 26 (R_d(2,2) = D/M^2, E3) and H_d of eq. 24.
    res = S.matching_residual(corrected=True)
    assert res.shape == (4, 1)
    assert all(sp.simplify(r) == 0 for r in res)


def test_printed_rd22_breaks_row_2_unless_m_is_1():
    # E3: with R_d(2,2) = D/M as printed, row 2 leaves D q' (M - 1)/M.
    res = S.matching_residual(corrected=False)
    assert sp.simplify(res[0]) == 0 and sp.simplify(res[2]) == 0
    assert sp.simplify(res[1] - S.D * S.dq * (S.M - 1) / S.M) == 0
    assert sp.simplify(res[1].subs(S.M, 1)) == 0


def test_jd_is_skew_symmetric():
    # (b)
    jd = S.interconnection()
    assert sp.simplify(jd + jd.T) == sp.zeros(4, 4)
    assert jd != sp.zeros(4, 4)


def test_rd_is_psd_exactly_when_r5_is_zero():
    # (c), E4: every principal minor >= 0 only on r5 = 0.
    assert S.psd_set_r5() == sp.FiniteSet(0)
    rd = S.damping(True)
    vals = {S.M: 0.441, S.D: 1.232, S.r4: 515.0}
    for r5 in (0.0, 1e-3, 0.025, 0.227, 2.0):
        eig = np.linalg.eigvalsh(np.array(rd.subs({**vals, S.r5: r5}), dtype=float))
        assert (eig.min() >= -1e-12) == (r5 == 0.0), (r5, eig)


def test_beta_achieves_target_dynamics_and_energy_decreases_for_r5_zero():
    # x' = F + G beta equals (J_d - R_d) grad H_d in all four rows (eq. 16)...
    assert S.closed_loop_residual(True) == sp.zeros(4, 1)
    # ...and dH_d/dt = -D q'^2 - r4 B0^2 th'^2 <= 0 when r5 = 0 (eq. 18).
    rate = S.energy_rate(True).subs(S.r5, 0)
    assert sp.simplify(rate + S.D * S.dq**2 + S.r4 * S.B0**2 * S.dth**2) == 0


def test_beta_equals_implemented_matched_law_symbolically():
    # (d), symbolic half: eq. 17 gives T-eq. 15 term by term.
    assert sp.simplify(S.beta() - S.matched_law()) == 0


def _scenario(law, gains, model, kp=1.0, kd=0.2, dob=True):
    return flexjoint.scenario_from_dict({
        "plant": model, "model": model,
        "controller": {"B0": gains.pop("B0"), "link": {"kp": kp, "kd": kd},
                       "idapbc": {"law": law, **gains},
                       "dob": {"enabled": dob}, "ismc": {"enabled": False}},
    })


def test_rust_matched_law_equals_symbolic_beta_at_random_states():
    # (d), numeric half: the core's u0 (and tau_m, eq. 2) against lambdified beta.
    rng = np.random.default_rng(3)
    f = S.numeric_law()
    for _ in range(6):
        model = {"M": rng.uniform(0.1, 2), "mgl": rng.uniform(0, 50), "K": rng.uniform(10, 500),
                 "D": rng.uniform(0.1, 5), "B": rng.uniform(0.2, 2)}
        gains = {"B0": rng.uniform(0.05, 0.5), "Kp": rng.uniform(0.5, 50), "r4": rng.uniform(0, 1e3),
                 "r5": rng.uniform(0, 1)}
        g = dict(gains)
        ctrl = flexjoint.Controller(_scenario("matched", gains, model))
        for k in range(50):
            x = rng.uniform(-3, 3, 4)
            t = k * 1e-4
            tau_m = ctrl.step(t, *x)
            last = ctrl.last
            want = f(*x, last["th_d"], model["M"], model["D"], model["K"], g["B0"], g["Kp"], g["r4"], g["r5"])
            assert last["u0"] == pytest.approx(want, rel=1e-12, abs=1e-9)
            tau = model["K"] * (x[2] - x[0]) + model["D"] * (x[3] - x[1])
            ratio = model["B"] / g["B0"]
            assert tau_m == pytest.approx(ratio * want + (1 - ratio) * tau, rel=1e-12, abs=1e-8)


def test_rust_paper_law_equals_printed_eq27():
    rng = np.random.default_rng(4)
    f = sp.lambdify((S.q, S.dq, S.th, S.dth, S.th_d, S.Kp_prime, S.Kd, S.Kf), S.paper_gain_law(), "numpy")
    model = {"M": 0.441, "mgl": 41.16, "K": 100.0, "D": 1.232, "B": 0.55}
    gains = {"B0": 0.11, "Kp_prime": -10.0, "Kd": -5.0, "Kf": -5.0}
    ctrl = flexjoint.Controller(_scenario("paper", dict(gains), model))
    for k in range(100):
        x = rng.uniform(-3, 3, 4)
        ctrl.step(k * 1e-4, *x)
        assert ctrl.last["u0"] == pytest.approx(f(*x, ctrl.last["th_d"], -10.0, -5.0, -5.0), rel=1e-12, abs=1e-9)


def test_printed_eq27_differs_by_exactly_the_e5_terms():
    # (e): beta - eq. 27 = -2 D q' - 2 K_p (th - th_d) - 2 r5 (B0 - 1)[K_p (th - th_d) + K (th - q)].
    assert sp.simplify(S.beta() - S.printed_law() - S.e5_difference()) == 0
    # All three corrections of E5 are needed and sufficient.
    assert sp.simplify(S.corrected_printed_law() - S.beta()) == 0
    for n in range(len(S.E5_CORRECTIONS)):
        for subset in itertools.combinations(S.E5_CORRECTIONS, n):
            assert sp.simplify(S.corrected_printed_law(subset) - S.beta()) != 0, subset
    with pytest.raises(ValueError, match="unknown"):
        S.corrected_printed_law(["flip everything"])


def test_printed_gains_contradict_eq25_under_eq27_but_not_under_corrected_law():
    g = S.paper_gains()
    # Eq. 27 as printed: K_f = -5 means r5 = 0.025 < 1/2, so K_p' = -10 needs K_p < 0.
    assert g.printed["r5"] == pytest.approx(0.025)
    assert g.printed["Kp"] < 0
    # Corrected law: K_p > 0, but r5 > 0, so R_d is indefinite (E4).
    assert g.corrected["Kp"] == pytest.approx(10 / 1.05)
    assert g.corrected["r5"] == pytest.approx(5 / 22)
    assert g.corrected["r4"] == pytest.approx(6.232 / 0.11**2)
    # The corrected law with these values reproduces K_p', K_d, K_f term by term (the q' term aside).
    law = S.matched_law().subs({S.Kp: g.corrected["Kp"], S.r4: g.corrected["r4"], S.r5: g.corrected["r5"],
                                S.B0: 0.11, S.D: 1.232, S.K: 100.0})
    paper = S.paper_gain_law().subs({S.Kp_prime: -10.0, S.Kd: -5.0, S.Kf: -5.0})
    diff = sp.expand(law - paper)
    assert abs(float(diff.coeff(S.dq)) + 2 * 1.232) < 1e-12
    assert abs(float(sp.expand(diff + 2 * 1.232 * S.dq).subs({S.q: 0.3, S.th: -1.1, S.dth: 2.0, S.th_d: 0.7}))) < 1e-9


def test_reduced_motor_sees_tau_f_scaled_by_b0_over_b():
    # T-eq. 3, E6.
    assert S.reduced_motor() == 0


def test_plant_energy_rate_is_minus_joint_damping_power():
    # T-eq. 2: conserved when D = 0.
    rate = S.plant_energy_rate()
    assert sp.simplify(rate + S.D * (S.dth - S.dq) ** 2) == 0
    assert sp.simplify(rate.subs(S.D, 0)) == 0


def test_link_loop_polynomial_and_unit_dc_gain():
    # T-eq. 7.
    kp, kd = sp.symbols("k_p k_d", nonnegative=True)
    num, den = S.link_loop_polynomial()
    want = (S.M + kd * S.D) * S.s**2 + (S.D + kp * S.D + kd * S.K) * S.s + S.K * (1 + kp)
    ratio = sp.simplify(den / want)
    assert ratio.free_symbols <= {kp, kd} | {S.M, S.D, S.K} and sp.simplify(sp.diff(ratio, S.s)) == 0
    assert sp.simplify((num / den).subs(S.s, 0)) == 1


@pytest.mark.parametrize("m", [1, 2, 3])
def test_q_gn_inv_factorisation(m):
    # T-eq. 9b, and both DC gains are 1 (E1).
    direct, factored = S.q_gn_inv(m)
    assert sp.simplify(direct - factored) == 0
    assert sp.simplify(direct.subs(S.s, 0)) == 1


TABLE2 = {S.M: 0.441, S.D: 1.232, S.K: 100.0, S.B0: 0.11}


def test_nominal_loop_with_the_printed_gains_is_stable_although_rd_is_indefinite():
    # E4: eq. 18 proves nothing for r5 != 0, so check the (linear) nominal loop directly.
    poles = S.nominal_poles(S.paper_gain_law(), {**TABLE2, S.Kp_prime: -10.0, S.Kd: -5.0, S.Kf: -5.0})
    assert poles.real.max() < -2.9


def test_eq27_as_printed_with_positive_kp_is_unstable():
    # E5's sign error has teeth: with K_p > 0 (eq. 25) and r5 < 1/2 the common mode q = th gets
    # positive feedback (1 - 2 r5) K_p and the nominal loop has a real unstable pole.
    poles = S.nominal_poles(S.printed_law(), {**TABLE2, S.Kp: 9.524, S.r4: 515.04, S.r5: 0.025})
    unstable = poles[poles.real > 0]
    assert len(unstable) == 1 and abs(unstable[0].imag) < 1e-9 and unstable[0].real > 1.0
    # The corrected law with the same design parameters is stable.
    assert S.nominal_poles(S.matched_law(), {**TABLE2, S.Kp: 9.524, S.r4: 515.04, S.r5: 0.025}).real.max() < 0


def test_corrected_law_with_r5_zero_is_stable_for_random_positive_gains():
    # eq. 18 with R_d >= 0 (r5 = 0) and LaSalle: every such nominal loop is asymptotically stable.
    rng = np.random.default_rng(11)
    f = sp.lambdify((S.M, S.D, S.K, S.B0, S.Kp, S.r4), S.nominal_jacobian(S.matched_law()).subs(S.r5, 0), "numpy")
    for _ in range(500):
        a = np.array(f(rng.uniform(0.05, 3), rng.uniform(0.01, 5), rng.uniform(1, 500), rng.uniform(0.01, 1),
                       rng.uniform(0.1, 100), rng.uniform(1e-3, 1e3)), dtype=float)
        assert np.linalg.eigvals(a).real.max() < 0


def test_corrected_law_with_r5_positive_was_stable_in_every_random_draw():
    # No proof covers r5 > 0 (E4; the Hurwitz determinants have negative terms): this records
    # the evidence docs/theory.md cites, over plants, K_p, r4 and r5 in [1e-3, 1e3].
    rng = np.random.default_rng(12)
    f = sp.lambdify((S.M, S.D, S.K, S.B0, S.Kp, S.r4, S.r5), S.nominal_jacobian(S.matched_law()), "numpy")
    for _ in range(2000):
        a = np.array(f(rng.uniform(0.05, 3), rng.uniform(0.01, 5), rng.uniform(1, 500), rng.uniform(0.01, 1),
                       rng.uniform(0.1, 100), rng.uniform(0, 1e3), 10 ** rng.uniform(-3, 3)), dtype=float)
        assert np.linalg.eigvals(a).real.max() < 0
