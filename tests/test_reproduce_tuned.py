"""The tuned presets in `flexjoint reproduce`: the third verdict column, REPORT.md's "Tuned gains"
section, the certificate summary. Built from the real runs (scenarios/tuned takes about a
second), without drawing figures."""

import re

import numpy as np
import pytest

from flexjoint import claims
from flexjoint.reproduce import (COLUMNS, LAWS, TUNED, certificate_summary, limit_stats, readme_block, report,
                                 run_all, run_tuned, tuned_section, verdict_table)

VERDICTS = {claims.HOLDS, claims.CONDITIONS, claims.FAILS}


@pytest.fixture(scope="module")
def tuned():
    return run_tuned()


@pytest.fixture(scope="module")
def paper_runs():
    return {law: run_all(law=law) for law in LAWS}


@pytest.fixture(scope="module")
def verdicts(paper_runs):
    return {law: claims.evaluate(runs) for law, runs in paper_runs.items()}


def table_rows(table: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()]


def test_tuned_runs_are_the_tuned_presets(tuned):
    assert list(tuned.runs) == claims.RUNS
    for name, r in tuned.runs.items():
        assert r.scenario.path.parent == TUNED and r.scenario.path.stem == name
        assert not r.diverged
    assert [v.claim for v in tuned.verdicts] == list(claims.CLAIMS)


def test_verdict_table_has_three_columns(verdicts, tuned):
    rows = table_rows(verdict_table({**verdicts, "tuned": tuned.verdicts}))
    assert rows[0] == ["claim", *COLUMNS.values()] and len(rows[0]) == 4
    assert COLUMNS["tuned"] == "tuned gains (scenarios/tuned)"
    body = rows[2:]
    assert [row[0].split(":")[0] for row in body] == list(claims.CLAIMS)
    for row in body:
        assert len(row) == 4
        for cell in row[1:]:
            assert cell.startswith("**") and cell.endswith("**") and cell.strip("*") in VERDICTS
    # the tuned column is the tuned runs' verdicts, in claim order
    assert [row[3].strip("*") for row in body] == [v.verdict for v in tuned.verdicts]


def test_readme_block_shows_the_tuned_column_and_figures(verdicts, tuned):
    block = readme_block(verdicts, "docs/figures", tuned)
    assert "| tuned gains (scenarios/tuned) |" in block.splitlines()[1]
    for n in ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8"]:
        assert f"(docs/figures/{n}.png)" in block and f"(docs/figures/tuned/{n}.png)" in block
    # the caption is written from the preset, not by hand
    s = tuned.runs["proposed_both"].scenario
    assert f"tau_max = {s.get('actuator.tau_max'):g} N m" in block


def test_report_lists_every_tuned_run(paper_runs, verdicts, tuned):
    text = report(paper_runs, verdicts, [], tuned=tuned)
    section = text[text.index("## Tuned gains"):]
    section = section[:section.index("\n## ", 1)]
    assert "quintic" in section and "tau_max" in section  # the setup line says reference and limit
    for v in tuned.verdicts:
        assert f"- **{v.claim}** ({v.verdict}): {v.reason}." in section
    metrics = section[section.index("### Metrics, tuned gains"):section.index("### Actuator limit")]
    limits = section[section.index("### Actuator limit"):]
    for name, r in tuned.runs.items():
        assert re.search(rf"^\| {name} \|", metrics, re.M), name
        row = next(line for line in limits.splitlines() if line.startswith(f"| {name} |"))
        stats = limit_stats(r)
        cells = table_rows(row)[0]
        assert float(cells[2]) == pytest.approx(stats["peak_abs_tau_m"], rel=1e-3)
        assert float(cells[3]) == pytest.approx(stats["time_at_limit"], rel=1e-3, abs=1e-12)


def test_limit_stats_count_the_logged_samples_at_the_limit(tuned):
    r = tuned.runs["proposed_both"]
    stats = limit_stats(r)
    tau_max = r.scenario.get("actuator.tau_max")
    assert stats["tau_max"] == tau_max
    assert stats["peak_abs_tau_m"] == np.max(np.abs(r["tau_m"])) <= tau_max
    n = int(np.count_nonzero(np.abs(r["tau_m"]) >= tau_max - 1e-9))
    assert stats["time_at_limit"] == pytest.approx(n * r.scenario.get("sim.Ts"))


def test_certificate_summary_tolerates_missing_keys():
    assert certificate_summary({}) == ["- no `objective`, `nominal` or `corners` entry"]
    assert certificate_summary([]) == ["- not a JSON object (list)"]
    lines = certificate_summary({
        "objective": 0.012345,
        "nominal": {"rms_e": 1e-4, "ok": True, "gains": {"kp": 5}},
        "corners": [{"rms_e": 1e-4, "ok": True}, {"rms_e": 3e-4, "ok": False}],
        "unrelated": 1,
    })
    assert lines == [
        "- **objective**: 0.01235",
        "- **nominal**: rms_e = 0.0001, ok = True, (gains not shown)",
        "- **corners**: 2 entries: rms_e 0.0001 .. 0.0003, ok true in 1 of 2",
    ]
    assert certificate_summary({"corners": 16}) == ["- **corners**: 16"]


def test_certificate_goes_into_the_tuned_section(tuned):
    without = "\n".join(tuned_section(tuned.runs, tuned.verdicts, None))
    assert "Certificate" not in without
    with_cert = "\n".join(tuned_section(tuned.runs, tuned.verdicts, {"objective": "min rms_e"}))
    assert "### Certificate (`scenarios/tuned/certificate.json`)" in with_cert
    assert "- **objective**: min rms_e" in with_cert
