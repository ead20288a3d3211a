"""The processing step of a run: signals on the grid to metrics, QC flags, events, derived
channels (:func:`brake_campaign.process.process_run`), stored beside the signals."""

from __future__ import annotations

import time
import warnings as _warnings
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import pandas as pd

from brake_campaign.campaign.config import NumericWindow
from brake_campaign.campaign.weather import WEATHER_COLUMNS, weather_at
from brake_campaign.errors import BrakeCampaignError, WeatherCoverageWarning
from brake_campaign.pipeline.context import CampaignContext
from brake_campaign.pipeline.ingest_run import RunSignals
from brake_campaign.pipeline.ingest_vbox import VBOX_ONLY
from brake_campaign.process import qc
from brake_campaign.process.columns import PASSTHROUGH_COLUMNS
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.run import process_run
from brake_campaign.process.speed.vbox_run import process_vbox_run
from brake_campaign.warehouse.writer import WarehouseWriter

if TYPE_CHECKING:
    from brake_campaign.pipeline.campaign import RunOutcome


def held_constant_windows(ctx: CampaignContext) -> dict[str, Any]:
    """``campaign.toml`` windows as ``[lo, hi]`` or lists of allowed values."""
    out: dict[str, Any] = {}
    for key, window in ctx.config.held_constant.items():
        out[key] = [window.lo, window.hi] if isinstance(window, NumericWindow) \
            else list(window.values)
    return out


def runsheet_row(ctx: CampaignContext, run_id: str) -> dict[str, Any]:
    """The run's (first) run-sheet row, None for its missing values; ``{"run_id": run_id}``
    for a run the sheet has no row of."""
    sheet = ctx.layout.runsheet
    position = sheet.row_position(run_id)
    if position is None:
        return {"run_id": run_id}
    return {k: (None if pd.isna(v) else v) for k, v in sheet.table.iloc[position].items()}


def weather_at_start(ctx: CampaignContext, row: dict[str, Any]) -> dict[str, Any] | None:
    """The weather log's values at the run start, or None without a log or a start time.

    The log is interpolated at every start of the run sheet at once, the first time a run of
    the campaign asks (the same values as one start at a time: each is interpolated on its
    own), and kept with the campaign's context.
    """
    start = row.get("start_utc")
    if ctx.weather is None or start is None:
        return None
    at = pd.Timestamp(start)
    starts = ctx.weather_at_starts
    if starts is None:
        table = ctx.layout.runsheet.table
        times = pd.DatetimeIndex(table["start_utc"].dropna().unique())
        starts = ctx.weather_at_starts = _weather_at(ctx.weather, times)
    if at not in starts:  # a row from elsewhere than the sheet
        return _weather_at(ctx.weather, pd.DatetimeIndex([at]))[at]
    return dict(starts[at])


def _weather_at(weather: pd.DataFrame, times: pd.DatetimeIndex
                ) -> dict[pd.Timestamp, dict[str, float]]:
    """The weather columns at each of ``times``."""
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore", WeatherCoverageWarning)  # NaN values say it
        values = weather_at(weather, times)
    columns = [c for c in values.columns if c in WEATHER_COLUMNS]
    return {at: {c: float(values[c].iloc[i]) for c in columns} for i, at in enumerate(times)}


def _units(derived: pd.DataFrame) -> dict[str, str]:
    """Units of derived channels from their names' suffixes (the project's naming rule)."""
    suffixes = {"_mps2": "m/s^2", "_mps": "m/s", "_m": "m", "_s": "s", "_n": "N", "_bar": "bar",
                "_nm": "N m", "_hz": "Hz", "_degc": "degC", "_barps": "bar/s"}
    out = {}
    for name in derived.columns:
        for suffix, unit in suffixes.items():
            if name.endswith(suffix):
                out[name] = unit
                break
        else:
            out[name] = "1"
    return out


