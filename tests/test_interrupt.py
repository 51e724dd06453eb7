"""Ctrl-C and progress: a single run in chunks (identical to one chunk), stopped by SIGINT
within a generous bound, KeyboardInterrupt in Python and exit status 130 on the command line
with nothing written; progress bars only where they can be drawn."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import flexjoint
from flexjoint import _core, api, progress, simulate_batch

from conftest import PAPER, ROOT

#: The paper's run with 10^4 RK4 substeps per period: 10^9 RK4 steps, about a minute.
LONG = {"sim.substeps": 10_000}
#: How long a stopped run may take to exit (interpreter shutdown included); the run itself
#: stops within a chunk, some tens of milliseconds.
BOUND_S = 2.0


def realistic(**values):
    """proposed_both with a sensor and friction that carry state from one chunk to the next."""
    return flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({
        "sim.T": 3.0, "sensor.noise_q": 1e-4, "sensor.noise_dth": 1e-3, "sensor.counts_per_rev": 4096,
        "sensor.delay": 2, "sensor.seed": 3, "friction.viscous": 0.05, "friction.coulomb": 0.5, **values})


@pytest.mark.parametrize("substeps", [1, 3])
def test_a_run_in_chunks_is_the_run_in_one_chunk_bit_for_bit(substeps):
    core = realistic(**{"sim.substeps": substeps}).to_toml_dict()
    whole = _core.simulate(core, True, 1, None, 10**9)
    chunked = _core.simulate(core, True, 1, None, 7)
    assert chunked["steps"] == whole["steps"] == 30_000
    bits = lambda metrics: np.array(list(metrics.values())).tobytes()
    assert list(chunked["metrics"]) == list(whole["metrics"]) and bits(chunked["metrics"]) == bits(whole["metrics"])
    for name, column in whole["columns"].items():
        assert chunked["columns"][name].tobytes() == column.tobytes(), name


def test_progress_is_reported_after_each_chunk_up_to_the_total():
    calls = []
    core = realistic().to_toml_dict()
    _core.simulate(core, False, 1, lambda done, total: calls.append((done, total)), 7000)
    assert calls == [(7000, 30_000), (14_000, 30_000), (21_000, 30_000), (28_000, 30_000), (30_000, 30_000)]


def test_a_callback_that_raises_stops_the_run_with_its_error():
    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        flexjoint.simulate(realistic(), progress=stop)


#: What a terminal gives a program: Ctrl-C raises KeyboardInterrupt. A test suite started in the
#: background of a script inherits SIGINT ignored (POSIX), and Python then installs no handler.
AS_FROM_A_TERMINAL = "import signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"


def _child(code: str) -> subprocess.Popen:
    """A Python process running ``code``, which prints "running" when the long work starts."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-c", AS_FROM_A_TERMINAL + code], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _interrupt_when_running(child: subprocess.Popen) -> tuple[float, str, str]:
    """Waits for "running", lets the work go on 0.5 s, sends SIGINT; returns the seconds from
    SIGINT to exit, stdout and stderr."""
    assert child.stdout.readline().strip() == "running", child.stderr.read()
    time.sleep(0.5)
    sent = time.perf_counter()
    child.send_signal(signal.SIGINT)
    try:
        out, err = child.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        child.kill()
        out, err = child.communicate()
        pytest.fail(f"still running 30 s after SIGINT; stderr: {err}")
    return time.perf_counter() - sent, out, err


def test_ctrl_c_stops_a_single_run_with_keyboard_interrupt():
    child = _child(f"""
import flexjoint
s = flexjoint.load_scenario({str(PAPER / "proposed_both.toml")!r}).with_values({LONG!r})
print("running")
try:
    flexjoint.simulate(s, progress=False)
    print("finished")
except KeyboardInterrupt:
    print("KeyboardInterrupt")
""")
    elapsed, out, err = _interrupt_when_running(child)
    assert out.strip() == "KeyboardInterrupt"
    assert "panicked" not in err and "internal error" not in err, err
    assert elapsed < BOUND_S


