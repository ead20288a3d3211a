"""The campaign steps on step workers: beside the runs, the same warehouse as one worker
gives, and a step worker that dies fails only its campaign's steps, redone the next night."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import scipy.linalg  # noqa: F401  (its OpenBLAS is one of those limited)
from threadpoolctl import threadpool_info, threadpool_limits

from brake_campaign.core.failpoints import ENV
from brake_campaign.nightly import finish
from brake_campaign.nightly.batch import run_nightly
from brake_campaign.nightly.finish import StepsJob
from brake_campaign.nightly.result import StepResult
from brake_campaign.nightly.state import control_dir
from nightly_helpers import assert_same_warehouse, example_root

_RUNNER = """import sys
from brake_campaign.nightly.batch import run_nightly
sys.exit(run_nightly(sys.argv[1], sys.argv[2], jobs=2).exit_status)"""


@pytest.fixture(scope="module")
def root_and_clean(tmp_path_factory):
    """Two small campaigns, and the warehouse of a night with two workers."""
    base = tmp_path_factory.mktemp("steps")
    root = base / "root"
    example_root(root, n_runs=3, seed=41, campaign_id="camp_a")
    example_root(root, n_runs=3, seed=42, campaign_id="camp_b")
    result = run_nightly(root, base / "clean", jobs=2)
    return root, base / "clean", result


@pytest.mark.slow
def test_statistics_and_reports_run_on_step_workers_as_one_worker_would(root_and_clean,
                                                                        tmp_path):
    root, clean, two = root_and_clean
    one = run_nightly(root, tmp_path / "one", jobs=1)
    for result in (one, two):
        assert result.exit_status == 0
        for camp in result.campaigns:
            assert camp.steps["stats"].startswith("done"), camp.steps
            assert camp.steps["report"].startswith("done"), camp.steps
            assert int(camp.steps_worker.rsplit(":", 1)[1]) != os.getpid()  # not the driver
    assert_same_warehouse(clean, tmp_path / "one")
    # a night with nothing new starts no worker and runs no step
    again = run_nightly(root, tmp_path / "one", jobs=2)
    assert again.executor.startswith("none")
    assert all(c.steps_worker == "" for c in again.campaigns)


@pytest.mark.slow
def test_a_step_worker_that_dies_fails_its_campaigns_steps_only(root_and_clean, tmp_path):
    root, clean, _ = root_and_clean
    wh = tmp_path / "wh"
    proc = subprocess.run([sys.executable, "-c", _RUNNER, str(root), str(wh)],
                          env={**os.environ, ENV: "step-worker:camp_a"}, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 1, proc.stderr
    summary = json.loads((control_dir(wh) / "last-summary.json").read_text(encoding="utf-8"))
    steps = {c["campaign_id"]: c["steps"] for c in summary["campaigns"]}
    for step in ("stats", "report"):
        assert steps["camp_a"][step].startswith("failed") and "died" in steps["camp_a"][step]
        assert steps["camp_b"][step].startswith("done"), steps["camp_b"]
    assert not (wh / "reports" / "camp_a.html").exists()
    assert all(r["status"] == "ok" for r in summary["runs"])
    # the next night redoes camp_a's statistics and report, and no run
    again = run_nightly(root, wh, jobs=2)
    assert again.exit_status == 0
    assert [r.action for r in again.runs] == ["unchanged"] * 6
    assert {c.campaign_id: c.steps["report"][:4] for c in again.campaigns} == {
        "camp_a": "done", "camp_b": "unch"}
    assert_same_warehouse(clean, wh)


def test_a_campaigns_steps_run_on_one_blas_thread(monkeypatch):
    seen = []

    def step(name, job, comparisons):  # what each step sees, instead of its work
        seen.append({lib["filepath"]: lib["num_threads"] for lib in threadpool_info()
                     if lib["user_api"] == "blas"})
        return StepResult("done", name)

    monkeypatch.setattr(finish, "_run_step", step)
    job = StepsJob("camp_t", "wh", "reports", ("stats", "report"), {}, "hard", None)
    with threadpool_limits(limits=2, user_api="blas"):  # as on a 2-core machine, any machine
        done = finish.run_steps_job(job)
        after = {lib["filepath"]: lib["num_threads"] for lib in threadpool_info()
                 if lib["user_api"] == "blas"}
    assert [(s, r.note) for s, r, _ in done.results] == [("stats", "stats"),
                                                        ("report", "report")]
    assert len(seen) == 2 and all(s and set(s.values()) == {1} for s in seen)
    assert set(after.values()) == {2}  # the limits given back


@pytest.mark.slow
def test_a_relative_warehouse_keeps_its_reports_on_the_next_night(tmp_path, monkeypatch):
    # the report's path was stored relative and taken against the warehouse again: "its
    # output wh/reports/c.html is gone; redone" every night
    example_root(tmp_path / "root", n_runs=2, seed=43, campaign_id="camp_r")
    monkeypatch.chdir(tmp_path)
    first = run_nightly("root", "wh", jobs=1)
    assert first.exit_status == 0
    second = run_nightly("root", "wh", jobs=1)
    steps = {c.campaign_id: c.steps for c in second.campaigns}["camp_r"]
    assert steps["report"].startswith("unchanged"), steps
    assert not any("is gone" in note for c in second.campaigns for note in c.notes)
