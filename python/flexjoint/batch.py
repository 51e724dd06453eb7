"""Batches of runs: parameter sweeps and Monte Carlo studies on every core, or on a Dask cluster.

``simulate_batch(scenario, {"plant.K": Ks, "controller.dob.cutoff": ws})`` runs one simulation per
index ``i`` with ``plant.K = Ks[i]`` and ``controller.dob.cutoff = ws[i]`` and everything else as in
``scenario``. The runs execute in the Rust core on a thread pool with the GIL released; each row
is bit-identical to ``flexjoint.simulate`` of the same scenario, whatever the number of threads
or Dask workers. Only the metrics are kept per run (``docs/performance.md``); ask for the
trajectories of a few runs with ``trajectories=[...]``.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from . import _core
from .chain import ChainScenario
from .chain_batch import chain_job, chain_run_tables, chain_scenario_for, empty_chain_rows, joint_columns
from .progress import is_callback, progress_bar
from .names import METRIC_NAMES
from .scenario import SCHEMA, Scenario, ScenarioError, as_scenario, number_kind

#: Metric columns of a batch, in order (see ``flexjoint.names.METRIC_DOCS``).
METRICS = METRIC_NAMES

#: Columns that say how each run ended.
STATUS = ("steps", "completed", "diverged", "divergence_t", "divergence_value", "divergence_signal")


@dataclass
class BatchResult:
    """One row per run: the overridden parameters, the metrics and how each run ended.

    Attributes
    ----------
    columns : dict[str, numpy.ndarray]
        By name: the override paths (their values per run), the metrics of ``METRICS`` and the
        status columns ``steps``, ``completed`` (False for runs a Ctrl-C stopped before they
        finished; their metrics are NaN), ``diverged``, ``divergence_t``, ``divergence_value``,
        ``divergence_signal``. For a list of scenarios, ``scenario`` holds their names.
    parameters : list[str]
        The columns that are inputs (override paths, or ``scenario``).
    trajectories : dict[int, SimulationResult]
        The decimated trajectories of the runs asked for, by run index (``ChainResult`` for a
        robot with n joints).
    interrupted : bool
        True if the batch was stopped (Ctrl-C) before every run finished.
    wall_s : float
        Wall time of the batch [s].
    n_joints : int
        0 for one-link runs; for robots with n joints the most joints of a run: each metric is
        then the columns ``rms_e[0]`` ... ``rms_e[n-1]``, and ``divergence_joint`` names the
        joint that left its bounds (-1: none).
    """

    columns: dict
    parameters: list
    trajectories: dict = field(default_factory=dict)
    interrupted: bool = False
    wall_s: float = float("nan")
    n_joints: int = 0

    def __len__(self) -> int:
        return len(self.columns["completed"])

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"{name!r}: no such column; columns are {', '.join(self.columns)}") from None

    @property
    def completed(self) -> np.ndarray:
        """Boolean mask of the runs that finished (all of them unless interrupted)."""
        return self.columns["completed"]

    @property
    def n_completed(self) -> int:
        return int(np.count_nonzero(self.completed))

    def metrics(self, index: int) -> dict:
        """The metrics of run ``index`` as ``SimulationResult.metrics()`` gives them (for a
        robot with n joints, as ``ChainResult.metrics()``: a list per metric, one per joint)."""
        if self.n_joints:
            joints = int(self.columns["n_joints"][index])
            return {name: [float(self.columns[f"{name}[{j}]"][index]) for j in range(joints)] for name in METRICS}
        return {name: float(self.columns[name][index]) for name in METRICS}

    def scenario_steps(self) -> int:
        """Control periods simulated by the finished runs (for throughput figures)."""
        return int(self.columns["steps"][self.completed].sum())

    def to_pandas(self):
        """The table as a ``pandas.DataFrame`` (requires pandas), one row per run."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("BatchResult.to_pandas needs pandas: pip install pandas") from None
        return pd.DataFrame({name: np.asarray(col) for name, col in self.columns.items()})

    def __repr__(self) -> str:
        state = f", interrupted after {self.n_completed} runs" if self.interrupted else ""
        return f"BatchResult({len(self)} runs, parameters {self.parameters}{state})"


