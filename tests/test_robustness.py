"""The Monte Carlo robustness study of the report: its relations, and the README table."""

import pytest

from flexjoint.reproduce import ROBUST_BEGIN, ROBUST_END, robustness_block, robustness_study

from conftest import ROOT


@pytest.fixture(scope="module")
def study():
    return robustness_study(progress=False)


def test_only_the_proposed_controller_meets_the_bound_under_mismatch(study):
    proposed, idapbc, nodob = (study[k].summary() for k in ("proposed", "IDA-PBC", "ISMC without DOB"))
    for s in (proposed, idapbc, nodob):
        assert s["runs"] == 1000 and s["bounded"] == 1.0
    assert proposed["meets_bound"] == 1.0
    assert idapbc["meets_bound"] == 0.0 and nodob["meets_bound"] == 0.0
    assert proposed["rms_e"]["p99"] < 0.5 * idapbc["rms_e"]["p50"]
    # the ISMC's switching costs torque: the proposed controller's peak is that of the sign law
    assert proposed["peak_tau_m"]["p50"] > 3 * idapbc["peak_tau_m"]["p50"]


def test_readme_robustness_table_is_the_generated_one(study):
    text = (ROOT / "README.md").read_text()
    block = text[text.index(ROBUST_BEGIN):text.index(ROBUST_END) + len(ROBUST_END)]
    assert block == robustness_block(study), "run `make reproduce` to refresh README.md"
