"""The nightly batch: every campaign under a root, incrementally, into one warehouse.

:func:`run_nightly` takes the warehouse lock, discovers the campaigns, decides per run what to redo
(:mod:`brake_campaign.nightly.plan`), runs those runs on the executor
(:mod:`brake_campaign.nightly.executor`), and, as each campaign's last run comes back, rebuilds its
tables and redoes its statistics and report if their keys changed. It ends with the index page and a
JSON summary.

Order of writes, so that a kill at any moment is harmless (the next night completes the same
warehouse as an uninterrupted run): a run's signals (by the worker) -> the run's state
(checkpointed every few seconds, with the attempt log first) -> the campaign's tables -> the
campaign's step state -> statistics -> report -> index. Each write is atomic; each later
write is keyed on what the earlier ones hold, so whatever a kill leaves undone is redone.

Where the time goes: as soon as the plan shows runs to redo, the workers start (the fork
server imports and warms the per-run code) while the driver loads the campaigns' contexts,
and a step worker starts importing the statistics and report code; a campaign's statistics
and report then run on that step worker as soon as its last run is in, beside the runs of
other campaigns and the steps of others (:mod:`brake_campaign.nightly.finish`).
"""

from __future__ import annotations

import logging
import os
import socket
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from os import PathLike
from pathlib import Path
from typing import Any

from brake_campaign.campaign.layout import discover_campaigns
from brake_campaign.core.atomic import write_error
from brake_campaign.core.failpoints import failpoint
from brake_campaign.errors import BrakeCampaignError, NightlyError, SchedulerError, describe
from brake_campaign.nightly.codec import dumps_record
from brake_campaign.nightly.executor import (
    Executor,
    LocalExecutor,
    StepPool,
    default_jobs,
    make_executor,
)
from brake_campaign.nightly.finish import JOB_STEPS, CampaignSteps, init_step_worker
from brake_campaign.nightly.plan import CampaignPlan, plan_campaign
from brake_campaign.nightly.remote import context_problem, run_task
from brake_campaign.nightly.result import CampaignRecord, NightlyResult, RunRecord
from brake_campaign.nightly.state import (
    RunState,
    append_log,
    control_dir,
    log_row,
    set_aside_unreadable_logs,
    write_file_memo,
    write_json,
    write_run_states,
)
from brake_campaign.nightly.tables import state_of
from brake_campaign.nightly.task import RunReport, RunTask, error_report
from brake_campaign.pipeline.config import PipelineConfig, load_pipeline
from brake_campaign.process.options import ProcessOptions
from brake_campaign.warehouse.layout import check_id
from brake_campaign.warehouse.lock import WarehouseLock, clean_temp_files
from brake_campaign.warehouse.origin import check_origin
from brake_campaign.warehouse.writer import WarehouseWriter

logger = logging.getLogger(__name__)

RunCallback = Callable[["RunRecord"], None]
StartCallback = Callable[[int, str], None]


def _nightly_id() -> str:
    """Sortable and unique: two nights started by one process in the same second (a rerun
    right after a short night) must not share an id, or the second's summary replaces the
    first's."""
    return (f"{datetime.now(UTC):%Y%m%dT%H%M%S.%f}Z-{socket.gethostname()}-{os.getpid()}"
            f"-{uuid.uuid4().hex[:6]}")


