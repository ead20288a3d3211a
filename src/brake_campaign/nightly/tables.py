"""A campaign's runs and events tables, rebuilt from the per-run states.

The runs table is the run sheet joined with every run's outcome, in the campaign's run order
(and what the runs know together: the Correvit's factor per test day and its latency,
:mod:`brake_campaign.process.pooling`),
whether the outcome was computed tonight or on an earlier night (it is kept, exactly, in the
nightly state): so the table is the same whatever order, or on how many nights, the runs were
done. That is what makes a nightly killed half-way and run again equal an uninterrupted one.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from brake_campaign.campaign.layout import CampaignLayout
from brake_campaign.campaign.weather import read_weather
from brake_campaign.errors import InputFileError
from brake_campaign.nightly.codec import dumps_record, dumps_records, loads_record, loads_records
from brake_campaign.nightly.state import RunState
from brake_campaign.nightly.task import RunReport
from brake_campaign.pipeline.outcome import RunOutcome
from brake_campaign.pipeline.runs_table import campaign_runs, runsheet_table
from brake_campaign.warehouse.campaign_tables import write_campaign_tables
from brake_campaign.warehouse.writer import WarehouseWriter


def state_of(report: RunReport, *, cache_key: str, nightly_id: str) -> RunState:
    """The state row that remembers a run's report."""
    return RunState(run_id=report.run_id, cache_key=cache_key, status=report.status,
                    step=report.step, error=report.error, file=report.file,
                    fields_json=dumps_record(report.outcome.fields),
                    events_json=dumps_records(report.outcome.events),
                    nightly_id=nightly_id, duration_s=float(report.duration_s),
                    worker=report.worker)


def outcome_of(state: RunState) -> RunOutcome:
    """The run's outcome, as it was when it was computed."""
    return RunOutcome(state.run_id, "ok" if state.status == "ok" else "failed",
                      loads_record(state.fields_json), loads_records(state.events_json or "[]"))


def campaign_weather(layout: CampaignLayout) -> pd.DataFrame | None:
    """The campaign's weather log, None where it has none or it cannot be read (the runs
    then have no weather values, as when they were processed:
    :func:`brake_campaign.pipeline.context.load_context`)."""
    if layout.weather_path is None:
        return None
    try:
        return read_weather(layout.weather_path)
    except InputFileError:
        return None


def write_tables(writer: WarehouseWriter, layout: CampaignLayout, outcomes: list[RunOutcome]
                 ) -> Path:
    """Write the campaign's runs and events tables (:func:`~brake_campaign.warehouse
    .campaign_tables.write_campaign_tables`, as ``ingest`` and ``process`` do)."""
    runs = campaign_runs(runsheet_table(layout, campaign_weather(layout)), outcomes)
    return write_campaign_tables(writer, layout, runs, [e for o in outcomes for e in o.events])
