"""A campaign's steps after its runs: tables, statistics, report; and the index page.

Each step is keyed on what it reads (:func:`brake_campaign.nightly.plan.tables_key`,
:func:`brake_campaign.nightly.plan.step_key`) and recorded in ``nightly_steps`` once done, so a step
is redone exactly when its key changed, or when a killed nightly left it undone. A step whose
output is not whole (a truncated runs, events or comparisons table, by
:func:`brake_campaign.warehouse.reader.part_problem`; a report that is gone) is redone too, and so
is every step of a campaign whose ``nightly_steps`` cannot be read.

The driver writes the tables (they are rebuilt from the run states it holds) and decides
which of the statistics and the report to redo; the two then run together as one
:class:`StepsJob`, on a :class:`~brake_campaign.nightly.executor.StepPool` worker when the
night has one (:meth:`CampaignSteps.run` returns at once and :meth:`CampaignSteps.collect`
records the job when it is back) or in the driver. Either way the job writes the step outputs
(each atomically) and the driver records their states afterwards, in the order statistics,
report: a kill in between leaves an output without its state, which the next night redoes.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import time
import warnings
from collections.abc import Mapping
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brake_campaign.core.atomic import remove_file
from brake_campaign.core.blas_threads import one_blas_thread
from brake_campaign.core.failpoints import failpoint
from brake_campaign.core.gc_pause import collector_paused
from brake_campaign.errors import WarehouseError
from brake_campaign.nightly.cache import sha256_json
from brake_campaign.nightly.code import code_version
from brake_campaign.nightly.executor import StepPool, die_with_parent
from brake_campaign.nightly.plan import CampaignPlan, step_key, tables_key
from brake_campaign.nightly.report_step import run_index, run_report
from brake_campaign.nightly.result import CampaignRecord, StepResult
from brake_campaign.nightly.state import (
    StepState,
    control_dir,
    read_json,
    read_step_states,
    write_json,
    write_step_states,
)
from brake_campaign.nightly.stats_step import remove_stats, run_stats
from brake_campaign.nightly.tables import outcome_of, write_tables
from brake_campaign.warehouse.reader import open_warehouse, part_problem
from brake_campaign.warehouse.writer import WarehouseWriter

#: the campaign steps that may run in a step worker, in their order
JOB_STEPS = ("stats", "report")


@dataclass(frozen=True)
class StepsJob:
    """The statistics and/or the report of one campaign, as a worker needs them (picklable).

    Attributes
    ----------
    campaign_id : str
    warehouse, reports_dir : str
        Paths valid where the job runs (a step worker is a local process).
    steps : tuple of str
        What to do, in :data:`JOB_STEPS` order.
    stats_options : dict
        The pipeline's ``[stats]`` options (``responses``, ``covariates``, ``primary``,
        ``better``).
    baseline : str
        The campaign's baseline strategy.
    config : CampaignConfig
        The campaign's ``campaign.toml``, for the report.
    """

    campaign_id: str
    warehouse: str
    reports_dir: str
    steps: tuple[str, ...]
    stats_options: Mapping[str, Any]
    baseline: str
    config: Any


@dataclass
class StepsDone:
    """What a :class:`StepsJob` did: per step its result (without the comparisons, which
    stay in the job's process) and its wall time [s]; where it ran (``host:pid``)."""

    campaign_id: str
    results: list[tuple[str, StepResult, float]] = field(default_factory=list)
    worker: str = field(default_factory=lambda: f"{socket.gethostname()}:{os.getpid()}")


def run_steps_job(job: StepsJob) -> StepsDone:
    """Run a campaign's statistics and/or report; a step's failure is its result, never an
    exception. The report gets the comparisons the statistics made in the same job. Numpy's
    and scipy's BLAS run on one thread meanwhile
    (:func:`~brake_campaign.core.blas_threads.one_blas_thread`, as for a run): the night's
    parallelism is its processes, and a step's model fits are too small to gain from a second
    thread, whose waiting only spins."""
    failpoint(f"step-worker:{job.campaign_id}")
    done = StepsDone(job.campaign_id)
    comparisons: dict[str, Any] = {}
    with one_blas_thread():
        for step in job.steps:
            t0 = time.perf_counter()
            res = _run_step(step, job, comparisons)
            if step == "stats":
                comparisons = res.comparisons
            done.results.append((step, dataclasses.replace(res, comparisons={}),
                                 time.perf_counter() - t0))
    return done


def _run_step(step: str, job: StepsJob, comparisons: Mapping[str, Any]) -> StepResult:
    """Run a campaign step; its warnings become notes, its exceptions a failed status."""
    root = Path(job.warehouse)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if step == "stats":
                runs = open_warehouse(root).runs_of(job.campaign_id)
                res = run_stats(root, job.campaign_id, runs, job.stats_options, job.baseline)
            else:
                res = run_report(root, job.campaign_id, Path(job.reports_dir),
                                 config=job.config, responses=job.stats_options["responses"],
                                 comparisons=comparisons,
                                 primary=job.stats_options.get("primary"),
                                 better=job.stats_options.get("better"))
        except Exception as err:  # a step's defect must not stop the other campaigns
            res = StepResult("failed", f"{type(err).__name__}: {err}")
    seen = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    if seen:
        res.note = "\n".join([res.note, *(f"warning {w}" for w in seen)]).strip()
    return res


def run_index_job(job: tuple[str, str, list[str]]) -> StepResult:
    """The index page (``warehouse, reports_dir, report details``), where a job runs."""
    warehouse, reports_dir, details = job
    return run_index(Path(warehouse), Path(reports_dir), details)


def init_step_worker(nightly_pid: int) -> None:
    """Start a step worker: die with the nightly, import the statistics and the report code
    (statsmodels, scipy.stats, plotly) before the first job comes."""
    die_with_parent(nightly_pid)
    with collector_paused():
        # start-up: +831 ms CPU if at the top (bench_startup.py --lazy-imports)
        import brake_campaign.report  # noqa: F401  the report imports the statistics


@dataclass
class _Pending:
    plan: CampaignPlan
    record: CampaignRecord
    states: dict[str, StepState]
    keys: dict[str, str]
    job: StepsJob
    future: Future[StepsDone]


class CampaignSteps:
    """Runs the campaign steps of one night against one warehouse.

    ``pool``: where the statistics and reports run (None: in this process, at once);
    :meth:`attach` may give one later.
    """

    def __init__(self, warehouse: Path, writer: WarehouseWriter, reports_dir: Path,
                 nightly_id: str, notes: list[str], pool: StepPool | None = None):
        self.warehouse, self.writer, self.reports_dir = warehouse, writer, reports_dir
        self.nightly_id, self.notes = nightly_id, notes
        self.pool = pool
        self._pending: list[_Pending] = []

    def attach(self, pool: StepPool | None) -> None:
        """Run the jobs of the campaigns finished from now on on ``pool``."""
        self.pool = pool

    def run(self, plan: CampaignPlan, record: CampaignRecord) -> None:
        """Rebuild the tables and redo the statistics and the report where their keys changed
        (on the pool: :meth:`collect` records them)."""
        cid = plan.campaign_id
        try:
            steps = read_step_states(self.warehouse, cid)
        except WarehouseError as err:
            steps = {}
            plan.notes.append(f"{err}; treated as absent: every step is redone")
        key = tables_key(plan)
        runs_file = self.warehouse / "runs" / f"campaign_id={cid}" / "part-0.parquet"
        old = steps.get("tables")
        broken = self._broken_tables(cid) if old is not None and old.cache_key == key else []
        for problem in broken:
            plan.notes.append(f"{problem}; the tables are rebuilt")
        if old is None or old.cache_key != key or not runs_file.is_file() or broken:
            t0 = time.perf_counter()
            self._write_tables(plan)
            record.step_seconds["tables"] = time.perf_counter() - t0
            steps["tables"] = StepState("tables", key, "done", "", str(
                runs_file.relative_to(self.warehouse)), self.nightly_id)
            write_step_states(self.warehouse, cid, steps)
            record.steps["tables"] = "done"
        else:
            record.steps["tables"] = "unchanged"
        todo: list[str] = []
        keys: dict[str, str] = {}
        for step in JOB_STEPS:
            if not plan.pipeline.enabled(step):
                if steps.pop(step, None) is not None:
                    self._remove_step_output(step, cid)
                    write_step_states(self.warehouse, cid, steps)
                record.steps[step] = "off"
                continue
            key = step_key(key, step, plan.pipeline)
            old = steps.get(step)
            lost = self._lost_output(old) if old is not None and old.cache_key == key else None
            if lost is not None:
                plan.notes.append(f"{step}: {lost}; redone")
            if old is not None and old.cache_key == key and lost is None:
                record.steps[step] = "unchanged" + (f" ({old.status}: {old.note})"
                                                    if old.status != "done" else "")
                continue
            todo.append(step)
            keys[step] = key
        if not todo:
            return
        job = StepsJob(cid, str(self.warehouse), str(self.reports_dir), tuple(todo),
                       plan.pipeline.step_config("stats"), plan.layout.config.baseline_strategy,
                       plan.layout.config)
        future: Future[StepsDone] = Future()
        if self.pool is None:
            future.set_result(run_steps_job(job))
        else:
            future = self.pool.submit(run_steps_job, job)
        self._pending.append(_Pending(plan, record, steps, keys, job, future))
        if self.pool is None:
            self.collect()

    def collect(self, *, block: bool = False) -> None:
        """Record the jobs that are back (``block``: wait for every one), in the order their
        campaigns finished."""
        while self._pending:
            item = self._pending[0]
            if not block and not item.future.done():
                return
            self._pending.pop(0)
            try:
                try:
                    done = item.future.result()
                except BrokenProcessPool:  # a step worker died: this job again, alone
                    assert self.pool is not None
                    done = self.pool.run_alone(run_steps_job, item.job)
            except Exception as err:  # its worker died again, or the job could not be sent
                reason = (f"{type(err).__name__}: {err} (the step worker running it died; "
                          "redone next night)")
                done = StepsDone(item.job.campaign_id,
                                 [(s, StepResult("failed", reason), 0.0) for s in item.job.steps],
                                 worker="")
            self._record(item, done)

    def _record(self, item: _Pending, done: StepsDone) -> None:
        cid, steps, record = item.plan.campaign_id, item.states, item.record
        record.steps_worker = done.worker
        for step, res, seconds in done.results:
            record.step_seconds[step] = seconds
            steps[step] = StepState(step, item.keys[step] if res.status != "failed" else "",
                                    res.status, res.note, self._where(res.output),
                                    self.nightly_id, res.detail)
            write_step_states(self.warehouse, cid, steps)
            record.steps[step] = res.status + (f": {res.note}" if res.note else "")
            failpoint(step)

    def _broken_tables(self, cid: str) -> list[str]:
        """Why the campaign's runs or events table is not a whole Parquet file (12 bytes read
        of each, as of the runs' signals: truncation is what a crash or a copy cut short
        leaves; damage inside a file is named by whatever reads it)."""
        out = []
        for table in ("runs", "events"):
            path = self.warehouse / table / f"campaign_id={cid}" / "part-0.parquet"
            problem = part_problem(path) if path.exists() else None
            if problem is not None:
                out.append(problem)
        return out

    def _lost_output(self, old: StepState) -> str | None:
        """Why a done step's output is gone or unreadable (None while it is there)."""
        if old.status != "done" or not old.output:
            return None
        path = Path(old.output) if Path(old.output).is_absolute() else \
            self.warehouse / old.output
        if not path.is_file():
            return f"its output {path} is gone"
        return part_problem(path) if path.suffix == ".parquet" else None

    def _write_tables(self, plan: CampaignPlan) -> None:
        plan.load_full_states(self.warehouse)
        outcomes = [outcome_of(plan.states[r]) for r in plan.order if r in plan.states]
        write_tables(self.writer, plan.layout, outcomes)

    def _remove_step_output(self, step: str, cid: str) -> None:
        if step == "stats":
            remove_stats(self.warehouse, cid)
        else:
            remove_file(self.reports_dir / f"{cid}.html")

    def index(self) -> None:
        """The index page of every campaign in the warehouse that has a report (after every
        job is recorded)."""
        self.collect(block=True)
        reports = {}
        base = self.warehouse / "nightly_steps"
        for part in sorted(base.glob("campaign_id=*")) if base.is_dir() else []:
            cid = part.name.split("=", 1)[1]
            try:
                st = read_step_states(self.warehouse, cid).get("report")
            except WarehouseError as err:  # rebuilt when that campaign is next planned
                self.notes.append(f"index page: {err}; that campaign is left out")
                continue
            if st is not None and st.status == "done" and st.detail_json:
                reports[cid] = st
        if not reports:
            return
        key = sha256_json({"reports": sorted((c, s.cache_key) for c, s in reports.items()),
                           "code": code_version("report"), "dir": self._where(self.reports_dir)})
        state_path = control_dir(self.warehouse) / "index-state.json"
        saved = read_json(state_path)
        if saved is not None and saved.get("key") == key:
            return
        failpoint("index")
        job = (str(self.warehouse), str(self.reports_dir),
               [reports[c].detail_json for c in sorted(reports)])
        try:
            res = (run_index_job(job) if self.pool is None
                   else self.pool.submit(run_index_job, job).result())
        except Exception as err:  # recorded in the summary; the night's runs stand
            self.notes.append(f"index page failed: {type(err).__name__}: {err}")
            return
        if res.note:
            self.notes.append(res.note)
        write_json(state_path, {"key": key if res.status == "done" else "",
                                "status": res.status, "output": res.output})

    def _where(self, path: str | Path) -> str:
        """A path as the state keeps it: relative to the warehouse when inside it (a moved
        warehouse keeps its state)."""
        if not str(path):
            return ""
        full = Path(path) if Path(path).is_absolute() else self.warehouse / path
        try:
            return str(full.resolve().relative_to(self.warehouse.resolve()))
        except ValueError:
            return str(full.resolve())