class _Night:
    def __init__(self, root: Path, warehouse: Path, base: PipelineConfig, *, jobs: int | None,
                 scheduler: str | None, reports_dir: Path, rehash: bool, checkpoint_s: float,
                 on_start: StartCallback | None, on_run: RunCallback | None,
                 low_memory: bool = False):
        self.root, self.warehouse, self.base = root, warehouse, base
        self.jobs, self.scheduler, self.reports_dir = jobs, scheduler, reports_dir
        self.rehash, self.checkpoint_s, self.low_memory = rehash, checkpoint_s, low_memory
        self.on_start, self.on_run = on_start, on_run
        self.writer = WarehouseWriter(warehouse)
        self.nightly_id = _nightly_id()
        self.result = NightlyResult(self.nightly_id, str(root), str(warehouse),
                                    str(reports_dir), datetime.now(UTC).isoformat())
        self.plans: dict[str, CampaignPlan] = {}
        self.records: dict[str, CampaignRecord] = {}
        self._seq = 0
        self._last_checkpoint = time.monotonic()
        self.steps = CampaignSteps(warehouse, self.writer, reports_dir, self.nightly_id,
                                   self.result.notes)
        self.executor: Executor | None = None
        self.step_pool: StepPool | None = None

    # planning -----------------------------------------------------------------------------
    def plan(self) -> None:
        folders = discover_campaigns(self.root)
        if not folders:
            raise NightlyError(describe("no campaign folder (one holding a campaign.toml) "
                                        "below the root", file=self.root))
        for folder in folders:
            folder = folder.resolve()
            try:
                plan = plan_campaign(folder, self.warehouse, self.base, rehash=self.rehash)
            except BrakeCampaignError as err:
                self._campaign_failed(folder.name, folder, str(err))
                continue
            cid = plan.campaign_id
            if cid in self.plans:
                self._campaign_failed(cid, folder, describe(
                    f"campaign id {cid!r} is also the id of {self.plans[cid].folder}; "
                    "not processed (rename one campaign_id)", file=folder / "campaign.toml"))
                continue
            try:  # a campaign of that id from another folder, written by ingest or process
                check_origin(self.warehouse, plan.layout)
            except BrakeCampaignError as err:
                self._campaign_failed(cid, folder, str(err))
                continue
            # the same campaign moved is no news to the nightly, whose keys do not depend on
            # where the share is mounted: no note (the origin follows with the next tables)
            self.plans[cid] = plan
            logger.info("campaign %s: %d run(s), %d to redo (%s)", cid, len(plan.order),
                     len(plan.todo), folder)
            self.records[cid] = CampaignRecord(cid, str(folder), runs=len(plan.order),
                                               redone=len(plan.todo), notes=plan.notes)
            if plan.todo:  # the workers start now, beside the rest of the night's planning
                self._start_workers(len(plan.todo), len(folders))
            self._decide_invalid(plan)
            for run_id in plan.order:
                if run_id not in plan.todo and run_id not in plan.invalid:
                    self._unchanged(plan, plan.states[run_id])

    def _absent_campaigns(self) -> None:
        """A campaign the warehouse holds but the root no longer does is kept as it is."""
        base = self.warehouse / "nightly_state"
        known = {rec.campaign_id for rec in self.records.values()}
        gone = sorted(p.name.split("=", 1)[1] for p in base.glob("campaign_id=*")
                      ) if base.is_dir() else []
        gone = [c for c in gone if c not in known]
        if gone:
            self.result.notes.append(f"campaign(s) in the warehouse but not below the root, "
                                     f"kept as they are: {', '.join(gone)}")

    def _campaign_failed(self, cid: str, folder: Path, error: str) -> None:
        logger.error("campaign %s (%s) failed: %s", cid, folder, error)
        key = cid if cid not in self.records else f"{cid} ({folder})"
        self.records[key] = CampaignRecord(cid, str(folder), status="failed", error=error)

    def _unchanged(self, plan: CampaignPlan, st: RunState) -> None:
        reported = (control_dir(self.warehouse) / "summaries" / f"{st.nightly_id}.json"
                    ).is_file() if st.nightly_id else False
        self.result.runs.append(RunRecord(plan.campaign_id, st.run_id, st.status, "unchanged",
                                          st.step, st.error, st.file, since=st.nightly_id,
                                          reported=reported))

    def _decide_invalid(self, plan: CampaignPlan) -> None:
        """Runs whose id cannot be used: their outcome is the layout's verdict."""
        for run_id, message in plan.invalid.items():
            prev = plan.states.get(run_id)
            if prev is not None and prev.cache_key == plan.keys[run_id]:
                self._unchanged(plan, prev)
                continue
            fields = {"ingest_status": "failed", "ingest_error": message}
            st = RunState(run_id, plan.keys[run_id], "quarantined", "ingest", message,
                          "runsheet.csv", dumps_record(fields), "[]", self.nightly_id, 0.0,
                          "driver")
            self._store(plan, st, log=[{"run_id": run_id, "time_utc": datetime.now(UTC),
                                        "step": "ingest", "status": "failed",
                                        "duration_s": 0.0, "error": message,
                                        "file": "runsheet.csv"}])

    # running ------------------------------------------------------------------------------
    def _prepare(self, plan: CampaignPlan) -> list[Any]:
        """The tasks of a campaign's runs, once a worker has loaded what they share (its DBC,
        channel map, vehicle and rim response: a campaign whose shared inputs cannot be used
        fails as a whole, before any of its runs is sent). The worker that checks keeps
        them for its runs; the driver loads none of them (:mod:`.task`)."""
        assert self.executor is not None  # started when the plan found runs to redo
        problem = self.executor.call(context_problem, (str(plan.folder), plan.campaign_key))
        if problem:
            raise BrakeCampaignError(problem)
        options = self._process_options(plan)
        versions = tuple((s, v["code"]) for s, v in plan.run_steps.items()
                         if isinstance(v, dict))
        return [RunTask(str(plan.folder), plan.campaign_id, run_id, str(self.warehouse.resolve()),
                        plan.keys[run_id], plan.campaign_key, plan.process, options, versions,
                        self.low_memory)
                for run_id in plan.todo]

    def _process_options(self, plan: CampaignPlan) -> dict[str, Any] | None:
        """The process options that differ from the defaults (None if none do)."""
        chosen = plan.pipeline.step_config("process")
        if not plan.process or not chosen:
            return None

        changed = {k: v for k, v in chosen.items() if getattr(ProcessOptions(), k) != v}
        if not changed:
            return None
        return changed

    def run(self) -> NightlyResult:
        try:
            self.plan()
            self._absent_campaigns()
            tasks: list[Any] = []
            idle = []
            for cid, plan in self.plans.items():
                if not plan.todo:
                    idle.append(plan)
                    continue
                try:
                    tasks += self._prepare(plan)
                except BrakeCampaignError as err:
                    rec = self.records[cid]
                    rec.status, rec.error, rec.redone = "failed", str(err), 0
                    plan.todo, plan.pending = [], 0
            if tasks and self.executor is not None:
                self._execute(self.executor, tasks, idle)
                self.executor.close()  # its workers' memory goes before the last steps
                self.executor = None
            else:
                for plan in idle:
                    self._finish(plan)
            self.steps.index()
        finally:
            if self.executor is not None:
                self.executor.close()
            if self.step_pool is not None:
                self.step_pool.close()
        return self._close()

    def _start_workers(self, n_tasks: int, n_campaigns: int) -> None:
        """Start the run workers and the first step worker (once a night): their imports
        run while the driver plans and prepares the campaigns. Steps go to the step workers
        unless no campaign of the root can have statistics or a report."""
        if self.executor is None:
            self.executor = make_executor(self.jobs, self.scheduler)
        self.executor.start(n_tasks)
        if self.step_pool is None and any(self.base.enabled(s) for s in JOB_STEPS):
            workers = (self.executor.workers if isinstance(self.executor, LocalExecutor)
                       else default_jobs())
            self.step_pool = StepPool(max(1, min(workers, n_campaigns)), init_step_worker)
            self.step_pool.warm()
            self.steps.attach(self.step_pool)

    def _execute(self, executor: Executor, tasks: list[Any], idle: list[CampaignPlan]) -> None:
        """Run the tasks; campaigns without runs to redo are finished while they run."""
        self.result.executor = executor.description
        logger.info("%d run(s) to do on %s", len(tasks), executor.description)
        if self.on_start is not None:
            self.on_start(len(tasks), executor.description)
        back: set[tuple[str, str]] = set()
        try:
            results = executor.map_unordered(run_task, tasks)
            for plan in idle:
                self._finish(plan)
            for task, result in results:
                back.add((task.campaign_id, task.run_id))
                if not isinstance(result, RunReport):
                    result = error_report(task, f"{type(result).__name__}: {result}", 0.0)
                plan = self.plans[task.campaign_id]
                self._record(plan, result)
                failpoint("run-result")
                if time.monotonic() - self._last_checkpoint >= self.checkpoint_s:
                    self._checkpoint_all()
                    self._last_checkpoint = time.monotonic()
                if plan.pending == 0:
                    self._finish(plan)
                self.steps.collect()
        except SchedulerError as err:  # the cluster went away: keep what is done, name the rest
            self._lost(tasks, back, err)
        except BaseException:  # interrupted: keep what is done
            self._checkpoint_all()
            raise

    def _lost(self, tasks: list[Any], back: set[tuple[str, str]], err: SchedulerError) -> None:
        """The scheduler went away: checkpoint the runs that came back; the others are not
        done (no state is stored for them, so the next night does them), and neither are
        their campaigns' tables, statistics and report. The night's error says why."""
        self._checkpoint_all()
        self.result.error = str(err)
        logger.error("nightly %s: %s", self.nightly_id, err)
        left: dict[str, int] = {}
        for task in tasks:
            if (task.campaign_id, task.run_id) in back:
                continue
            left[task.campaign_id] = left.get(task.campaign_id, 0) + 1
            record = RunRecord(task.campaign_id, task.run_id, "error", "not_done", "worker",
                               f"not done: {err}")
            self.result.runs.append(record)
            if self.on_run is not None:
                self.on_run(record)
        for cid, n in left.items():
            rec = self.records[cid]
            rec.status = "failed"
            rec.error = (f"{n} of {rec.redone} run(s) to redo not done (the Dask scheduler went "
                         "away); tables, statistics and report not updated: the next night "
                         "does them")

    def _record(self, plan: CampaignPlan, report: Any) -> None:
        key = plan.keys[report.run_id]
        produced = report.outcome.fields
        expected = plan.file_hashes.get(report.run_id, {})
        if report.status != "error" and any(produced.get(k) not in (None, v)
                                            for k, v in expected.items()):
            key = ""  # a file changed while the run was done: redo it next night
            plan.notes.append(f"run {report.run_id}: its files changed while it was "
                              "processed; it is redone next night")
        if report.status == "error" or report.outcome.fields.get("ingest_status") != "ok":
            self.writer.remove_run_data(plan.campaign_id, report.run_id)  # no stale data
        attempts = list(report.outcome.log) or [{
            "run_id": report.run_id, "time_utc": datetime.now(UTC), "step": report.step,
            "status": "failed", "duration_s": report.duration_s, "error": report.error,
            "file": report.file}]
        self._store(plan, state_of(report, cache_key=key, nightly_id=self.nightly_id),
                    log=attempts)
        plan.pending -= 1

    def _store(self, plan: CampaignPlan, st: RunState, *, log: list[dict[str, Any]]) -> None:
        plan.states[st.run_id] = st
        plan.fresh.add(st.run_id)
        plan.dirty = True
        plan.attempt_rows += log
        plan.log_rows.append(log_row(st.run_id, self.nightly_id, st.status, st.step,
                                     st.duration_s, st.error, st.file, st.worker))
        record = RunRecord(plan.campaign_id, st.run_id, st.status, "done", st.step, st.error,
                           st.file, st.duration_s, st.worker, self.nightly_id)
        self.result.runs.append(record)
        if st.status == "ok":
            logger.info("run %s/%s: ok (%.2f s, %s)", record.campaign_id, record.run_id,
                     record.duration_s, record.worker or "driver")
        else:
            # INFO: the night's summary names every failed run; its log file keeps this line
            logger.info("run %s/%s: %s in step %s%s: %s", record.campaign_id, record.run_id,
                        record.status, record.step, f" ({record.file})" if record.file else "",
                        record.error)
        if self.on_run is not None:
            self.on_run(record)

    # writing ------------------------------------------------------------------------------
    def _checkpoint_all(self) -> None:
        """Checkpoint every campaign with news; one whose state cannot be written fails (the
        others go on, as when its tables cannot be written)."""
        for plan in self.plans.values():
            if not plan.dirty:
                continue
            try:
                self._checkpoint(plan)
            except BrakeCampaignError as err:
                record = self.records[plan.campaign_id]
                record.status, record.error = "failed", str(err)
                logger.error("campaign %s failed: %s", plan.campaign_id, err)

    def _checkpoint(self, plan: CampaignPlan) -> None:
        cid = plan.campaign_id
        plan.load_full_states(self.warehouse)
        if plan.attempt_rows:
            self.writer.append_log(cid, plan.attempt_rows)
            plan.attempt_rows = []
        if plan.log_rows:
            self._seq += 1
            append_log(self.warehouse, cid, self.nightly_id, self._seq, plan.log_rows)
            plan.log_rows = []
        if plan.memo.changed:
            write_file_memo(self.warehouse, cid, plan.memo)
        write_run_states(self.warehouse, cid, plan.ordered_states())
        plan.dirty = False
        failpoint("checkpoint")

    def _finish(self, plan: CampaignPlan) -> None:
        cid = plan.campaign_id
        record = self.records[cid]
        try:
            plan.notes += set_aside_unreadable_logs(self.warehouse, cid)
            for run_id in plan.removed:
                if check_id_ok(run_id):
                    self.writer.remove_run_data(cid, run_id)
            if plan.dirty or plan.removed or plan.memo.changed:
                self._checkpoint(plan)
                failpoint("campaign-state")
            self.steps.run(plan, record)
        except BrakeCampaignError as err:
            record.status, record.error = "failed", str(err)
            logger.error("campaign %s failed: %s", cid, err)

    def _close(self) -> NightlyResult:
        res = self.result
        res.campaigns = list(self.records.values())
        res.finished_utc = datetime.now(UTC).isoformat()
        started = datetime.fromisoformat(res.started_utc)
        res.duration_s = (datetime.fromisoformat(res.finished_utc) - started).total_seconds()
        path = control_dir(self.warehouse) / "summaries" / f"{self.nightly_id}.json"
        res.summary_path = str(path)
        data = res.to_dict()
        write_json(path, data)
        write_json(control_dir(self.warehouse) / "last-summary.json", data)
        done = sum(r.action == "done" for r in res.runs)
        failed = sum(r.action == "done" and r.status != "ok" for r in res.runs)
        logger.info("nightly %s: %d run(s) done (%d failed), %d unchanged, in %.1f s; summary %s",
                 self.nightly_id, done, failed, len(res.runs) - done, res.duration_s, path)
        return res


