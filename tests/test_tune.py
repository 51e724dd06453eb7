"""flexjoint tune end to end, on a small search: the files it writes, strict JSON, the tuned
scenario, bad settings refused before any computing, and Ctrl-C keeping the best so far."""

import json

import pytest

import flexjoint
from flexjoint import tuning
from flexjoint.cli import main

from conftest import ROOT

START = ROOT / "scenarios" / "tuning" / "proposed_both_start.toml"
SMALL = ["--free", "controller.link.kp", "--free", "controller.dob.cutoff", "--maxiter", "2", "--popsize", "3",
         "--mc-runs", "20"]


def strict(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))


def test_tune_writes_a_tuned_scenario_a_certificate_and_a_bode_plot(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", str(START), "--out", str(out), *SMALL]) == 0
    cert = strict((out / "certificate.json").read_text())
    tuned = flexjoint.load_scenario(out / "proposed_both_start_tuned.toml")
    assert (out / "bode.png").stat().st_size > 10_000
    # The tuned scenario carries the certified gains and leaves everything else as it was.
    for key, value in cert["gains"].items():
        assert tuned.get(key) == pytest.approx(value, rel=1e-12)
    start = flexjoint.load_scenario(START)
    assert tuned.get("plant.K") == start.get("plant.K") and tuned.get("controller.idapbc.Kd") == start.get(
        "controller.idapbc.Kd")
    # What the certificate states holds: every corner stable with the margins asked for.
    assert cert["corners"]["count"] == 32 and cert["corners"]["all_stable"]
    assert cert["corners"]["min_disk_margin_th_d"] >= 0.5 and cert["corners"]["min_disk_margin_tau_m"] >= 0.5
    assert len(cert["grid"]) == 243 and all(g["spectral_radius"] < 1 for g in cert["grid"])
    assert cert["nonlinear"]["bounded"] and cert["montecarlo"]["runs"] == 20
    assert cert["search"]["seed"] == 0 and cert["search"]["optimiser"] == "scipy.optimize.differential_evolution"
    assert "gains:" in capsys.readouterr().out


def test_the_same_seed_gives_the_same_gains(tmp_path):
    for name in ("a", "b"):
        assert main(["tune", str(START), "--out", str(tmp_path / name), *SMALL, "--mc-runs", "0"]) == 0
    a, b = (strict((tmp_path / n / "certificate.json").read_text())["gains"] for n in ("a", "b"))
    assert a == b


@pytest.mark.parametrize("flag, value", [("--box", "1.5"), ("--box", "0"), ("--disk-margin", "-1")])
def test_bad_settings_are_one_error_line_before_computing(flag, value, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("flexjoint.commands.tune.tune", lambda *a, **k: pytest.fail("computing started"))
    assert main(["tune", str(START), "--out", str(tmp_path), flag, value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexjoint tune: error: ") and err.count("\n") == 1


def test_ctrl_c_keeps_the_best_candidate_so_far():
    def interrupt(generation, maxiter, best):
        if generation == 2:
            raise KeyboardInterrupt

    settings = tuning.Settings(free=("controller.link.kp",), maxiter=50, popsize=3)
    search = tuning.search(flexjoint.load_scenario(START), settings, interrupt)
    assert search.interrupted and search.generations == 2 and search.candidates
    assert search.candidates == sorted(search.candidates, key=lambda c: c.score)
