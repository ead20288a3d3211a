"""A campaign's runs table from its run sheet, its weather and what each run produced.

Apart from :mod:`brake_campaign.pipeline.campaign`, which reads and processes the runs, so that
the nightly's driver, which rebuilds the tables from the runs' kept outcomes, loads no reader
of an instrument's files (nor asammdf, cantools and python-can with them).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from brake_campaign.campaign.layout import CampaignLayout
from brake_campaign.campaign.weather import run_weather
from brake_campaign.errors import WeatherCoverageWarning
from brake_campaign.pipeline.outcome import RunOutcome


def runsheet_table(layout: CampaignLayout, weather: pd.DataFrame | None) -> pd.DataFrame:
    """Run-sheet columns plus test day, run order and the weather at each run start.

    Parameters
    ----------
    layout : CampaignLayout
        The campaign (its run sheet, and its ``track_heading_deg`` for the wind).
    weather : DataFrame or None
        The campaign's weather log (:func:`brake_campaign.campaign.weather.read_weather`).
    """
    table = layout.runsheet.table.copy()
    start = pd.to_datetime(table["start_utc"], utc=True)
    table["test_day"] = start.dt.strftime("%Y-%m-%d")
    order = start.rank(method="first").sub(1)
    table["run_order"] = order.fillna(-1).astype(np.int32)
    if weather is not None and len(table):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WeatherCoverageWarning)  # becomes a per-run note
            at_start = run_weather(weather, start,
                                   track_heading_deg=layout.config.track_heading_deg)
        at_start.index = table.index
        table = pd.concat([table, at_start], axis=1)
    return table


def assemble_runs(sheet: pd.DataFrame, outcomes: list[RunOutcome]) -> pd.DataFrame:
    """One row per run: the run-sheet fields joined with what each run produced."""
    produced = pd.DataFrame([{"run_id": o.run_id, **o.fields} for o in outcomes])
    if produced.empty:
        return sheet
    # a run that failed before its row could be read keeps what the sheet says of it
    runs = sheet.merge(produced, on="run_id", how="outer", suffixes=("", "_produced"))
    order = {o.run_id: i for i, o in enumerate(outcomes)}
    runs["_order"] = runs["run_id"].map(order)
    return runs.sort_values("_order", kind="stable").drop(columns="_order").reset_index(drop=True)


def campaign_runs(sheet: pd.DataFrame, outcomes: list[RunOutcome]) -> pd.DataFrame:
    """The campaign's runs table: :func:`assemble_runs`, then what the runs know together (the
    Correvit's factor per test day, its latency; :func:`brake_campaign.process.pooling
    .pool_runs`), so that a run's row depends on its day's and its campaign's other runs."""
    # start-up: +152 ms CPU if at the top (bench_startup.py --lazy-imports)
    from brake_campaign.process.pooling import pool_runs

    return pool_runs(assemble_runs(sheet, outcomes))
