"""Ingest (and process) every run of a campaign into the warehouse.

Each run is done by :func:`do_run`, a function of the campaign folder, the run id and the
warehouse root alone, so a process pool or a Dask worker can run it; it writes that run's
signal tables and returns the run's row, events and log rows. :func:`run_campaign` gathers
the rows and writes the campaign's runs, events and log tables. A failing run is recorded with
its reason and the others go on; raw files are only ever read. That holds for any exception: a
file that cannot be read fails its run naming the file, and an exception that is a defect of
brake_campaign (not one of :mod:`brake_campaign.errors`) fails its run too, recorded as such
(:attr:`RunOutcome.defect`), and never stops the campaign or its tables.
:func:`run_campaign` holds the warehouse lock
(:class:`~brake_campaign.warehouse.lock.WarehouseLock`, which the nightly holds too) while it
writes, and refuses a campaign whose id the warehouse holds for another campaign folder
(:mod:`brake_campaign.warehouse.origin`).

A thread beside the run loop takes the work that releases the GIL: it hashes a run's files
while the run is parsed, and stores a run's signals (Parquet encoding, zstd, fsync) while the
run is processed or, in :func:`run_campaign`, while the next run is read. One thread, so that
the parse keeps a core of its own on a two-core machine. At most one store is pending, so a
campaign holds at most two runs' signals at a time; a run counts as done only once its files
are on disk, and a store that fails fails its run.

``low_memory=True`` does the same work one thing after the other in the calling thread: the
files are hashed, then read, the signals stored, and only then is the run processed or the
next one read. One run's data at a time, at the price of the overlap
(``benchmarks/bench_ingest.py`` measures both).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import pandas as pd

from brake_campaign.campaign.config import CampaignConfig
from brake_campaign.core.blas_threads import one_blas_thread
from brake_campaign.core.heap import keep_freed_memory
from brake_campaign.errors import (
    BrakeCampaignError,
    WarehouseError,
    WarehouseWriteError,
    defect_message,
    describe,
)
from brake_campaign.pipeline.config import campaign_pipeline, load_pipeline
from brake_campaign.pipeline.context import CampaignContext, load_context
from brake_campaign.pipeline.runs import (
    RunInFlight,
    RunOutcome,
    finish_run,
    helper_thread,
    log_row,
    start_ingest,
)
from brake_campaign.pipeline.runs_table import campaign_runs, runsheet_table
from brake_campaign.process.options import ProcessOptions
from brake_campaign.warehouse.campaign_tables import write_campaign_tables
from brake_campaign.warehouse.lock import WarehouseLock, clean_temp_files
from brake_campaign.warehouse.origin import check_origin
from brake_campaign.warehouse.writer import WarehouseWriter

logger = logging.getLogger(__name__)

ProgressCallback = Callable[[str, str, int, int], None]  # (run_id, status, done, total)


@dataclass
class CampaignResult:
    """What :func:`run_campaign` did to one campaign.

    Attributes
    ----------
    campaign_id : str
        From ``campaign.toml``.
    runs : pandas.DataFrame
        The runs table as written to the warehouse, one row per run of the run sheet.
    outcomes : list of RunOutcome
        One per run, in run-sheet order: status ``"ok"`` or ``"failed"`` and the reason.
    notes : list of str
        Campaign-level notes that stopped nothing (a DBC under another name, no weather
        log, ...).
    config : CampaignConfig
        The campaign's ``campaign.toml``.
    """

    campaign_id: str
    runs: pd.DataFrame
    outcomes: list[RunOutcome]
    notes: list[str]
    config: CampaignConfig

    @property
    def failed(self) -> list[RunOutcome]:
        """The outcomes of the runs that failed, each with its :attr:`RunOutcome.error`."""
        return [o for o in self.outcomes if o.status != "ok"]


def do_run(ctx: CampaignContext, run_id: str, writer: WarehouseWriter, *,
           process: bool = True, process_options: ProcessOptions | None = None,
           low_memory: bool = False) -> RunOutcome:
    """Ingest (and process) one run and store its signals; never raises for bad data.

    ``process_options`` (from the pipeline config) are handed to the process step as
    ``options=``; None leaves the step's defaults. ``low_memory``: store the signals before
    processing, in this thread (see the module docs). Returns once the run's files are on
    disk. Unless ``low_memory``, the process keeps the memory a run frees for the next
    (:func:`~brake_campaign.core.heap.keep_freed_memory`).
    """
    if not low_memory:
        keep_freed_memory()
    with helper_thread(low_memory) as helper:
        return finish_run(start_run(ctx, run_id, writer, helper, process=process,
                                    process_options=process_options), writer)


def start_run(ctx: CampaignContext, run_id: str, writer: WarehouseWriter,
              helper: Executor, *,
              process: bool = True, process_options: ProcessOptions | None = None
              ) -> RunInFlight:
    """:func:`do_run` up to the store of the run's signals, which goes on in ``helper``;
    :func:`~brake_campaign.pipeline.runs.finish_run` waits for it and gives the outcome.
    Numpy's and scipy's BLAS run on one thread meanwhile
    (:func:`~brake_campaign.core.blas_threads.one_blas_thread`)."""
    with one_blas_thread():
        return _start_run(ctx, run_id, writer, helper, process=process,
                          process_options=process_options)


def _start_run(ctx: CampaignContext, run_id: str, writer: WarehouseWriter,
               helper: Executor, *, process: bool, process_options: ProcessOptions | None
               ) -> RunInFlight:
    run, sig = start_ingest(ctx, run_id, writer, helper)
    if sig is None:  # not ingested: failed already
        return run
    outcome = run.outcome
    if process:
        # start-up: +475 ms CPU if at the top (bench_startup.py --lazy-imports)
        from brake_campaign.pipeline.process_step import process_signals

        t_process = time.perf_counter()
        try:
            process_signals(ctx, run_id, sig, writer, outcome, options=process_options)
        except WarehouseWriteError:
            raise  # the warehouse refuses writes: the command stops (see run_campaign)
        except Exception as err:  # process_signals records the data's errors; this is ours
            message = defect_message(err, doing="processing the run")
            outcome.status, outcome.defect = "failed", message
            outcome.fields.update(process_status="failed", process_error=message)
            outcome.log.append(log_row(run_id, "process", "failed",
                                       time.perf_counter() - t_process, message))
    return run


def _defect(run_id: str, err: Exception) -> RunOutcome:
    """A run stopped by an error outside the recording of bad data: a store that failed (one of
    :mod:`brake_campaign.errors`), or any other exception (a defect of brake_campaign)."""
    message = str(err) if isinstance(err, BrakeCampaignError) else \
        defect_message(err, doing="ingesting and storing the run")
    return RunOutcome(run_id, "failed", {"ingest_status": "failed", "ingest_error": message},
                      log=[log_row(run_id, "ingest", "failed", 0.0, message)],
                      defect="" if isinstance(err, BrakeCampaignError) else message)


def runsheet_fields(ctx: CampaignContext) -> pd.DataFrame:
    """Run-sheet columns plus test day, run order and the weather at each run start
    (:func:`~brake_campaign.pipeline.runs_table.runsheet_table` of the campaign's context)."""
    return runsheet_table(ctx.layout, ctx.weather)


def run_campaign(campaign_dir: str | PathLike[str], warehouse_root: str | PathLike[str], *,
                 process: bool = True, progress: ProgressCallback | None = None,
                 process_options: ProcessOptions | None = None,
                 low_memory: bool = False) -> CampaignResult:
    """Ingest and process every run of one campaign; write its runs, events and log tables.

    What ``brake-campaign process`` (and, with ``process=False``, ``ingest``) does. Each run's
    Autobox MDF4, rim CSV and CAN log are read, the rim aligned onto the Autobox clock and the
    signals stored on the run's 2 kHz grid; then :func:`brake_campaign.process.process_run`
    measures the run. A run that fails is recorded with the file and the reason, and the
    others go on.

    Parameters
    ----------
    campaign_dir : path-like
        The campaign folder (holding ``campaign.toml``; see the campaign-folder contract).
    warehouse_root : path-like
        The warehouse folder; created if absent. The campaign's partitions are replaced.
    process : bool
        False: ingest only (signals, runs table, ingest log), no processing.
    progress : callable, optional
        Called as ``progress(run_id, status, done, total)`` after every run.
    process_options : ProcessOptions, optional
        Tune the processing. None: the ``[process]`` table of the campaign's
        ``pipeline.toml`` over the shipped ``pipelines/nightly.toml``, as the nightly takes
        it (so that ``process`` and the nightly give the same runs table); the file is read
        and checked by ``ingest`` too.
    low_memory : bool
        One run's data in memory at a time: hash, read, store and process each run in turn
        in this thread, without overlapping the store with the next run's read (slower; see
        the module docs). Otherwise the process keeps up to 128 MB of the memory a run frees
        for the next run (:func:`~brake_campaign.core.heap.keep_freed_memory`).

    Returns
    -------
    CampaignResult
        The runs table written, every run's outcome, the campaign's notes and config.

    Raises
    ------
    CampaignLayoutError, ConfigError, InputFileError
        The folder, its ``campaign.toml`` or its ``runsheet.csv`` cannot be used at all.
    WarehouseLockedError
        Another command (a nightly, another ``process``) writes into the warehouse.
    WarehouseError
        The warehouse holds the campaign id for another campaign folder (the message names
        both), or refuses a write.

    Examples
    --------
    >>> from brake_campaign.pipeline.campaign import run_campaign
    >>> result = run_campaign("drops/2026-06-03_griesheim", "warehouse")  # doctest: +SKIP
    >>> [(o.run_id, o.error) for o in result.failed]                      # doctest: +SKIP
    """
    ctx = load_context(campaign_dir)
    # the campaign's pipeline.toml, checked as the nightly checks it (a broken one stops the
    # command); its [process] options are the processing's unless the caller gives others
    pipeline = campaign_pipeline(load_pipeline(), ctx.campaign_dir)
    if process and process_options is None:
        process_options = ProcessOptions(**pipeline.step_config("process"))
    _outside_campaign(Path(warehouse_root), ctx.campaign_dir)
    writer = WarehouseWriter(warehouse_root)
    command = f"{'process' if process else 'ingest'} {ctx.campaign_dir.resolve()}"
    with WarehouseLock(writer.root, command=command):
        clean_temp_files(writer.root)  # what killed writers left, as the nightly does
        moved = check_origin(writer.root, ctx.layout)
        if moved is not None:
            ctx.notes.append(moved)
        return _run_locked(ctx, writer, process=process, progress=progress,
                           process_options=process_options, low_memory=low_memory)


def _outside_campaign(warehouse: Path, campaign_dir: Path) -> None:
    """Refuse a warehouse that is the campaign folder or lies inside it: raw files are only
    read, and the warehouse's ``runs/`` would be the campaign's own."""
    try:
        inside = warehouse.resolve().is_relative_to(campaign_dir.resolve())
    except (OSError, RuntimeError):  # links that cannot be resolved: the writer says why
        return
    if inside:
        raise WarehouseError(describe(
            "the warehouse is the campaign folder or lies inside it: its tables would be "
            "written among the raw files (the campaign's runs/ folder is the warehouse's "
            "runs table); not written", file=warehouse,
            expected=f"a warehouse folder outside {campaign_dir}"))


def _run_locked(ctx: CampaignContext, writer: WarehouseWriter, *, process: bool,
                progress: ProgressCallback | None,
                process_options: ProcessOptions | None,
                low_memory: bool = False) -> CampaignResult:
    """:func:`run_campaign` once the lock is held and the campaign id checked."""
    sheet = runsheet_fields(ctx)
    run_ids = list(ctx.layout.runs)
    for key in ctx.layout.problems:  # rows whose id was unusable still get reported
        if key not in ctx.layout.runs:
            run_ids.append(key)
    outcomes: list[RunOutcome] = []
    logger.info("campaign %s: %d run(s) to %s into %s", ctx.campaign_id, len(run_ids),
             "ingest and process" if process else "ingest", writer.root)

    def done(outcome: RunOutcome) -> None:
        outcomes.append(outcome)
        if outcome.status == "ok":
            logger.info("run %s: ok", outcome.run_id)
        else:
            # INFO, not WARNING: the command names every failed run in its result already
            logger.info("run %s: %s: %s", outcome.run_id, outcome.status, outcome.error)
        if progress is not None:
            progress(outcome.run_id, outcome.status, len(outcomes), len(run_ids))

    def settle(run: RunInFlight) -> None:
        try:
            done(finish_run(run, writer))
        except WarehouseWriteError:
            raise  # the warehouse refuses writes: nothing more can be stored, stop here
        except Exception as err:  # a store that failed: the run fails, the rest go on
            done(_defect(run.outcome.run_id, err))

    if not low_memory:
        keep_freed_memory()  # what a run frees, the next one takes (core/heap.py)
    pending: RunInFlight | None = None  # the previous run, stored while this one is read
    with helper_thread(low_memory) as helper:
        for run_id in run_ids:
            run: RunInFlight | None = None
            if run_id not in ctx.layout.runs:
                msg = "; ".join(ctx.layout.problems[run_id])
                outcome = RunOutcome(run_id, "failed",
                                     {"ingest_status": "failed", "ingest_error": msg},
                                     log=[log_row(run_id, "ingest", "failed", 0.0, msg,
                                                   "runsheet.csv")])
            else:
                try:
                    run = start_run(ctx, run_id, writer, helper, process=process,
                                    process_options=process_options)
                except WarehouseWriteError:
                    raise  # as in settle: the tables written before stay as they were
                except Exception as err:  # a defect of ours must not stop the others
                    outcome = _defect(run_id, err)
            if pending is not None:
                settle(pending)
            pending = run
            if run is None:
                done(outcome)
            elif low_memory:  # stored already: done before the next run is read
                settle(run)
                pending = None
        if pending is not None:
            settle(pending)
    runs = campaign_runs(sheet, outcomes)
    write_campaign_tables(writer, ctx.layout, runs, [e for o in outcomes for e in o.events],
                          log_rows=[row for o in outcomes for row in o.log])
    logger.info("campaign %s: runs, events and log tables written", ctx.campaign_id)
    return CampaignResult(ctx.campaign_id, runs, outcomes, ctx.notes, ctx.config)
