"""simulate_batch(client=...) on a Dask LocalCluster of two worker processes on loopback gives
the rows of the local run, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

distributed = pytest.importorskip("dask.distributed")

import flexjoint  # noqa: E402
from flexjoint import simulate_batch  # noqa: E402
from flexjoint.batch import METRICS  # noqa: E402

from conftest import PAPER  # noqa: E402


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, worker_dashboard_address=None)
    with cluster, distributed.Client(cluster) as c:
        yield c


def base():
    return flexjoint.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 2.5, "sim.Ts": 1e-3})


def assert_same_rows(a, b):
    assert len(a) == len(b)
    for name in METRICS:
        assert np.asarray(a[name]).tobytes() == np.asarray(b[name]).tobytes(), name
    for name in ("steps", "completed", "diverged"):
        np.testing.assert_array_equal(a[name], b[name])
    assert list(a["divergence_signal"]) == list(b["divergence_signal"])


def test_overrides_on_the_cluster_equal_the_local_run(client):
    overrides = {"plant.K": np.linspace(60.0, 140.0, 23), "controller.dob.cutoff": np.linspace(20.0, 80.0, 23),
                 "sim.max_abs": np.where(np.arange(23) == 4, 0.5, 1e6)}
    local = simulate_batch(base(), overrides, progress=False)
    remote = simulate_batch(base(), overrides, client=client, chunk_size=5, progress=False)
    assert not remote.interrupted
    assert_same_rows(local, remote)
    np.testing.assert_array_equal(remote["plant.K"], overrides["plant.K"])
    assert remote["diverged"][4]


def test_scenario_list_on_the_cluster_equals_the_local_run(client):
    scenarios = [base(), flexjoint.load_scenario(PAPER / "idapbc_both.toml").with_values({"sim.T": 2.5}),
                 base().with_values({"sim.Ts": 5e-4})]
    local = simulate_batch(scenarios, progress=False)
    remote = simulate_batch(scenarios, client=client, chunk_size=1, trajectories=[1], progress=False)
    assert_same_rows(local, remote)
    assert list(remote["scenario"]) == [s.name for s in scenarios]
    assert remote.trajectories[1].metrics() == pytest.approx(local.metrics(1), nan_ok=True)


def test_default_chunks_and_progress(client):
    calls = []
    n = 17
    result = simulate_batch(base(), {"initial.q": np.linspace(-0.1, 0.1, n)}, client=client,
                            progress=lambda done, total: calls.append((done, total)))
    assert result.completed.all()
    assert calls[-1] == (n, n)
    local = simulate_batch(base(), {"initial.q": np.linspace(-0.1, 0.1, n)}, progress=False)
    assert_same_rows(local, result)


def test_bad_overrides_fail_before_any_work_is_sent(client):
    with pytest.raises(flexjoint.ScenarioError, match=r"overrides\['plant.K'\]\[1\] = -1.0"):
        simulate_batch(base(), {"plant.K": [100.0, -1.0]}, client=client)
