"""The flexjoint command: simulate, reproduce, errors with a non-zero exit, each bad input one
line and exit status 2 before any computing, --set, --decimate, --no-csv, --version."""

import json
from importlib import metadata

import numpy as np
import pytest
import tomli_w

import flexjoint
from flexjoint.cli import main

from conftest import PAPER, ROOT
from test_api import UNSTABLE


def test_simulate_writes_csv_plot_metrics(tmp_path, capsys):
    assert main(["simulate", str(PAPER / "proposed_matched.toml"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "proposed_matched.csv").exists() and (tmp_path / "proposed_matched.png").exists()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["rms_e"] < 1e-3
    assert "completed 100000 control periods" in capsys.readouterr().out


def test_diverging_scenario_exits_non_zero_with_when(tmp_path, write_toml, capsys):
    code = main(["simulate", str(write_toml(tomli_w.dumps(UNSTABLE))), "--out", str(tmp_path)])
    assert code == 3
    assert "diverged at t = " in capsys.readouterr().err


def test_bad_scenario_exits_non_zero_naming_the_key(write_toml, capsys):
    assert main(["simulate", str(write_toml("[controller.dob]\norder = 0\n"))]) == 2
    assert "controller.dob.order = 0: allowed values are integers 1 ..= 6" in capsys.readouterr().err


#: Where each command starts computing: the tests of bad input replace it with a tripwire.
COMPUTES = {
    "simulate": "flexjoint.commands.simulate.simulate",
    "analyze": "flexjoint.commands.analyze.analyze",
    "montecarlo": "flexjoint.commands.montecarlo.montecarlo",
    "reproduce": "flexjoint.commands.reproduce.reproduce",
    "chattering": "flexjoint.commands.chattering.tradeoff",
    "convergence": "flexjoint.commands.convergence.report",
    "tune": "flexjoint.commands.tune.tune",
}
SCENARIO_COMMANDS = ["simulate", "analyze", "montecarlo", "chattering", "convergence", "tune"]
ROBUST = ROOT / "scenarios" / "robustness" / "proposed_mismatch.toml"


@pytest.fixture
def no_computing(monkeypatch):
    """Every command's computing fails the test if it starts."""

    def tripwire(*args, **kwargs):
        raise AssertionError("the command started computing before it checked its input")

    for target in COMPUTES.values():
        monkeypatch.setattr(target, tripwire)


def one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"flexjoint {command}: error: "), err
    assert "Traceback" not in err
    return err


def scenario_for(command: str) -> str:
    return str(ROBUST if command == "montecarlo" else PAPER / "proposed_both.toml")


@pytest.mark.parametrize("command", SCENARIO_COMMANDS)
def test_a_folder_given_as_the_scenario_is_one_error_line(command, no_computing, capsys):
    assert main([command, str(PAPER)]) == 2
    assert str(PAPER) in one_error_line(capsys, command)


@pytest.mark.parametrize("command", SCENARIO_COMMANDS)
def test_a_scenario_that_is_not_utf8_is_one_error_line(command, no_computing, tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    assert main([command, str(path)]) == 2
    assert "UTF-8" in one_error_line(capsys, command)


@pytest.mark.parametrize("command", list(COMPUTES))
def test_out_naming_an_existing_file_is_one_error_line(command, no_computing, tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("someone's file\n")
    inside = taken / "sub"  # below a file: cannot be made
    scenario = [] if command == "reproduce" else [scenario_for(command)]
    if command in ("chattering", "convergence"):  # their --out is a file: a folder is wrong there
        assert main([command, *scenario, "--out", str(tmp_path)]) == 2
        assert "is a folder" in one_error_line(capsys, command)
        assert main([command, *scenario, "--out", str(inside / "table.md")]) == 2
    else:
        assert main([command, *scenario, "--out", str(taken)]) == 2
        assert "exists and is not a folder" in one_error_line(capsys, command)
        assert main([command, *scenario, "--out", str(inside)]) == 2
    assert "is a file, not a folder" in one_error_line(capsys, command)
    assert taken.read_text() == "someone's file\n"


def test_reproduce_checks_the_readme_markers_before_running(no_computing, tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# no markers here\n")
    assert main(["reproduce", "--out", str(tmp_path / "out"), "--readme", str(readme)]) == 2
    assert "<!-- reproduce:begin -->" in one_error_line(capsys, "reproduce")


def test_a_file_error_while_running_is_one_error_line(monkeypatch, tmp_path, capsys):
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / "x.csv"))

    monkeypatch.setattr("flexjoint.result.SimulationResult.to_csv", refuse)
    s = flexjoint.load_scenario(PAPER / "proposed_none.toml").with_values({"sim.T": 0.1, "sim.metrics_from": 0.05})
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(s.to_toml_dict()))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    assert f"{tmp_path / 'x.csv'}: Permission denied" in one_error_line(capsys, "simulate")
    assert not (tmp_path / "out").exists()


def test_set_changes_scenario_keys_as_with_values(tmp_path):
    args = ["--set", "plant.K=150", "--set", "controller.ismc.switching=sat", "--set", "sim.T=3"]
    assert main(["simulate", str(PAPER / "proposed_both.toml"), "--out", str(tmp_path), *args]) == 0
    expected = flexjoint.simulate(flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values(
        {"plant.K": 150, "controller.ismc.switching": "sat", "sim.T": 3}))
    assert json.loads((tmp_path / "metrics.json").read_text()) == json.loads(json.dumps(expected.metrics()))


@pytest.mark.parametrize("item, says", [
    ("plant.K", "expected KEY=VALUE"),
    ("plant.stiffness=150", "plant.stiffness: unknown key"),
    ("plant.K=-1", "plant.K = -1.0: allowed values are finite numbers > 0"),
    ("plant.K=1\nplant.M=2", "VALUE must be one TOML value"),
])
def test_a_bad_set_item_is_one_error_line_naming_it(item, says, no_computing, capsys):
    assert main(["simulate", str(PAPER / "proposed_both.toml"), "--set", item]) == 2
    assert says in one_error_line(capsys, "simulate")


def test_decimate_and_no_csv(tmp_path):
    scenario = str(PAPER / "proposed_none.toml")
    assert main(["simulate", scenario, "--out", str(tmp_path / "a"), "--decimate", "10", "--set", "sim.T=1", "--set", "sim.metrics_from=0.5"]) == 0
    rows = np.loadtxt(tmp_path / "a" / "proposed_none.csv", delimiter=",", skiprows=1)
    assert rows.shape == (1000, 13) and np.allclose(np.diff(rows[:, 0]), 10 * 1e-4)
    assert main(["simulate", scenario, "--out", str(tmp_path / "b"), "--no-csv", "--set", "sim.T=1", "--set", "sim.metrics_from=0.5"]) == 0
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["metrics.json", "proposed_none.png"]


def test_set_applies_to_the_other_scenario_commands(no_computing, capsys):
    for command in ("analyze", "montecarlo", "chattering", "convergence"):
        assert main([command, scenario_for(command), "--set", "plant.nope=1"]) == 2
        assert "plant.nope: unknown key" in one_error_line(capsys, command)


def test_version_is_the_installed_package_version(capsys):
    with pytest.raises(SystemExit) as exit:
        main(["--version"])
    assert exit.value.code == 0
    assert capsys.readouterr().out == f"flexjoint {metadata.version('flexjoint')}\n"


def test_help_lists_the_exit_statuses(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for status in ("0 ", "1 ", "2 ", "3 ", "130 "):
        assert f"\n  {status}" in out
