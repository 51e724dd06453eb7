"""Batches of a robot with n joints: the runs of :func:`flexjoint.simulate_batch` when its
scenario (or a scenario of its list) has ``[[joints]]``.

An override addresses a key as :meth:`ChainScenario.with_values` does: a shared key by its
dotted path (``controller.ismc.d_max``), a joint's by ``joints[i].`` and its path
(``joints[1].K``, ``joints[2].mass``, ``joints[0].controller.dob.cutoff``). As in a one-link
batch, an override changes the true robot only: every joint's controller keeps the base
scenario's nominal model (M_ii(q(0)), K, D, B), unless the override is a ``model`` key.

The rows hold each metric per joint, as the columns ``rms_e[0]``, ``rms_e[1]``, ... (the
naming of a chain's log), and ``divergence_joint`` (-1 for a run that stayed bounded).
"""

from __future__ import annotations

import copy
from typing import Any, Mapping, Sequence

import numpy as np

from . import _core
from .chain import JOINT_KEY, ChainScenario, set_key
from .errors import ScenarioError
from .names import METRIC_NAMES

#: The nominal-model keys a chain batch holds at the base's values.
MODEL_KEYS = ("M", "mgl", "K", "D", "B")


def _frozen_models(base: ChainScenario) -> dict:
    """The base's tables with every joint's nominal model written out, so that overrides of the
    robot change the true plant only."""
    raw = copy.deepcopy(base.raw)
    for joint, model in zip(raw["joints"], _core.check_chain(base.raw)["models"]):
        table = joint.setdefault("model", {})
        for name in MODEL_KEYS:
            table.setdefault(name, model[name])
    return raw


def _check_key(base: ChainScenario, key: str) -> None:
    """A key the runs may vary: a number the scenario's tables can hold; not the time grid."""
    if not isinstance(key, str):
        raise ScenarioError(f"overrides: keys are parameter paths (str), got {key!r}")
    match = JOINT_KEY.match(key)
    if match and int(match.group(1)) >= base.n_joints:
        raise ScenarioError(f"overrides[{key!r}]: there are {base.n_joints} joints (joints[0] ... joints[{base.n_joints - 1}])")
    if key.startswith("sim."):
        raise ScenarioError(f"overrides[{key!r}]: the joints share one time grid and [sim]; vary it with a list of scenarios")


def chain_run_tables(base: ChainScenario, overrides: Mapping[str, Sequence[float]]) -> list[dict]:
    """The tables of every run of an override batch of ``base`` (checked by the core when the
    job is made)."""
    raw = _frozen_models(base)
    keys = list(overrides)
    for key in keys:
        _check_key(base, key)
    columns = [np.asarray(overrides[k]) for k in keys]
    n = len(columns[0]) if columns else 1
    runs = []
    for i in range(n):
        run = copy.deepcopy(raw)
        for key, column in zip(keys, columns):
            # An integer stays an integer where the base holds one (a key of kind int).
            value = column[i].item()
            set_key(run, key, int(value) if isinstance(base.get(key), int) and not isinstance(base.get(key), bool) else value)
        runs.append(run)
    return runs


def chain_scenario_for(base: ChainScenario, overrides: Mapping[str, Sequence[float]], index: int) -> ChainScenario:
    """The checked scenario of run ``index`` of an override batch (for its trajectory or a rerun)."""
    return ChainScenario.from_dict(chain_run_tables(base, {k: [v[index]] for k, v in overrides.items()})[0], base.path)


def chain_job(tables: list[dict]):
    """The core's job for the runs' tables; ScenarioError naming the run and the key."""
    try:
        return _core.ChainBatchJob.from_list(tables)
    except ValueError as e:
        raise ScenarioError(str(e)) from None


def joint_columns(rows: dict) -> dict:
    """The core's rows with each (runs, joints) metric split into ``name[j]`` columns."""
    out = {name: value for name, value in rows.items() if name not in METRIC_NAMES}
    for name in METRIC_NAMES:
        table = np.asarray(rows[name])
        for j in range(table.shape[1]):
            out[f"{name}[{j}]"] = np.ascontiguousarray(table[:, j])
    return out


def empty_chain_rows(n: int, joints: int) -> dict:
    """The rows of ``n`` runs that did not run (a Dask chunk a Ctrl-C stopped)."""
    rows: dict = {name: np.full((n, joints), np.nan) for name in METRIC_NAMES}
    rows.update(n_joints=np.full(n, joints, dtype=np.int64), steps=np.zeros(n, dtype=np.int64),
                completed=np.zeros(n, dtype=bool), diverged=np.zeros(n, dtype=bool),
                divergence_joint=np.full(n, -1, dtype=np.int64), divergence_t=np.full(n, np.nan),
                divergence_value=np.full(n, np.nan), divergence_signal=[""] * n)
    return rows