def process_signals(ctx: CampaignContext, run_id: str, sig: RunSignals,
                    writer: WarehouseWriter, outcome: RunOutcome, *,
                    options: ProcessOptions | None = None) -> None:
    """Process an ingested run; put metrics into ``outcome``, store its derived channels.

    ``options`` (from the pipeline config) tune the processing; None keeps its defaults.
    """
    t0 = time.perf_counter()
    frame = pd.DataFrame({"time_s": sig.time_s, **sig.channels})
    row = runsheet_row(ctx, run_id)
    if sig.fields.get("run_kind") == VBOX_ONLY:
        _process_vbox_only(ctx, run_id, sig, frame, row, outcome, t0)
        return
    try:
        result = process_run(
            frame, reflector_gap_m=ctx.config.reflector_gap_m,
            nominal_speed_mps=ctx.config.nominal_speed_mps, runsheet_row=row,
            weather=weather_at_start(ctx, row), held_constant=held_constant_windows(ctx),
            track_heading_deg=ctx.config.track_heading_deg, rim_frf=ctx.rim_frf,
            options=options, vehicle=ctx.vehicle)
    except BrakeCampaignError as err:
        outcome.status = "failed"
        outcome.fields.update(process_status="failed", process_error=str(err))
        outcome.log.append(_log(run_id, "failed", time.perf_counter() - t0, str(err)))
        return
    # the run-sheet and weather columns the processing passes through are in the table already
    outcome.fields.update({k: v for k, v in result.metrics.items()
                           if k not in PASSTHROUGH_COLUMNS})
    if sig.qc_flags:  # what ingestion found (a corrected rim start time) joins the QC
        flags = [*sig.qc_flags, *result.qc_flags]
        outcome.fields.update(qc_flags="\n".join(flags), qc_status=qc.qc_status(flags))
    outcome.fields.update(process_status="ok", process_error="", distance_source="correvit")
    if sig.vbox is not None:
        _compare_with_vbox(ctx, sig, result, outcome)
    derived = result.derived
    if len(derived) and "time_s" in derived.columns:
        writer.write_derived(ctx.campaign_id, run_id, derived, _units(derived))
    outcome.events = [{"run_id": run_id, **e} for e in result.events]
    outcome.log.append(_log(run_id, "ok", time.perf_counter() - t0))


def _compare_with_vbox(ctx: CampaignContext, sig: RunSignals, result: Any,
                       outcome: RunOutcome) -> None:
    """A VBOX beside the Autobox (:func:`brake_campaign.process.speed.vbox_compare
    .compare_with_vbox`): its columns into ``outcome``, its flags into the QC."""
    # start-up: +11 ms CPU if at the top (bench_startup.py --lazy-imports)
    from brake_campaign.process.speed.vbox_compare import compare_with_vbox

    assert sig.vbox is not None
    derived = result.derived
    start = sig.fields.get("autobox_start_utc")
    columns, flags = compare_with_vbox(
        sig.vbox, start if isinstance(start, datetime) else None, time_s=sig.time_s,
        metrics=result.metrics, raw_correvit_mps=sig.channels.get("speed_correvit_mps"),
        correvit_valid=sig.channels.get("correvit_valid"),
        calibrated_speed_mps=derived["speed_calibrated_mps"].to_numpy()
        if "speed_calibrated_mps" in derived else None,
        height_change_m=derived["correvit_height_change_m"].to_numpy()
        if "correvit_height_change_m" in derived else None,
        nominal_speed_mps=ctx.config.nominal_speed_mps)
    outcome.fields.update(columns)
    if flags:
        previous = str(outcome.fields.get("qc_flags") or "")
        merged = [f for f in previous.split("\n") if f] + flags
        outcome.fields.update(qc_flags="\n".join(merged), qc_status=qc.qc_status(merged))


def _process_vbox_only(ctx: CampaignContext, run_id: str, sig: RunSignals, frame: pd.DataFrame,
                       row: dict[str, Any], outcome: RunOutcome, t0: float) -> None:
    """A run of a VBOX alone (:func:`brake_campaign.process.speed.vbox_run.process_vbox_run`):
    its row, flags and events into ``outcome``; it has no derived channels."""
    value = sig.fields.get("vbox_time_resolution_s")
    resolution = float(value) if isinstance(value, int | float) else 0.0
    metrics, _, events = process_vbox_run(
        frame, nominal_speed_mps=ctx.config.nominal_speed_mps, runsheet_row=row,
        time_resolution_s=resolution if resolution == resolution else 0.0)
    outcome.fields.update({k: v for k, v in metrics.items() if k not in PASSTHROUGH_COLUMNS})
    outcome.fields.update(process_status="ok", process_error="")
    outcome.events = [{"run_id": run_id, **e} for e in events]
    outcome.log.append(_log(run_id, "ok", time.perf_counter() - t0))


def _log(run_id: str, status: str, seconds: float, error: str = "") -> dict[str, object]:
    return {"run_id": run_id, "time_utc": datetime.now(UTC), "step": "process",
            "status": status, "duration_s": seconds, "error": error, "file": ""}
