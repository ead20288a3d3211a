"""The one writer of a campaign's tables, for ``ingest``, ``process`` and the nightly alike.

A campaign's runs table, its events table, its campaign-level QC findings and its runs'
derived channels describe one processing. :func:`write_campaign_tables` replaces the runs
table and then makes the rest agree with it: a run whose row carries no processed metrics
(``process_status`` not ``"ok"``: ingested only, or its processing failed) keeps no events and
no derived channels, so that an ``ingest`` after a ``process`` leaves no events or derived
files of metrics the runs table no longer holds; the ``campaign_qc`` table holds the findings
the pooling left in the runs table (:mod:`brake_campaign.process.campaign_qc`), one row per
finding, and none where the runs table has none (an ``ingest`` leaves no findings of an
earlier processing). Then the log rows are appended and the campaign's origin recorded
(:mod:`~brake_campaign.warehouse.origin`). Every file is replaced atomically.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import pandas as pd

from brake_campaign.campaign.layout import CampaignLayout
from brake_campaign.core.atomic import remove_file
from brake_campaign.core.failpoints import failpoint
from brake_campaign.process.campaign_qc import findings_frame, findings_of
from brake_campaign.warehouse.layout import is_safe_id, partition_dir
from brake_campaign.warehouse.origin import write_origin
from brake_campaign.warehouse.writer import WarehouseWriter


def processed_runs(runs: pd.DataFrame) -> set[str]:
    """The run ids whose row holds processed metrics (``process_status == "ok"``)."""
    if "process_status" not in runs.columns or "run_id" not in runs.columns:
        return set()
    return {str(r) for r in runs.loc[runs["process_status"] == "ok", "run_id"]}


def write_campaign_tables(writer: WarehouseWriter, layout: CampaignLayout, runs: pd.DataFrame,
                          events: Iterable[Mapping[str, object]], *,
                          log_rows: Iterable[Mapping[str, object]] = ()) -> Path:
    """Write a campaign's runs, events and campaign_qc tables, drop what the runs table no
    longer holds.

    Parameters
    ----------
    writer : WarehouseWriter
        The warehouse.
    layout : CampaignLayout
        The campaign folder the tables come from (its id names the partitions; its folder is
        recorded as the id's origin).
    runs : pandas.DataFrame
        The runs table, one row per run (``run_id``, ``process_status``, the metrics ...,
        and the pooling's findings in ``campaign_qc``, written to the ``campaign_qc`` table).
    events : iterable of mapping
        Event rows (``run_id``, ``kind``, ``time_s`` [s], ``value``); those of runs that are
        not processed are not written.
    log_rows : iterable of mapping, optional
        ``ingest_log`` rows to append.

    Returns
    -------
    Path
        The runs table's file.
    """
    cid = layout.config.campaign_id
    path = writer.write_table("runs", cid, runs)
    failpoint("campaign-tables")
    processed = processed_runs(runs)
    kept = pd.DataFrame([e for e in events if str(e.get("run_id")) in processed])
    if kept.empty:
        remove_file(partition_dir(writer.root, "events", cid) / "part-0.parquet")
    else:
        writer.write_table("events", cid, kept)
    findings = findings_frame(findings_of(runs))
    if findings.empty:
        remove_file(partition_dir(writer.root, "campaign_qc", cid) / "part-0.parquet")
    else:
        writer.write_table("campaign_qc", cid, findings)
    for run_id in runs["run_id"] if "run_id" in runs.columns else ():
        if isinstance(run_id, str) and run_id not in processed and is_safe_id(run_id):
            remove_file(writer.derived_path(cid, run_id))
    writer.append_log(cid, log_rows)
    write_origin(writer.root, layout)
    return path
