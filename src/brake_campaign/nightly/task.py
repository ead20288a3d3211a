"""What the nightly's driver sends a worker and gets back, without the per-run code.

:class:`RunTask` goes to a worker, :class:`RunReport` comes back (holding the run's
:class:`~brake_campaign.pipeline.outcome.RunOutcome`); :mod:`brake_campaign.nightly.remote` has
the functions the driver hands the executor. So the driver, which only plans, records and
writes the tables, loads none of the ingest and process code, nor asammdf, cantools and
python-can (0.42 s of CPU a night, ``benchmarks/bench_nightly.py``).
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass, field
from typing import Any

from brake_campaign.pipeline.outcome import RunOutcome


@dataclass(frozen=True)
class RunTask:
    """One run to redo. Paths must be valid on the worker (a shared folder)."""

    campaign_dir: str
    campaign_id: str
    run_id: str
    warehouse: str
    cache_key: str
    campaign_key: str
    process: bool
    process_options: dict[str, Any] | None = None
    code_versions: tuple[tuple[str, str], ...] = ()
    low_memory: bool = False


@dataclass
class RunReport:
    """What became of one run."""

    campaign_id: str
    run_id: str
    cache_key: str
    status: str  # ok, quarantined, error
    outcome: RunOutcome
    duration_s: float
    step: str = ""
    error: str = ""
    file: str = ""
    worker: str = field(default_factory=lambda: f"{socket.gethostname()}:{os.getpid()}")



def error_report(task: RunTask, message: str, duration_s: float, step: str = "worker"
                 ) -> RunReport:
    """The report of a run that failed outside its data (the run is retried next night)."""
    outcome = RunOutcome(task.run_id, "failed",
                         {"ingest_status": "failed", "ingest_error": message})
    return RunReport(task.campaign_id, task.run_id, task.cache_key, "error", outcome,
                     duration_s, step=step, error=message)
