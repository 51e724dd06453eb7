"""The verdicts on the paper's claims, and the metric relations behind them.

A change of the controller, the scenarios or the verdict rules that moves a verdict fails here.
"""

import math

import numpy as np
import pytest

from flexjoint import claims
from flexjoint.reproduce import LAWS, README_BEGIN, README_END, readme_block, run_all

from conftest import ROOT

EXPECTED = {
    "C1": claims.HOLDS,
    "C2": claims.FAILS,
    "C3": claims.FAILS,
    "C4": claims.CONDITIONS,
    "C5": claims.CONDITIONS,
}


@pytest.fixture(scope="module")
def runs():
    return {law: run_all(law=law) for law in LAWS}


@pytest.fixture(scope="module")
def verdicts(runs):
    return {law: claims.evaluate(r) for law, r in runs.items()}


@pytest.mark.parametrize("law", list(LAWS))
def test_verdicts(verdicts, law):
    assert {v.claim: v.verdict for v in verdicts[law]} == EXPECTED


@pytest.mark.parametrize("law", list(LAWS))
def test_ismc_removes_the_matched_disturbance(runs, law):
    r = runs[law]
    degraded = claims.disturbance_effect(r["idapbc_matched"], r["idapbc_none"])
    assert degraded > 0.1, "IDA-PBC alone is degraded by tau_f = 100 sin 5t"
    assert claims.disturbance_effect(r["proposed_matched"], r["proposed_none"]) < 1e-3 * degraded
    # with the ISMC the matched run stays within a milliradian, 100x better than without it
    rms = r["proposed_matched"].metrics()["rms_e"]
    assert rms < 1e-3 and rms < 0.01 * r["idapbc_matched"].metrics()["rms_e"]


@pytest.mark.parametrize("law", list(LAWS))
def test_mismatched_disturbance_is_untouched_by_the_ismc_and_only_partly_by_the_dob(runs, law):
    r = runs[law]
    # the ISMC cannot see tau_ext: with and without it, the same error
    assert np.max(np.abs(r["proposed_mismatched"].e - r["idapbc_mismatched"].e)) < 1e-3
    with_dob = claims.disturbance_effect(r["proposed_mismatched"], r["proposed_none"])
    without = claims.disturbance_effect(r["ismc_nodob_mismatched"], r["ismc_nodob_none"])
    assert 0.5 < with_dob / without < 0.9


@pytest.mark.parametrize("law", list(LAWS))
def test_motor_reference_is_smooth_but_offset(runs, law):
    r = runs[law]
    # ISMC switching does not reach th_d: same total variation as without the ISMC
    assert r["proposed_mismatched"].metrics()["tv_th_d"] == pytest.approx(
        r["idapbc_mismatched"].metrics()["tv_th_d"], rel=0.05)
    # at rest the motor law needs th - th_d ~ -g(q_d)/|K_p'| to hold the link against gravity
    gap = r["proposed_none"]["th"][-1] - r["proposed_none"]["th_d"][-1]
    assert gap < -3.0


def test_sigma_stays_in_the_chattering_band_with_and_without_dob(runs):
    r = runs["paper"]
    band = claims.chattering_band(r["proposed_mismatched"].scenario)
    assert band == pytest.approx(2 * 1e-4 * 110 / 0.11**2)
    for name in ["proposed_matched", "proposed_mismatched", "ismc_nodob_mismatched"]:
        assert r[name].metrics()["max_sigma"] <= band
        assert r[name]["sigma"][0] == 0.0


@pytest.mark.parametrize("effect, baseline, verdict", [
    (0.01, 0.2, claims.HOLDS), (0.02, 0.2, claims.HOLDS), (0.05, 0.2, claims.CONDITIONS),
    (0.1, 0.2, claims.CONDITIONS), (0.15, 0.2, claims.FAILS), (0.0, 1e-4, claims.FAILS),
])
def test_attenuation_rule(effect, baseline, verdict):
    got, ratio = claims.attenuation_verdict(effect, baseline)
    assert got == verdict
    assert math.isnan(ratio) or ratio == pytest.approx(effect / baseline)


def test_readme_verdict_table_is_the_generated_one(verdicts):
    text = (ROOT / "README.md").read_text()
    block = text[text.index(README_BEGIN):text.index(README_END) + len(README_END)]
    assert block == readme_block(verdicts, "docs/figures"), "run `make reproduce` to refresh README.md"
