"""The tuner's pieces against python-control and hand-derived values, and its determinism."""

import math

import control
import numpy as np
import pytest

import flexjoint as fj
from flexjoint import analysis, tuning
from flexjoint.scenario import ScenarioError

from conftest import ROOT

PAPER = ROOT / "scenarios" / "paper" / "proposed_both.toml"


def test_disk_margin_is_python_controls():
    s = fj.load_scenario(PAPER)
    w = tuning.frequency_grid(s.get("sim.Ts"), 300)
    for at in analysis.BREAK_POINTS:
        loop = analysis.broken_loop(s, at, discrete=True)
        reference = control.disk_margins(loop, w)[0]
        mine = tuning.disk_margin(loop.frequency_response(w).complex.ravel())
        assert mine == pytest.approx(reference, rel=1e-9)


def test_broken_loop_closes_to_the_closed_loop():
    # Closing u = y at either break point gives back the poles of linearize (T-eq. 31).
    s = fj.load_scenario(PAPER)
    closed = np.sort_complex(np.linalg.eigvals(np.asarray(analysis.linearize(s, discrete=True).A)))
    for at in analysis.BREAK_POINTS:
        loop = analysis.broken_loop(s, at, discrete=True)
        a, b, c, d = (np.asarray(m) for m in (loop.A, loop.B, loop.C, loop.D))
        # u = -L u + r  =>  u = (1 + D)^-1 (r - C x): A_cl = A - B (1 + D)^-1 C
        a_cl = a - b @ np.linalg.solve(np.eye(1) + d, c)
        assert np.allclose(np.sort_complex(np.linalg.eigvals(a_cl)), closed, atol=1e-9)


def test_measurement_feedthrough_of_the_printed_law():
    # tau_m = r u0 + (1 - r) tau_hat (eq. 2), u0 = K_d th' + K_p' (th - th_d) + K_f (th - q) (eq. 27),
    # th_d = th_c - dhat with th_c = ... - k_d q' (T-eq. 6) and Q G_n^-1 strictly proper for m = 2:
    # d tau_m/d q' = r K_p' k_d - (1 - r) D, d tau_m/d th' = r K_d + (1 - r) D.
    s = fj.load_scenario(PAPER)
    r = s.get("model.B") / s.get("controller.B0")
    kpp, kd_m, kd = s.get("controller.idapbc.Kp_prime"), s.get("controller.idapbc.Kd"), s.get("controller.link.kd")
    d = s.get("model.D")
    gains = analysis.measurement_feedthrough(s)
    assert gains[1] == pytest.approx(r * kpp * kd - (1 - r) * d, rel=1e-12)
    assert gains[3] == pytest.approx(r * kd_m + (1 - r) * d, rel=1e-12)


def test_box_corners_and_grid():
    assert len(tuning.corners(0.2)) == 32 and len(tuning.interior_grid(0.2)) == 243
    assert {f for c in tuning.corners(0.2) for f in c.values()} == {0.8, 1.2}
    s = tuning.at_corner(fj.load_scenario(PAPER), {"K": 1.2})
    assert analysis.physical_plant(s)["K"] == pytest.approx(120.0) and s.get("model.K") == 100.0


def test_unknown_free_key_is_refused():
    s = fj.load_scenario(PAPER)
    with pytest.raises(ScenarioError, match="plant.K cannot be tuned"):
        tuning.Problem(s, tuning.Settings(free=("plant.K",)))
    with pytest.raises(ScenarioError, match="not a gain of law 'paper'"):
        tuning.Problem(s, tuning.Settings(free=("controller.idapbc.Kp",)))


def test_search_is_seeded_and_its_scores_are_the_judgement():
    s = fj.load_scenario(ROOT / "scenarios" / "tuned" / "proposed_both.toml")
    settings = tuning.Settings(free=("controller.link.kp", "controller.dob.cutoff"), maxiter=3, popsize=4, seed=7)
    first, second = tuning.search(s, settings), tuning.search(s, settings)
    assert [c.values for c in first.candidates] == [c.values for c in second.candidates]
    # Each candidate's score is what judging its gains afresh gives, best first.
    fresh = tuning.Problem(s, settings)
    assert [c.score for c in first.candidates[:3]] == [fresh.judge(c.values)[0] for c in first.candidates[:3]]
    assert [c.score for c in first.candidates] == sorted(c.score for c in first.candidates)


def _short(x: float, digits: int) -> str:
    """x as docs/tuning.md writes it: 3 significant digits, exponents without leading zeros."""
    text = f"{x:.{digits}g}" if 1e-3 <= abs(x) < 1e4 else f"{x:.{digits - 1}e}"
    return text.replace("e-0", "e-").replace("e+0", "e")


def test_the_tuned_table_of_the_docs_is_the_certificate():
    # docs/tuning.md's table of the tuned presets is copied from scenarios/tuned/certificate.json;
    # regenerating the presets without the docs fails here.
    import json

    cert = json.loads((ROOT / "scenarios" / "tuned" / "certificate.json").read_text())
    docs = (ROOT / "docs" / "tuning.md").read_text()
    g = cert["gains"]
    assert f"| {_short(g['controller.idapbc.Kp_prime'], 4)}, {_short(g['controller.idapbc.Kd'], 3)}, " \
           f"{_short(g['controller.idapbc.Kf'], 3)} |" in docs
    assert f"| {_short(g['controller.link.kp'], 3)}, {_short(g['controller.link.kd'], 3)} s |" in docs
    assert f"| {g['controller.dob.order']}, {g['controller.dob.cutoff']:.0f} rad/s |" in docs
    nominal = cert["nominal"]["disk_margins"]
    assert f"| {nominal['tau_m']['disk_margin']:.2f} / {nominal['th_d']['disk_margin']:.2f} |" in docs
    corners = cert["corners"]
    assert f"| {corners['min_disk_margin_tau_m']:.2f} / {corners['min_disk_margin_th_d']:.2f} |" in docs
    assert f"p99 RMS e {_short(cert['montecarlo']['rms_e']['p99'], 2)} rad" in docs
