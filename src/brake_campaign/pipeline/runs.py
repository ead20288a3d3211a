"""The ingest of one run: its files read, aligned and stored, as the pipeline and the nightly do.

:func:`start_ingest` reads a run (:func:`~brake_campaign.pipeline.ingest_run.ingest_run`) and
hands the store of its signals to a helper thread; :func:`finish_run` waits for the store
and gives the run's :class:`RunOutcome`. A thread beside the run loop takes the work that
releases the GIL: it hashes a run's files while the run is parsed, and stores a run's signals
(Parquet encoding, zstd, fsync) while the run is processed or the next run is read. One
thread, so that the parse keeps a core of its own on a two-core machine. A run counts as done
only once its files are on disk, and a store that fails fails its run. ``low_memory=True``
(:func:`helper_thread`) does the same work one thing after the other in the calling thread.

What a run produced (:class:`~brake_campaign.pipeline.outcome.RunOutcome`, here for its users)
lives in a module of its own, which the nightly's driver reads without this one's readers.

Nothing here processes a run (:mod:`brake_campaign.pipeline.process_step` does), so the
ingest step's code version (:mod:`brake_campaign.nightly.code`) does not change with the
science of :mod:`brake_campaign.process`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from brake_campaign.errors import RunFailure, WarehouseWriteError, defect_message
from brake_campaign.pipeline.context import CampaignContext
from brake_campaign.pipeline.ingest_run import RunSignals, ingest_run, input_hashes
from brake_campaign.pipeline.outcome import RunOutcome, log_row
from brake_campaign.warehouse.writer import WarehouseWriter

__all__ = ["RunInFlight", "RunOutcome", "finish_run", "helper_thread", "log_row", "start_ingest"]


class _Inline(Executor):
    """An executor that does what it is given at once, in the calling thread."""

    def submit(self, fn: Callable[..., object], /, *args: object, **kwargs: object
               ) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as err:  # handed on as a thread's would be, by Future.result()
            future.set_exception(err)
        return future


@contextmanager
def helper_thread(low_memory: bool = False) -> Iterator[Executor]:
    """The background thread for :func:`start_run` (see the module docs), or, with
    ``low_memory``, none: the work is done at once. Leaving the block waits for its work."""
    if low_memory:
        yield _Inline()
        return
    with ThreadPoolExecutor(1, thread_name_prefix="brake-campaign-store") as helper:
        yield helper


@dataclass
class RunInFlight:
    """A run whose signals may still be being stored (:func:`start_run`, :func:`finish_run`)."""

    campaign_id: str
    outcome: RunOutcome
    hashes: Future | None
    stored: Future | None
    started: float


def start_ingest(ctx: CampaignContext, run_id: str, writer: WarehouseWriter, helper: Executor
                 ) -> tuple[RunInFlight, RunSignals | None]:
    """Ingest one run and hand the store of its signals to ``helper``; :func:`finish_run`
    waits for it and gives the outcome; the run's signals come back beside it for the process
    step (None for a run that could not be ingested, which keeps no signals or derived
    channels and comes back failed with the reason). Never raises for bad data."""
    cid = ctx.campaign_id
    hashes = helper.submit(input_hashes, ctx, run_id) if run_id in ctx.layout.runs else None
    t0 = time.perf_counter()
    fields: dict[str, object] = {}
    try:
        sig = ingest_run(ctx, run_id)
    except Exception as err:  # a RunFailure, or a defect outside any file: the run fails
        failure = err if isinstance(err, RunFailure) else RunFailure(
            defect_message(err, doing="ingesting the run"), defect=True)
        writer.remove_run_data(cid, run_id)
        fields.update(ingest_status="failed", ingest_error=str(failure), ingest_warnings="")
        outcome = RunOutcome(run_id, "failed", fields,
                             log=[log_row(run_id, "ingest", "failed", time.perf_counter() - t0,
                                           str(failure), failure.file)],
                             defect=str(failure) if failure.defect else "")
        return RunInFlight(cid, outcome, hashes, None, t0), None
    stored = helper.submit(_store_signals, writer, cid, run_id, sig.time_s, sig.channels)
    fields.update(sig.fields)
    fields.update(ingest_status="ok", ingest_error="", ingest_warnings="\n".join(sig.warnings))
    outcome = RunOutcome(run_id, "ok", fields, log=[])
    return RunInFlight(cid, outcome, hashes, stored, t0), sig


def _store_signals(writer: WarehouseWriter, campaign_id: str, run_id: str, time_s: np.ndarray,
                   channels: dict[str, np.ndarray]) -> float:
    """Write a run's signals table; returns when it was on disk (``perf_counter``)."""
    writer.write_signals(campaign_id, run_id, time_s, channels)
    return time.perf_counter()


def finish_run(run: RunInFlight, writer: WarehouseWriter) -> RunOutcome:
    """Wait for a run's hashes and signals store; a store that failed fails the run."""
    outcome = run.outcome
    hashes = run.hashes.result() if run.hashes is not None else {}
    outcome.fields = {**hashes, **outcome.fields}
    if run.stored is None:
        return outcome
    try:
        done = run.stored.result()
    except BaseException:
        failure = run.stored.exception() if run.stored.done() else None
        if failure is not None and not isinstance(failure, WarehouseWriteError):
            # the store failed: raised as a write in the loop would be, and none of the run's
            # data is kept (an interrupted wait leaves the store to finish and keeps it; a
            # warehouse that refuses writes stops the command, and what the tables written
            # before describe stays)
            writer.remove_run_data(run.campaign_id, outcome.run_id)
        raise
    outcome.log.insert(0, log_row(outcome.run_id, "ingest", "ok", done - run.started))
    return outcome
