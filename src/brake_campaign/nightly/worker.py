"""The per-run work, as one picklable function that a process pool or a Dask worker runs.

:func:`run_task` gets a :class:`~brake_campaign.nightly.task.RunTask` (plain paths and keys,
nothing that holds a file open), ingests and processes the run with
:func:`brake_campaign.pipeline.campaign.do_run`, which writes the run's signal tables into the
warehouse, and returns a :class:`~brake_campaign.nightly.task.RunReport`; the driver sends
it through :mod:`brake_campaign.nightly.task`, which does not import this module.
It never raises: a run whose data are bad comes back ``quarantined`` with the reason (a file
that cannot be read, a run-sheet problem, a processing error, or a QC check that fails the
run, e.g. no reflector pulse; such a run keeps its signals for inspection), and a
failure of anything else (a defect, a share that is not mounted on this worker, code that
differs from the driver's) comes back ``error``, to be retried on the next night.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import replace
from functools import lru_cache

import numpy as np

from brake_campaign.core import iir, schema
from brake_campaign.core.atomic import remove_file
from brake_campaign.core.failpoints import failpoint
from brake_campaign.errors import BrakeCampaignError, WarehouseWriteError, WorkerMismatchError
from brake_campaign.nightly.code import code_version
from brake_campaign.nightly.task import RunReport, RunTask, error_report
from brake_campaign.pipeline.campaign import do_run
from brake_campaign.pipeline.context import CampaignContext, load_context
from brake_campaign.pipeline.outcome import RunOutcome
from brake_campaign.process.forces.fz_fb_lag import effective_load
from brake_campaign.process.forces.peak_profile import mu_profile
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.qc import QC_CODES, flag_code
from brake_campaign.warehouse.writer import WarehouseWriter


@lru_cache(maxsize=4)
def _context(campaign_dir: str, campaign_key: str) -> CampaignContext:
    # campaign_key is part of the cache key: a changed campaign is loaded afresh
    return load_context(campaign_dir)


def context_problem(campaign_dir: str, campaign_key: str) -> str:
    """Why the campaign's shared inputs (DBC, channel map, vehicle, rim response) cannot be
    loaded here, or ``""``: the driver's check before it sends the campaign's runs. The
    context stays loaded for the runs this worker then does."""
    try:
        _context(campaign_dir, campaign_key)
    except BrakeCampaignError as err:
        return str(err)
    return ""


@lru_cache(maxsize=4)
def _writer(warehouse: str) -> WarehouseWriter:
    return WarehouseWriter(warehouse)


#: The code versions of the per-run steps as this process loaded them (at import: in the
#: fork server's preload, or when a Dask worker first unpickles a task), so that a worker
#: whose loaded code is older than the files on disk is caught too.
LOADED_VERSIONS = {step: code_version(step) for step in ("ingest", "process")}


def _check_code(task: RunTask) -> None:
    for step, expected in task.code_versions:
        mine = LOADED_VERSIONS.get(step) or code_version(step)
        if mine != expected:
            raise WorkerMismatchError(
                f"worker {socket.gethostname()} runs other code for the {step} step than the "
                f"nightly that sent the run (version {mine[:12]} vs {expected[:12]}): install "
                "the same brake_campaign on every worker")


def warm_up() -> None:
    """Pay the per-run path's first-use costs now, on inputs of a few bytes: numba and its
    compiled kernels (the rim parse, the section and transfer-function filters, the tire's
    effective load, the profile of the μ-slip peak), scipy.optimize (the mu-slip fit of the
    process step), the process step's code (which ``do_run`` imports at a worker's first
    run), scipy.interpolate (the smoothing of a measured rim response; the report's
    statistics import it too) and the warehouse's table schemas. The fork server calls it
    (:mod:`brake_campaign.nightly.preload`) so that every worker starts warm: what a worker
    would load at its first run is loaded once a night, not once per worker."""
    # each alone, if at the top (bench_startup.py --lazy-imports, least of 3, load average 5):
    # start-up: +309 ms CPU if at the top
    import scipy.interpolate  # noqa: F401

    # start-up: +290 ms CPU if at the top
    import scipy.optimize  # noqa: F401

    # start-up: +509 ms CPU if at the top (scipy.optimize included)
    import brake_campaign.pipeline.process_step  # noqa: F401

    # start-up: +212 ms CPU if at the top (numba)
    from brake_campaign.ingest.rim_csv import numbers

    for table in schema.tables():
        schema.table_columns(table)

    numbers.parse_block(b"0,0;1,5\n0,0004;-2,5\n", 0,
                        {0: np.dtype(np.float64), 1: np.dtype(np.float32)}, 2)
    sos = iir.butter_sos(2, 10.0, 100.0)
    iir.sosfiltfilt(sos, np.zeros(40), padlen=9)
    iir.lfilter([0.5], [1.0, -0.5], np.zeros(4), [0.0])
    effective_load(np.zeros(4), np.ones(4), 0.002, np.ones(2), np.ones(2))
    # and for a strided load (a decimated row, as the μ-slip step's): the kernel's other type
    effective_load(np.zeros(8)[::2], np.ones(4), 0.002, np.ones(2), np.ones(2))
    mu_profile(np.ones(2), np.ones(2), np.ones(2), np.ones(2), 1.0)


def _failure_of(outcome: RunOutcome) -> tuple[str, str, str]:
    """(step, error, file) of a failed outcome, from its last failed log row."""
    for row in reversed(outcome.log):
        if row.get("status") != "ok":
            return str(row.get("step", "")), str(row.get("error") or outcome.error), \
                str(row.get("file") or "")
    return "ingest", outcome.error, ""


def qc_failure(outcome: RunOutcome) -> str:
    """The reason of a run whose QC failed: its failing flags."""
    flags = str(outcome.fields.get("qc_flags") or "").splitlines()
    failing = [f for f in flags if QC_CODES.get(flag_code(f), ("warn",))[0] == "fail"]
    return ("QC failed, the braking metrics cannot be trusted and the run is not compared: "
            + "; ".join(failing or flags))


def run_task(task: RunTask) -> RunReport:
    """Redo one run (see the module docs). Never raises."""
    t0 = time.perf_counter()
    try:
        _check_code(task)
        ctx = _context(task.campaign_dir, task.campaign_key)
        writer = _writer(task.warehouse)
    except BrakeCampaignError as err:
        return error_report(task, str(err), time.perf_counter() - t0)
    if not task.process:  # processed channels of an earlier night would be stale now
        try:
            remove_file(writer.derived_path(task.campaign_id, task.run_id))
        except WarehouseWriteError as err:
            return error_report(task, str(err), time.perf_counter() - t0)
    options = None
    if task.process_options:
        options = ProcessOptions(**task.process_options)
    try:
        outcome = do_run(ctx, task.run_id, writer, process=task.process,
                         process_options=options, low_memory=task.low_memory)
    except WarehouseWriteError as err:  # the warehouse refused a write: not the run's data
        return error_report(task, f"{err}; retried next night", time.perf_counter() - t0,
                            step="store")
    except BrakeCampaignError as err:  # bad data found outside do_run's own recording
        outcome = RunOutcome(task.run_id, "failed",
                             {"ingest_status": "failed", "ingest_error": str(err)})
        return RunReport(task.campaign_id, task.run_id, task.cache_key, "quarantined", outcome,
                         time.perf_counter() - t0, step="ingest", error=str(err))
    except Exception as err:  # the isolation boundary: recorded and reported, never hidden
        where = traceback.extract_tb(err.__traceback__)[-1]
        message = (f"{type(err).__name__}: {err} (at {os.path.basename(where.filename)}:"
                   f"{where.lineno}); a defect, not the run's data: retried next night")
        return error_report(task, message, time.perf_counter() - t0, step="process")
    failpoint(f"worker:{task.run_id}")
    seconds = time.perf_counter() - t0
    if outcome.defect:  # not the run's data (do_run recorded it): retried next night
        step, _, file = _failure_of(outcome)
        return replace(error_report(task, outcome.defect, seconds, step=step), file=file)
    if outcome.status == "ok" and outcome.fields.get("qc_status") == "fail":
        return RunReport(task.campaign_id, task.run_id, task.cache_key, "quarantined", outcome,
                         seconds, step="qc", error=qc_failure(outcome), file="")
    if outcome.status == "ok":
        return RunReport(task.campaign_id, task.run_id, task.cache_key, "ok", outcome, seconds)
    step, error, file = _failure_of(outcome)
    return RunReport(task.campaign_id, task.run_id, task.cache_key, "quarantined", outcome,
                     seconds, step=step, error=error, file=file)