def check_id_ok(run_id: str) -> bool:
    try:
        check_id(run_id, "run id")
    except BrakeCampaignError:
        return False
    return True


def run_nightly(root: str | PathLike[str], warehouse: str | PathLike[str], *,
                jobs: int | None = None, scheduler: str | None = None,
                pipeline: str | PathLike[str] | None = None,
                reports_dir: str | PathLike[str] | None = None, rehash: bool = False,
                checkpoint_s: float = 2.0, on_start: StartCallback | None = None,
                on_run: RunCallback | None = None, low_memory: bool = False,
                strict: bool = False) -> NightlyResult:
    """Process every new or changed run of every campaign below ``root`` into ``warehouse``.

    Parameters
    ----------
    root : path-like
        Folder holding campaign folders (any depth).
    warehouse : path-like
        Warehouse folder (created if absent).
    jobs : int, optional
        Worker processes of the local pool for the runs (default: the CPUs this process may
        use); the campaigns' statistics and reports run on at most as many step workers of
        their own.
    scheduler : str, optional
        Address of a Dask distributed scheduler; the runs then run on its workers.
    pipeline : path-like, optional
        Pipeline file (default: the shipped ``pipelines/nightly.toml``).
    reports_dir : path-like, optional
        Where the HTML reports and the index go (default: ``<warehouse>/reports``).
    rehash : bool
        Hash every input file's content, ignoring the (size, mtime) memo.
    checkpoint_s : float
        Interval [s] at which finished runs' states are saved during a long night.
    on_start, on_run : callable, optional
        ``on_start(n_runs, executor_description)`` before the runs start,
        ``on_run(record)`` after each.
    low_memory : bool
        Each worker stores a run's signals before processing it, in one thread
        (:func:`brake_campaign.pipeline.campaign.run_campaign`); with ``jobs=1`` a night holds
        one run's data at a time. Not part of any cache key: the results are the same.
    strict : bool
        ``exit_status`` 1 for every run not ok, a quarantined run whose inputs did not change
        included (by default such a known bad run does not fail the night again).

    Returns
    -------
    NightlyResult
        Every campaign's and run's record (redone, unchanged, failed, quarantined, with the
        reason), the night's notes, its duration [s], the path of its JSON summary and the
        command's ``exit_status`` (0 all done, or failed before with unchanged inputs; 1 runs
        that failed tonight, failed steps or campaigns).

    Raises
    ------
    WarehouseLockedError
        Another nightly holds the warehouse (the message names it).
    WarehouseError, ConfigError, NightlyError
        The warehouse is unwritable, the pipeline file is invalid, or there is no campaign:
        nothing could run.
    """
    root, warehouse = Path(root), Path(warehouse)
    if not root.is_dir():
        raise NightlyError(describe("the campaign root is not a folder", file=root))
    base = load_pipeline(pipeline)
    WarehouseWriter(warehouse)  # unwritable: fail before the lock is even tried
    reports = Path(reports_dir) if reports_dir is not None else warehouse / "reports"
    with WarehouseLock(warehouse, command=f"nightly {root}") as lock:
        failpoint("locked")
        clean_temp_files(warehouse)
        night = _Night(root, warehouse, base, jobs=jobs, scheduler=scheduler,
                       reports_dir=reports, rehash=rehash, checkpoint_s=checkpoint_s,
                       on_start=on_start, on_run=on_run, low_memory=low_memory)
        night.result.strict = strict
        if lock.recovered is not None:
            night.result.notes.append(f"recovered the stale lock of {lock.recovered.describe()}")
        with night_log(control_dir(warehouse) / "logs" / f"{night.nightly_id}.log"):
            logger.info("nightly %s: %s into %s", night.nightly_id, root, warehouse)
            return night.run()


@contextmanager
def night_log(path: Path) -> Iterator[None]:
    """The night's own log file: every INFO line of brake_campaign while the night runs,
    whatever the command line asked for (``<warehouse>/_nightly/logs/<nightly_id>.log``)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(path, encoding="utf-8")
    except OSError as err:
        raise write_error(path, err, what="cannot write the night's log") from err
    handler.setLevel(logging.INFO)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    package = logging.getLogger("brake_campaign")
    level = package.level
    if package.getEffectiveLevel() > logging.INFO:
        package.setLevel(logging.INFO)
    package.addHandler(handler)
    try:
        yield
    finally:
        package.removeHandler(handler)
        package.setLevel(level)
        handler.close()
