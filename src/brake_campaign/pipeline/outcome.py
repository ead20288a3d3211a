"""What one run produced: its runs-table fields, its events and its log rows.

Apart from :mod:`brake_campaign.pipeline.runs`, which reads and stores runs, so that what
receives outcomes (the nightly's driver, which rebuilds the tables from them) loads no reader
of an instrument's files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime


@dataclass
class RunOutcome:
    """What one run produced: its runs-table fields, its events, and the log rows."""

    run_id: str
    status: str  # "ok" or "failed"
    fields: dict[str, object]
    events: list[dict[str, object]] = field(default_factory=list)
    log: list[dict[str, object]] = field(default_factory=list)
    #: the message when the run failed by a defect of brake_campaign, not by its data
    defect: str = ""

    @property
    def error(self) -> str:
        """Why the run failed (ingestion's reason first), ``""`` for a run that is ok."""
        return str(self.fields.get("ingest_error") or self.fields.get("process_error") or "")


def log_row(run_id: str, step: str, status: str, seconds: float, error: str = "",
            file: str = "") -> dict[str, object]:
    """An ``ingest_log`` row: the run, when the attempt ended, its step and status, how long it
    took [s], and the error and the file where it failed."""
    return {"run_id": run_id, "time_utc": datetime.now(UTC), "step": step, "status": status,
            "duration_s": seconds, "error": error, "file": file}
