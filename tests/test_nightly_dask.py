"""Scale-out: the same nightly on a Dask distributed cluster gives the same warehouse."""

from __future__ import annotations

import distributed
import pytest

from brake_campaign.errors import SchedulerError
from brake_campaign.nightly.batch import run_nightly
from brake_campaign.nightly.executor import DaskExecutor
from nightly_helpers import assert_same_warehouse, example_root


@pytest.fixture(scope="module")
def cluster():
    # the scheduler's HTTP server binds 8787 even for dashboard_address=None, and warns (an
    # error here) when another cluster on the machine holds it: ":0" takes a free port
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=":0", silence_logs=40) as c:
        yield c


@pytest.mark.slow
def test_a_dask_cluster_fills_the_warehouse_as_the_local_pool_does(cluster, tmp_path):
    root = example_root(tmp_path / "root", n_runs=4, seed=31, campaign_id="camp_a")
    rim = root / "camp_a" / "runs" / "r004" / "rim.csv"
    rim.write_text("garbage;\n", encoding="utf-8")
    local = run_nightly(root, tmp_path / "local", jobs=2)
    dask = run_nightly(root, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert dask.executor.startswith(f"Dask scheduler {cluster.scheduler_address}, 2 worker")
    assert local.exit_status == dask.exit_status == 1
    workers = {r.worker for r in dask.runs if r.action == "done"}
    assert len(workers) == 2  # both workers took runs
    assert_same_warehouse(tmp_path / "local", tmp_path / "dask")
    again = run_nightly(root, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert [r.action for r in again.runs] == ["unchanged"] * 4


def test_an_unreachable_scheduler_is_named():
    # run_nightly lets this SchedulerError out before any run starts: the CLI exits 2
    with pytest.raises(SchedulerError, match="cannot reach the Dask scheduler.*127.0.0.1:9"):
        DaskExecutor("tcp://127.0.0.1:9", timeout_s=1)
