"""The one writer of a campaign's tables (brake_campaign.warehouse.campaign_tables): the runs
table, events and derived channels only for the runs it holds as processed, and the
campaign-level QC findings the runs table carries."""

from __future__ import annotations

from pathlib import Path

import pytest

from brake_campaign.campaign.layout import discover_campaign
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.process import ProcessOptions
from brake_campaign.process.campaign_qc import findings_of
from brake_campaign.report.build import build_campaign_report
from brake_campaign.synthetic.example_campaign import write_example_campaign
from brake_campaign.warehouse.campaign_tables import write_campaign_tables
from brake_campaign.warehouse.reader import open_warehouse
from brake_campaign.warehouse.writer import WarehouseWriter


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    folder, _ = write_example_campaign(tmp_path_factory.mktemp("drops"), n_runs=4,
                                       duration_s=8.0)
    return folder


def _files(root: Path, table: str) -> list[Path]:
    return sorted((root / table).rglob("*.parquet"))


def test_ingest_after_process_keeps_no_events_or_derived_channels(example, tmp_path):
    root = tmp_path / "warehouse"
    run_campaign(example, root)
    wh = open_warehouse(root)
    assert len(wh.events) > 0 and len(_files(root, "derived")) == 4  # what processing left

    run_campaign(example, root, process=False)  # clears every run's metrics
    runs = wh.runs
    assert runs["process_status"].isna().all() and runs["braking_distance_m"].isna().all()
    assert len(wh.events) == 0
    assert _files(root, "events") == [] and _files(root, "derived") == []
    assert len(_files(root, "signals")) == 4


def test_only_the_processed_runs_keep_events_and_derived_channels(example, tmp_path):
    root = tmp_path / "warehouse"
    run_campaign(example, root)
    wh = open_warehouse(root)
    runs, events = wh.runs.drop(columns="campaign_id"), wh.events.drop(columns="campaign_id")
    cleared = runs["run_id"].iloc[1]
    runs.loc[runs["run_id"] == cleared, "process_status"] = "failed"

    write_campaign_tables(WarehouseWriter(root), discover_campaign(example), runs,
                          events.to_dict("records"))

    kept = wh.events
    assert cleared not in set(kept["run_id"]) and len(kept) == (events["run_id"] != cleared).sum()
    derived = {p.parent.name for p in _files(root, "derived")}
    assert derived == {f"run_id={r}" for r in runs["run_id"] if r != cleared}


def test_the_campaign_qc_findings_are_written_and_read_back_into_the_report(tmp_path):
    """The pooling's findings become the campaign_qc table, one row per finding, which the
    report shows once on its first screen; an ingest after the processing leaves none."""
    # three runs a strategy: two leave Levene's test of the report without a spread
    example, _ = write_example_campaign(tmp_path / "campaign", n_runs=6, duration_s=8.0)
    root = tmp_path / "warehouse"
    # with the height correction off and no data sheet, the sensitivity has no bound
    run_campaign(example, root, process_options=ProcessOptions(
        correvit_height_correction=False))
    wh = open_warehouse(root)
    table = wh.campaign_qc
    expected = findings_of(wh.runs)
    assert [f.code for f in expected] == ["height_unbounded"]
    assert table["code"].astype(str).tolist() == ["height_unbounded"]
    assert table["campaign_id"].tolist() == [discover_campaign(example).config.campaign_id]
    assert table["finding"].iloc[0].startswith(expected[0].seen)
    assert wh.describe("campaign_qc")["column"].tolist() == ["code", "severity", "finding"]

    cid = table["campaign_id"].iloc[0]
    html = build_campaign_report(root, cid, tmp_path / "r.html", n_resamples=49).path.read_text(
        encoding="utf-8")
    first = html[html.index('id="sec-overview"'):html.index('id="sec-results"')]
    seen = expected[0].seen.split("'s ", 1)[1]  # past the apostrophe the page escapes
    assert first.count("Campaign QC WARN: ") == 1 and first.count(seen) == 1

    run_campaign(example, root, process=False)
    assert wh.campaign_qc.empty and _files(root, "campaign_qc") == []
