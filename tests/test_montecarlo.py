"""Monte Carlo: reproducible draws, honest summaries, worst runs replayable exactly."""

import json

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.montecarlo import NORMAL_CLIP, draw, montecarlo, write_worst
from flexjoint.scenario import ScenarioError

from conftest import ROOT

ROBUST = ROOT / "scenarios" / "robustness"


def short(name="proposed_mismatch", **values):
    """A robustness scenario shortened for tests (Ts = 1e-3 s, T = 4 s)."""
    return fj.load_scenario(ROBUST / f"{name}.toml").with_values({"sim.Ts": 1e-3, "sim.T": 4.0, **values})


def test_draws_depend_on_seed_and_run_index_only():
    s = short()
    a, b = draw(s, 10, seed=7), draw(s, 3, seed=7)
    for key in a:
        assert np.array_equal(a[key][:3], b[key])
        nominal = s.get(key)
        assert np.all(np.abs(a[key] / nominal - 1) <= 0.2)
    assert not np.array_equal(draw(s, 3, seed=8)["plant.K"], b["plant.K"])


def test_normal_draws_are_truncated():
    s = short(**{"montecarlo.vary": [{"key": "plant.K", "dist": "normal", "fraction": 0.1}]})
    k = draw(s, 4000, seed=1)["plant.K"] / 100.0 - 1
    assert np.std(k) == pytest.approx(0.1, rel=0.05)
    assert np.max(np.abs(k)) <= NORMAL_CLIP * 0.1


def test_summary_and_worst_runs_replay_exactly(tmp_path):
    result = montecarlo(short(), 24, seed=2, progress=False)
    s = result.summary()
    assert s["runs"] == 24 and 0 <= s["meets_bound"] <= s["bounded"] <= 1
    rms = result.batch["rms_e"]
    assert s["rms_e"]["p50"] == pytest.approx(np.percentile(rms, 50))
    worst = result.worst(3)
    assert rms[worst[0]] == rms.max() and rms[worst[0]] >= rms[worst[1]] >= rms[worst[2]]
    for index, path in zip(result.worst(), write_worst(result, tmp_path)):
        replay = fj.simulate(path, log=False).metrics()
        assert replay == result.batch.metrics(index), f"run {index} did not replay bit for bit"


def test_empty_declaration_and_bad_arguments_are_named():
    with pytest.raises(ScenarioError, match="montecarlo.vary: empty"):
        montecarlo(short(**{"montecarlo.vary": []}), 4, 0)
    with pytest.raises(ScenarioError, match="--n = 0"):
        montecarlo(short(), 0, 0)
    with pytest.raises(ScenarioError, match=r"montecarlo.vary\[0\].fraction = 1.5"):
        short(**{"montecarlo.vary": [{"key": "plant.K", "dist": "uniform", "fraction": 1.5}]})


def test_cli_writes_summary_histogram_and_worst(tmp_path, write_toml, capsys):
    path = write_toml((ROBUST / "idapbc_mismatch.toml").read_text().replace("Ts = 1e-4", "Ts = 1e-3")
                      .replace("T = 10.0", "T = 3.0"))
    assert main(["montecarlo", str(path), "--n", "16", "--seed", "5", "--out", str(tmp_path / "mc")]) == 0
    summary = json.loads((tmp_path / "mc" / "summary.json").read_text())
    assert summary["runs"] == 16 and len(summary["worst_runs"]) == 5
    assert (tmp_path / "mc" / "histogram.png").stat().st_size > 10_000
    assert "worst runs" in capsys.readouterr().out
