"""The warehouse's folders: a table's Hive partition below the root, the ids checked.

Layout below the warehouse root (see ``data_schema/tables.toml``)::

    signals/campaign_id=<id>/run_id=<id>/part-0.parquet    a run's channels on its 2 kHz grid
    derived/campaign_id=<id>/run_id=<id>/part-0.parquet    processed channels on the same grid
    runs/campaign_id=<id>/part-0.parquet                   one row per run
    events/campaign_id=<id>/part-0.parquet                 one row per detected event
    ingest_log/campaign_id=<id>/part-<stamp>.parquet        one row per run and attempt
    campaign_qc/campaign_id=<id>/part-0.parquet             one row per campaign-level QC finding
"""

from __future__ import annotations

import re
from os import PathLike
from pathlib import Path

from brake_campaign.errors import WarehouseError, describe, quote

_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
TABLES = ("signals", "derived", "runs", "events", "ingest_log", "campaign_qc")


def is_safe_id(value: object) -> bool:
    """Whether ``value`` is a safe campaign or run id (see :func:`check_id`)."""
    return isinstance(value, str) and bool(_ID_RE.match(value)) and ".." not in value


def check_id(value: str, what: str) -> str:
    """Return ``value`` if it is a safe campaign or run id, else raise naming it.

    Parameters
    ----------
    value : str
        The id: ``[A-Za-z0-9][A-Za-z0-9_.-]{0,63}`` without ``..`` (it becomes a folder name).
    what : str
        What the id is (``"run id"``, ``"campaign id"``), for the message.

    Returns
    -------
    str
        ``value`` unchanged.

    Raises
    ------
    WarehouseError
        ``value`` is not a string or not a safe id.
    """
    if not is_safe_id(value):
        raise WarehouseError(
            describe(f"{what} {quote(value)} is not a valid id",
                     expected="[A-Za-z0-9][A-Za-z0-9_.-]{0,63} without '..'")
        )
    return value


def partition_dir(root: str | PathLike[str], table: str, campaign_id: str,
                  run_id: str | None = None) -> Path:
    """A table's Hive partition folder below the warehouse ``root``:
    ``<table>/campaign_id=<id>`` (and ``/run_id=<id>`` for a per-run table), the ids checked
    (:func:`check_id`)."""
    path = Path(root) / table / f"campaign_id={check_id(campaign_id, 'campaign id')}"
    return path if run_id is None else path / f"run_id={check_id(run_id, 'run id')}"
