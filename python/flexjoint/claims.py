"""Measured verdicts on the paper's claims C1-C5 (DESIGN §3), from the runs of its Section IV.

Every verdict is computed from metrics of the runs (``docs/theory.md``, section "Metrics and
claim verdicts", T-eqs. 20-29); none is assumed. The rules:

- attenuation claims (C1, C2, C4): the disturbance effect of a run is the RMS over the metrics
  window of e_dist(t) - e_none(t), the error it adds to the same controller's undisturbed run
  (T-eq. 27). The ratio of the proposed controller's effect to the baseline's is ``holds`` at
  <= 0.1 (90 % removed), ``holds with conditions`` at <= 0.5, otherwise ``does not hold``.
- C3 (smooth th_d, tracked by th): smooth when the total variation of th_d under the ISMC is at
  most 1.5x that without it; tracked when RMS(th - th_d) <= 0.05 rad, or, with conditions, when
  only a static offset remains (std(th - th_d) <= 0.05 rad).
- C5 (sigma near zero under mismatched disturbance, because of the DOB): near zero means
  max |sigma| within the discrete chattering band 2 Ts d_max / B0^2 (T-eq. 18). Holds if the
  proposed controller's sigma is near zero and the no-DOB baseline's is not; holds with
  conditions if both are (sigma cannot see tau_ext at all, erratum E8).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .result import SimulationResult
from .scenario import Scenario

HOLDS = "holds"
CONDITIONS = "holds with conditions"
FAILS = "does not hold"

#: Attenuation ratios for "holds" and "holds with conditions" (T-eq. 28).
RATIO_HOLDS, RATIO_CONDITIONS = 0.1, 0.5
#: A baseline whose disturbance effect is below this has nothing to remove [rad].
MIN_EFFECT = 1e-3
#: Tracking tolerance for C3 [rad] and the smoothness factor on TV(th_d).
TRACK_TOL, SMOOTH_FACTOR = 0.05, 1.5

#: Scenario names (scenarios/paper/NAME.toml) the verdicts need.
RUNS = [
    "idapbc_none", "idapbc_matched", "idapbc_mismatched", "idapbc_both",
    "proposed_none", "proposed_matched", "proposed_mismatched", "proposed_both",
    "ismc_nodob_none", "ismc_nodob_mismatched",
]

CLAIMS = {
    "C1": "ISMC removes the matched disturbance that degrades IDA-PBC",
    "C2": "the DOB removes the mismatched disturbance",
    "C3": "th_d is smooth (unchattered) and th tracks it",
    "C4": "the proposed controller is robust under both disturbances",
    "C5": "the sliding function stays near zero under mismatched disturbance, because of the DOB",
}


@dataclass
class Verdict:
    claim: str
    text: str
    verdict: str
    reason: str
    numbers: dict = field(default_factory=dict)


def window(result: SimulationResult) -> np.ndarray:
    """Boolean mask of the metrics window t >= sim.metrics_from (same rule as the core)."""
    ts = result.scenario.get("sim.Ts")
    return result["t"] + 0.5 * ts >= result.scenario.get("sim.metrics_from")


def disturbance_effect(disturbed: SimulationResult, undisturbed: SimulationResult) -> float:
    """RMS over the window of e_disturbed(t) - e_undisturbed(t) [rad] (T-eq. 27)."""
    if disturbed.diverged or undisturbed.diverged:
        return float("inf")
    mask = window(disturbed)
    diff = disturbed.e[mask] - undisturbed.e[mask]
    return float(np.sqrt(np.mean(diff**2)))


def attenuation_verdict(effect: float, baseline_effect: float) -> tuple[str, float]:
    """Verdict and ratio for "the proposed controller removes what degrades the baseline"."""
    if not baseline_effect >= MIN_EFFECT:
        return FAILS, float("nan")
    ratio = effect / baseline_effect
    if ratio <= RATIO_HOLDS:
        return HOLDS, ratio
    return (CONDITIONS if ratio <= RATIO_CONDITIONS else FAILS), ratio


def _attenuation(claim, runs, proposed, baseline, baseline_label) -> Verdict:
    p, p0 = runs[proposed], runs[proposed.rsplit("_", 1)[0] + "_none"]
    b, b0 = runs[baseline], runs[baseline.rsplit("_", 1)[0] + "_none"]
    effect, baseline_effect = disturbance_effect(p, p0), disturbance_effect(b, b0)
    verdict, ratio = attenuation_verdict(effect, baseline_effect)
    reason = (f"disturbance effect {effect:.3g} rad with the proposed controller vs {baseline_effect:.3g} rad "
              f"with {baseline_label}: ratio {ratio:.3g} (holds <= {RATIO_HOLDS}, conditions <= {RATIO_CONDITIONS})")
    if baseline_effect < MIN_EFFECT:
        reason = f"{baseline_label} is not degraded (effect {baseline_effect:.3g} rad < {MIN_EFFECT} rad)"
    return Verdict(claim, CLAIMS[claim], verdict, reason,
                   {"effect": effect, "baseline_effect": baseline_effect, "ratio": ratio,
                    "rms_e": p.metrics()["rms_e"], "baseline_rms_e": b.metrics()["rms_e"]})


def _smooth_and_tracked(runs) -> Verdict:
    p, b = runs["proposed_mismatched"], runs["idapbc_mismatched"]
    tv, tv_ref = p.metrics()["tv_th_d"], b.metrics()["tv_th_d"]
    smooth = tv <= SMOOTH_FACTOR * tv_ref
    mask = window(p)
    gap = (p["th"] - p["th_d"])[mask]
    rms, offset, spread = float(np.sqrt(np.mean(gap**2))), float(np.mean(gap)), float(np.std(gap))
    numbers = {"tv_th_d": tv, "tv_th_d_without_ismc": tv_ref, "rms_track": rms, "offset": offset, "std_track": spread}
    head = f"TV(th_d) {tv:.3g} rad/s vs {tv_ref:.3g} rad/s without ISMC ({'smooth' if smooth else 'chattered'})"
    if not smooth:
        return Verdict("C3", CLAIMS["C3"], FAILS, head, numbers)
    if rms <= TRACK_TOL:
        return Verdict("C3", CLAIMS["C3"], HOLDS, f"{head}; RMS(th - th_d) = {rms:.3g} rad", numbers)
    if spread <= TRACK_TOL:
        return Verdict("C3", CLAIMS["C3"], CONDITIONS,
                       f"{head}; th tracks th_d only up to a static offset of {offset:.3g} rad "
                       f"(std {spread:.3g} rad, RMS {rms:.3g} rad)", numbers)
    return Verdict("C3", CLAIMS["C3"], FAILS, f"{head}; RMS(th - th_d) = {rms:.3g} rad, std {spread:.3g} rad", numbers)


def chattering_band(s: Scenario) -> float:
    """2 Ts d_max / B0^2: how far sigma moves in two periods of full switching, whatever the
    matched disturbance (the bound of T-eq. 18 the verdicts use)."""
    return 2 * s.get("sim.Ts") * s.get("controller.ismc.d_max") / s.get("controller.B0") ** 2


def sliding_band(s: Scenario) -> float:
    """T-eq. 18 for this scenario's matched disturbance: Ts (d_max + |d|)/B0^2 with
    d = (B0/B) max|tau_f| (E6)."""
    b0 = s.get("controller.B0")
    d = b0 / s.get("model.B") * sum(abs(t["amplitude"]) for t in s.get("disturbance.tau_f"))
    return s.get("sim.Ts") * (s.get("controller.ismc.d_max") + d) / b0**2


def _sliding_near_zero(runs) -> Verdict:
    p, b = runs["proposed_mismatched"], runs["ismc_nodob_mismatched"]
    band = chattering_band(p.scenario)
    sp, sb = p.metrics()["max_sigma"], b.metrics()["max_sigma"]
    numbers = {"max_sigma": sp, "max_sigma_without_dob": sb, "band": band}
    reason = f"max|sigma| = {sp:.3g} with the DOB, {sb:.3g} without; chattering band {band:.3g}"
    if not sp <= band:
        return Verdict("C5", CLAIMS["C5"], FAILS, reason, numbers)
    if sb <= band:
        return Verdict("C5", CLAIMS["C5"], CONDITIONS,
                       reason + ": near zero with and without the DOB — sigma = s^T G does not see tau_ext (E8)",
                       numbers)
    return Verdict("C5", CLAIMS["C5"], HOLDS, reason, numbers)


def evaluate(runs: dict[str, SimulationResult]) -> list[Verdict]:
    """Verdicts C1-C5 from the runs named in :data:`RUNS` (all of one motor law)."""
    missing = [name for name in RUNS if name not in runs]
    if missing:
        raise KeyError(f"runs missing for the verdicts: {', '.join(missing)}")
    return [
        _attenuation("C1", runs, "proposed_matched", "idapbc_matched", "IDA-PBC (no ISMC)"),
        _attenuation("C2", runs, "proposed_mismatched", "ismc_nodob_mismatched", "ISMC without DOB"),
        _smooth_and_tracked(runs),
        _attenuation("C4", runs, "proposed_both", "idapbc_both", "IDA-PBC (no ISMC)"),
        _sliding_near_zero(runs),
    ]
