"""The flexjoint command: simulate, reproduce, errors with a non-zero exit."""

import json

import tomli_w

from flexjoint.cli import main

from conftest import PAPER
from test_api import UNSTABLE


def test_simulate_writes_csv_plot_metrics(tmp_path, capsys):
    assert main(["simulate", str(PAPER / "proposed_matched.toml"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "proposed_matched.csv").exists() and (tmp_path / "proposed_matched.png").exists()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["rms_e"] < 1e-3
    assert "completed 100000 control periods" in capsys.readouterr().out


def test_diverging_scenario_exits_non_zero_with_when(tmp_path, write_toml, capsys):
    code = main(["simulate", str(write_toml(tomli_w.dumps(UNSTABLE))), "--out", str(tmp_path)])
    assert code == 2
    assert "diverged at t = " in capsys.readouterr().err


def test_bad_scenario_exits_non_zero_naming_the_key(write_toml, capsys):
    assert main(["simulate", str(write_toml("[controller.dob]\norder = 0\n"))]) == 2
    assert "controller.dob.order = 0: allowed values are integers 1 ..= 6" in capsys.readouterr().err