def _command_in_child(wrapped: str, argv: list[str]) -> subprocess.Popen:
    """``flexjoint ARGV`` in a child process; the function ``wrapped`` ("module:name") prints
    "running" when it is called, so that the test knows the long work has started."""
    module, name = wrapped.split(":")
    return _child(f"""
import importlib
import sys
m = importlib.import_module("{module}")  # the module, also where a package attribute shadows it
original = m.{name}
def announced(*args, **kwargs):
    print("running")
    return original(*args, **kwargs)
m.{name} = announced
from flexjoint.cli import main
sys.exit(main({argv!r}))
""")


def test_ctrl_c_during_flexjoint_simulate_exits_130_and_writes_nothing(tmp_path, write_toml):
    scenario = flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values(LONG)
    import tomli_w

    path = write_toml(tomli_w.dumps(scenario.to_toml_dict()))
    out = tmp_path / "out"
    child = _command_in_child("flexjoint.commands.simulate:simulate", ["simulate", str(path), "--out", str(out)])
    elapsed, _, err = _interrupt_when_running(child)
    assert child.returncode == 130
    assert err == "flexjoint simulate: interrupted\n"
    assert not out.exists()
    assert elapsed < BOUND_S


def test_ctrl_c_during_flexjoint_montecarlo_exits_130_and_writes_nothing(tmp_path):
    out = tmp_path / "mc"
    # "running" once the runs start, not when their preparation does (20,000 scenarios take a
    # while to check on a loaded machine, and a Ctrl-C then has no runs to count).
    child = _command_in_child("flexjoint.batch:_run_local", [
        "montecarlo", str(ROOT / "scenarios/robustness/proposed_mismatch.toml"), "--n", "20000", "--out", str(out)])
    elapsed, _, err = _interrupt_when_running(child)
    assert child.returncode == 130
    assert err.startswith("flexjoint montecarlo: interrupted after ") and err.endswith(" runs; nothing written\n"), err
    assert "Traceback" not in err
    assert not out.exists()
    assert elapsed < BOUND_S


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self):
        return True


@pytest.mark.parametrize("terminal", [False, True])
def test_progress_bars_are_drawn_only_on_a_terminal(monkeypatch, terminal):
    stderr = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr(sys, "stderr", stderr)
    monkeypatch.setattr(progress, "DELAY_S", 0.0)  # every bar would show at once,
    monkeypatch.setattr(api, "LONG_RUN_WORK", 0)  # even for a short run
    flexjoint.simulate(realistic())
    simulate_batch(realistic(), {"plant.K": np.array([90.0, 110.0])})
    text = stderr.getvalue()
    if terminal:
        assert "flexjoint simulate" in text and "flexjoint batch" in text
    else:
        assert text == ""


def test_an_interrupted_robustness_study_is_not_taken_for_a_whole_one(monkeypatch):
    from flexjoint import reproduce

    real = reproduce.montecarlo

    def stop(done, total):
        raise KeyboardInterrupt  # as Ctrl-C: the batch keeps the runs it finished

    monkeypatch.setattr(reproduce, "montecarlo", lambda s, n, seed, progress=None: real(s, n, seed, stop))
    with pytest.raises(KeyboardInterrupt):
        reproduce.robustness_study(n=50)


def test_reproduce_interrupted_in_its_runs_writes_nothing(monkeypatch, tmp_path):
    from flexjoint import reproduce

    calls = []

    def interrupted_on_the_third_run(scenario):
        calls.append(scenario.name)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return flexjoint.simulate(scenario.with_values({"sim.T": 0.1, "sim.metrics_from": 0.05}))

    monkeypatch.setattr(reproduce, "simulate", interrupted_on_the_third_run)
    with pytest.raises(KeyboardInterrupt):
        reproduce.reproduce(tmp_path / "paper", progress=lambda line: None, mc_runs=0)
    assert not (tmp_path / "paper").exists()