def _check_overrides(scenario: Scenario, overrides: Mapping[str, Any]) -> tuple[list[str], list[np.ndarray]]:
    """Checks the paths and the shape of the arrays; returns paths and float arrays. The values
    are checked by the core, with the scenario schema's rules (``BatchJob.from_overrides``)."""
    if not isinstance(overrides, Mapping):
        raise TypeError(f"overrides: expected a mapping of parameter paths to arrays, got {type(overrides).__name__}")
    raw = scenario.to_toml_dict()
    paths, columns, n = [], [], None
    for path, values in overrides.items():
        where = f"overrides[{path!r}]"
        number_kind(raw, path, where)
        array = np.asarray(values)
        if array.ndim != 1:
            raise ScenarioError(f"{where}: expected a 1-D array of values (one per run), got shape {array.shape}")
        if array.dtype.kind not in "iuf":
            raise ScenarioError(f"{where}: expected numbers, got dtype {array.dtype}")
        if n is None:
            n = len(array)
        elif len(array) != n:
            raise ScenarioError(f"{where}: {len(array)} values, but {next(iter(overrides))!r} has {n}; "
                                "every array needs one value per run")
        paths.append(path)
        columns.append(np.ascontiguousarray(array.astype(np.float64)))
    if n == 0:
        raise ScenarioError("overrides: the arrays are empty; a batch needs at least one run")
    return paths, columns


def scenario_for(scenario: Scenario, overrides: Mapping[str, Sequence[float]], index: int) -> Scenario:
    """The scenario of run ``index`` of an override batch, validated (for its trajectory or a
    rerun with ``flexjoint.simulate``).

    An override of ``plant.X`` changes the true plant only, as in the batch: the run's scenario
    sets ``model.X`` to the base scenario's model explicitly (which would otherwise follow the plant).
    """
    values = {}
    for path, column in overrides.items():
        value = float(np.asarray(column, dtype=np.float64)[index])
        table, _, name = path.rpartition(".")
        if table == "plant":
            values.setdefault(f"model.{name}", scenario.model[name])
        kind = SCHEMA.get(table, {}).get(name)
        values[path] = int(value) if kind is not None and kind.kind == "int" else value
    return scenario.with_values(values)


def _check_builtin(scenario: Scenario, where: str) -> None:
    backend = scenario.data["sim"].get("backend", "builtin")
    if backend != "builtin":
        raise ScenarioError(f"{where}sim.backend = {backend!r}: batches run on the builtin Rust plant only")


def _list_job(scenarios: list):
    """The core job of a list of scenarios: one-link runs, or robots with n joints (not mixed)."""
    chains = [isinstance(s, ChainScenario) for s in scenarios]
    if any(chains) and not all(chains):
        i = chains.index(not chains[0])
        raise ScenarioError(f"scenarios[{i}]: a batch runs one-link scenarios or scenarios with [[joints]], not both")
    if all(chains):
        return chain_job([s.to_toml_dict() for s in scenarios])
    for i, s in enumerate(scenarios):
        _check_builtin(s, f"scenarios[{i}]: ")
    try:
        return _core.BatchJob.from_list([s.to_toml_dict() for s in scenarios])
    except ValueError as e:
        raise ScenarioError(f"scenarios: {e}") from None


