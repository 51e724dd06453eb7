"""The Python front door: run a scenario, or step the controller from your own loop."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

from . import _core
from .backends import simulate_with_backend
from .chain import ChainResult, ChainScenario, simulate_chain
from .controller import Controller, FaultStatus
from .progress import is_callback, progress_bar
from .result import SimulationResult
from .scenario import MAX_LOG_SAMPLES, Scenario, ScenarioError, as_scenario

__all__ = ["Controller", "FaultStatus", "simulate"]


def _check_log_size(scenario: Scenario, log: bool) -> None:
    rows = -(-scenario.steps // scenario.get("sim.decimate"))
    if log and rows > MAX_LOG_SAMPLES:
        raise ScenarioError(
            f"sim.decimate = {scenario.get('sim.decimate')}: the log would hold {rows:.3g} samples; allowed at most "
            f"{MAX_LOG_SAMPLES:.0e}: raise sim.decimate to at least {-(-scenario.steps // MAX_LOG_SAMPLES)}, "
            "or run with log=False")


def simulate(scenario: Scenario | ChainScenario | str | Path, log: bool = True, progress=None) -> SimulationResult | ChainResult:
    """Runs one scenario in the Rust core (GIL released), or with the plant backend ``sim.backend`` names.
    A chain scenario (``[[joints]]``) gives a :class:`flexjoint.chain.ChainResult`.

    Parameters
    ----------
    scenario : Scenario or path
    log : bool
        Keep the trajectory (every ``sim.decimate``-th period). Metrics are computed either way.
    progress : bool or callable, optional
        None: a progress bar (tqdm) once the run has taken a second, on a terminal (or in a
        notebook) only; True: always; False: none; a callable ``progress(periods_done,
        periods_total)`` is called after each chunk of the run (2^18 RK4 steps and periods,
        10-50 ms) instead. Builtin plant only.

    Returns
    -------
    SimulationResult
        A diverged run returns normally with ``result.diverged`` set; call ``.check()`` to raise.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, within a tenth of a second: the core runs in chunks with the GIL released and
        looks for it between them.
    """
    scenario = as_scenario(scenario, chains=True)
    if isinstance(scenario, ChainScenario):
        with _run_progress(progress, scenario) as report:
            return simulate_chain(scenario, log, report)
    _check_log_size(scenario, log)
    if scenario.get("sim.backend") != "builtin":  # a plant backend, docs/backends.md
        return simulate_with_backend(scenario, log)
    with _run_progress(progress, scenario) as report:
        try:
            raw = _core.simulate(scenario.to_toml_dict(), log, scenario.get("sim.decimate"), report)
        except ValueError as e:
            raise ScenarioError(str(e)) from None
    return SimulationResult(scenario, raw["columns"], raw["metrics"], raw["steps"], raw["divergence"])


#: Work (RK4 steps, plus one per period) below which a run gets no progress bar unless asked
#: for one: 10^7 take about half a second, and a bar appears only after a second anyway.
LONG_RUN_WORK = 10**7


@contextmanager
def _run_progress(progress, scenario: Scenario | ChainScenario):
    """The function the core calls after each chunk of a run: the user's callback, a bar's
    update, or None; the bar is closed however the run ends (Ctrl-C included)."""
    if is_callback(progress):
        yield progress
        return
    substeps = scenario.substeps if isinstance(scenario, ChainScenario) else scenario.get("sim.substeps")
    work = scenario.steps * (substeps + 1)
    short = progress is None and work < LONG_RUN_WORK
    bar = None if short else progress_bar(progress, scenario.steps, unit="period", desc="flexjoint simulate")
    if bar is None:
        yield None
        return
    try:
        yield lambda done, total: bar.update(done - bar.n)
    finally:
        bar.close()