def _make_job(scenario, overrides):
    """The core job and the input columns for a scenario with overrides, or a list of scenarios."""
    if isinstance(scenario, (list, tuple)):
        if overrides:
            raise ScenarioError("overrides: give either a list of scenarios or one scenario with overrides")
        scenarios = [as_scenario(s, chains=True) for s in scenario]
        if not scenarios:
            raise ScenarioError("scenarios: the list is empty; a batch needs at least one run")
        names = np.array([s.name for s in scenarios], dtype=object)
        return _list_job(scenarios), {"scenario": names}, scenarios
    base = as_scenario(scenario, chains=True)
    if isinstance(base, ChainScenario):
        if not isinstance(overrides or {}, Mapping):
            raise TypeError(f"overrides: expected a mapping of parameter paths to arrays, got {type(overrides).__name__}")
        inputs = _chain_inputs(overrides or {})
        return chain_job(chain_run_tables(base, inputs)), inputs, base
    _check_builtin(base, "")
    paths, columns = _check_overrides(base, overrides or {})
    try:
        job = _core.BatchJob.from_overrides(base.to_toml_dict(), paths, columns)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    return job, dict(zip(paths, columns)), base


def _chain_inputs(overrides: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The override arrays of a chain batch as float columns of one length (the values are
    checked by the core, run by run)."""
    columns, n = {}, None
    for path, values in overrides.items():
        array = np.asarray(values)
        where = f"overrides[{path!r}]"
        if array.ndim != 1 or array.dtype.kind not in "iuf":
            raise ScenarioError(f"{where}: expected a 1-D array of numbers (one per run), got shape {array.shape}, dtype {array.dtype}")
        if n is not None and len(array) != n:
            raise ScenarioError(f"{where}: {len(array)} values, but {next(iter(overrides))!r} has {n}; every array needs one value per run")
        n = len(array)
        columns[path] = np.ascontiguousarray(array.astype(np.float64))
    if n == 0:
        raise ScenarioError("overrides: the arrays are empty; a batch needs at least one run")
    return columns


def _run_local(job, threads: int, progress, total: int) -> tuple[dict, bool]:
    """Runs ``job`` in a worker thread (the core releases the GIL) while this thread reports
    progress and listens for Ctrl-C; returns the rows and whether the batch was interrupted."""
    box: dict = {}
    finished = threading.Event()

    def work():
        try:
            box["rows"] = job.run(threads)
        except BaseException as e:  # noqa: BLE001 - handed to the caller below
            box["error"] = e
        finally:
            finished.set()

    worker = threading.Thread(target=work, name="flexjoint-batch", daemon=True)
    bar = _progress_bar(progress, total)
    callback = is_callback(progress)
    interrupted = False
    worker.start()
    try:
        while not finished.wait(0.05):
            done = job.done()
            if callback:
                progress(done, total)
            if bar is not None:
                bar.update(done - bar.n)
    except KeyboardInterrupt:
        interrupted = True
        job.cancel()
        # The runs in flight stop at their next check (within milliseconds); wait for them, so
        # that the rows finished so far come back and no thread outlives the call.
        while True:
            try:
                finished.wait()
                break
            except KeyboardInterrupt:
                continue
    finally:
        if bar is not None:
            bar.update(job.done() - bar.n)
            bar.close()
    worker.join()
    if "error" in box:
        raise box["error"]
    if callback and not interrupted:
        progress(job.done(), total)
    rows = box["rows"]
    return rows, interrupted and not bool(np.all(rows["completed"]))


def _progress_bar(progress, total: int):
    """A tqdm bar for a batch, as ``flexjoint.progress`` decides (None: once the batch has run
    for a second, on a terminal only; True: always; False or a callback: never)."""
    return progress_bar(progress, total, unit="run", desc="flexjoint batch")


def _trajectories(base, overrides, scenarios, indices, decimate) -> dict:
    from .api import simulate

    out = {}
    for i in indices:
        if isinstance(scenarios, list):
            s = scenarios[i]
        elif isinstance(base, ChainScenario):
            s = chain_scenario_for(base, overrides or {}, i)
        else:
            s = scenario_for(base, overrides or {}, i)
        if decimate is not None:
            s = s.with_values({"sim.decimate": int(decimate)})
        out[i] = simulate(s, log=True)
    return out


def simulate_batch(
    scenario: Scenario | str | Path | Sequence[Scenario | str | Path],
    overrides: Mapping[str, Sequence[float]] | None = None,
    *,
    threads: int | None = None,
    trajectories: Sequence[int] = (),
    decimate: int | None = None,
    progress: bool | Callable[[int, int], Any] | None = None,
    client=None,
    chunk_size: int | None = None,
) -> BatchResult:
    """Runs many simulations: one scenario with per-run parameter overrides, or a list of scenarios.

    Parameters
    ----------
    scenario : Scenario, path, or list of them
        The base scenario, or one scenario per run (then ``overrides`` must be None).
    overrides : mapping of str to array-like, optional
        Parameter path -> one value per run, all arrays of the same length N, e.g.
        ``{"plant.K": Ks, "controller.dob.cutoff": ws, "disturbance.tau_f[0].amplitude": a}``.
        Every scalar number of the scenario can vary except the time grid (``sim.Ts``, ``sim.T``,
        ``sim.substeps``; vary those with a list of scenarios); values are checked like scenario
        keys. Overriding ``plant.*`` changes
        the true plant only; the controller's nominal ``model.*`` stays the scenario's model
        (a model key the scenario does not set keeps the base plant's value).
    threads : int, optional
        Worker threads (default: one per core). Results do not depend on it.
    trajectories : sequence of int
        Indices of runs whose trajectories to return (rerun with ``flexjoint.simulate``, which
        gives the same metrics bit for bit), in ``BatchResult.trajectories``.
    decimate : int, optional
        Keep every n-th period of those trajectories (default: the scenario's ``sim.decimate``).
    progress : bool or callable, optional
        None: a progress bar (tqdm) once the batch has taken a second, on a terminal (or in a
        notebook) only; True: always; False: none; a callable ``progress(done, total)`` is
        called about every 50 ms instead (raising KeyboardInterrupt in it stops the batch like
        Ctrl-C).
    client : dask.distributed.Client, optional
        Run on this Dask cluster, in chunks of ``chunk_size`` runs (default: four chunks per
        worker thread); rows are identical to a local run. See ``docs/cluster.md``.
    chunk_size : int, optional
        Runs per Dask task.

    Returns
    -------
    BatchResult
        Ctrl-C stops the batch cleanly: the result holds the rows finished so far
        (``interrupted`` True, ``completed`` False for the rest).

    Raises
    ------
    ScenarioError
        For an unknown path, a value out of range (naming the path, the run index and the
        allowed values), arrays of different lengths, or a run that fails the core's checks.
    """
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool) or threads < 1):
        raise ValueError(f"threads = {threads!r}: allowed values are integers >= 1 (or None: one per core)")
    for i in trajectories:
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"trajectories: expected run indices, got {i!r}")
    if decimate is not None and (not isinstance(decimate, (int, np.integer)) or decimate < 1):
        raise ValueError(f"decimate = {decimate!r}: allowed values are integers >= 1")
    start = time.perf_counter()
    job, inputs, scenarios = _make_job(scenario, overrides)  # everything is checked here
    n = len(job)
    for i in trajectories:
        if not 0 <= int(i) < n:
            raise IndexError(f"trajectories: run {i} does not exist; the batch has {n} runs")
    if client is not None:
        rows, interrupted = _run_on_client(client, job, inputs, scenarios, chunk_size, progress, threads)
    else:
        rows, interrupted = _run_local(job, threads or 0, progress, n)
    n_joints = 0
    if "n_joints" in rows:  # robots with n joints: the metrics per joint
        n_joints = int(np.max(rows["n_joints"]))
        rows = joint_columns(rows)
    else:
        _blank_unfinished(rows)
    rows["divergence_signal"] = np.array(rows["divergence_signal"], dtype=object)
    columns = {**inputs, **rows}
    base = scenarios if not isinstance(scenarios, list) else None
    wanted = [int(i) for i in trajectories if rows["completed"][int(i)]]  # not those a Ctrl-C stopped
    traj = _trajectories(base, overrides, scenarios, wanted, decimate)
    return BatchResult(columns, list(inputs), traj, interrupted, time.perf_counter() - start, n_joints)


def _blank_unfinished(rows: dict) -> None:
    """Metrics of runs that did not finish (interrupted batch) are NaN."""
    unfinished = ~np.asarray(rows["completed"], dtype=bool)
    if unfinished.any():
        for name in METRICS:
            rows[name][unfinished] = np.nan


def _empty_rows(n: int) -> dict:
    rows = {name: np.full(n, np.nan) for name in METRICS}
    rows.update(steps=np.zeros(n, dtype=np.int64), completed=np.zeros(n, dtype=bool),
                diverged=np.zeros(n, dtype=bool), divergence_t=np.full(n, np.nan),
                divergence_value=np.full(n, np.nan), divergence_signal=[""] * n)
    return rows


def _empty_part(scenarios, a: int, b: int) -> dict:
    """The rows of runs a..b that a Ctrl-C kept from running, shaped as the job's rows."""
    first = scenarios[0] if isinstance(scenarios, list) else scenarios
    if isinstance(first, ChainScenario):
        joints = max(s.n_joints for s in scenarios) if isinstance(scenarios, list) else first.n_joints
        return empty_chain_rows(b - a, joints)
    return _empty_rows(b - a)


def _run_chunk(scenario, overrides, threads):
    """One Dask task: a slice of an override batch, or a sub-list of scenarios, run where the
    worker is; returns the rows as plain numpy arrays and a list."""
    job, _, _ = _make_job(scenario, overrides)
    return job.run(threads)


def _run_on_client(client, job, inputs, scenarios, chunk_size, progress, threads):
    """Splits the runs of the (checked) ``job`` into chunks, one Dask task each, and gathers the
    rows in run order; returns them and whether a Ctrl-C stopped the batch."""
    try:
        from distributed import as_completed
    except ImportError:
        raise ImportError("simulate_batch(client=...) needs Dask: pip install 'flexjoint[dask]'") from None
    n = len(job)
    slots = max(1, sum(client.nthreads().values()))
    if chunk_size is None:
        chunk_size = max(1, math.ceil(n / (4 * slots)))
    elif not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ValueError(f"chunk_size = {chunk_size!r}: allowed values are integers >= 1")
    bounds = [(a, min(a + chunk_size, n)) for a in range(0, n, chunk_size)]
    futures = {}
    for a, b in bounds:
        if isinstance(scenarios, list):
            part, part_overrides = scenarios[a:b], None
        else:
            part, part_overrides = scenarios, {p: c[a:b] for p, c in inputs.items()}
        # Each task uses one thread unless told otherwise: Dask runs one task per worker thread.
        futures[client.submit(_run_chunk, part, part_overrides, threads or 1, pure=False)] = (a, b)
    results, done, interrupted = {}, 0, False
    bar = _progress_bar(progress, n)
    try:
        for future in as_completed(list(futures)):
            a, b = futures[future]
            results[a] = future.result()
            done += b - a
            if is_callback(progress):
                progress(done, n)
            if bar is not None:
                bar.update(b - a)
    except KeyboardInterrupt:
        interrupted = True
        client.cancel([f for f in futures if futures[f][0] not in results])
    finally:
        if bar is not None:
            bar.close()
    parts = [results.get(a) or _empty_part(scenarios, a, b) for a, b in bounds]
    rows = {}
    for name in parts[0]:
        if name == "divergence_signal":
            rows[name] = [v for part in parts for v in part[name]]
        else:
            rows[name] = np.concatenate([np.asarray(part[name]) for part in parts])
    return rows, interrupted and len(results) < len(bounds)
