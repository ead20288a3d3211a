"""One run's raw files to canonical signals on the run's 2 kHz Autobox grid.

The Autobox recording defines the grid (its raster, seconds since the MDF start). The rim is
aligned to it through the sync pulses (:func:`brake_campaign.align.sync.align_rim`); the CAN
channels, shifted by the campaign's ``can_time_offset_s``, are held onto it. Nothing is
written here: the caller stores the result.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brake_campaign.align.sync import align_rim, start_offset_s
from brake_campaign.campaign.layout import RUN_FILES
from brake_campaign.core import schema
from brake_campaign.core.hashing import sha256_file
from brake_campaign.core.recording import Recording
from brake_campaign.errors import BrakeCampaignError, RunFailure, SignalError, describe
from brake_campaign.ingest.can.frames import read_can_log
from brake_campaign.ingest.mdf.reader import read_mdf4
from brake_campaign.ingest.rim_csv.reader import read_rim_csv
from brake_campaign.pipeline.context import CampaignContext

#: The run grid's sample rate [Hz] (campaign-folder spec: one 2,000 Hz raster).
GRID_RATE_HZ = 2000.0
#: Largest relative deviation of the Autobox raster from uniform before it is resampled.
RASTER_TOLERANCE = 1e-6


@dataclass
class RunSignals:
    """A run's canonical channels on its grid, and what ingestion found out on the way."""

    run_id: str
    time_s: np.ndarray
    channels: dict[str, np.ndarray]
    fields: dict[str, object]
    warnings: list[str] = field(default_factory=list)


def input_hashes(ctx: CampaignContext, run_id: str) -> dict[str, str]:
    """``{autobox_sha256, rim_sha256, can_sha256}`` of the run's files that exist."""
    run = ctx.layout.runs[run_id]
    out = {}
    for instrument in RUN_FILES:
        path = run.path(instrument)
        out[f"{instrument}_sha256"] = sha256_file(path) if path.is_file() else ""
    return out


def autobox_grid(rec: Recording, *, run_id: str) -> np.ndarray:
    """The run's time grid: the Autobox raster if uniform at 2 kHz, else a uniform 2 kHz grid."""
    longest = max(rec.channels.values(), key=lambda ch: ch.time_s.size)
    t = longest.time_s.astype(np.float64, copy=False)  # shared: resample() copies nothing
    if t.size < 2:
        raise SignalError(describe("the Autobox recording holds fewer than two samples",
                                   file=rec.source_path, run_id=run_id))
    dt = np.diff(t)
    if np.all(np.abs(dt * GRID_RATE_HZ - 1.0) < RASTER_TOLERANCE * GRID_RATE_HZ):
        return t
    n = int(np.floor((t[-1] - t[0]) * GRID_RATE_HZ)) + 1
    return t[0] + np.arange(n) / GRID_RATE_HZ


def _rel(ctx: CampaignContext, path: Path) -> str:
    try:
        return str(path.relative_to(ctx.campaign_dir))
    except ValueError:
        return str(path)


def ingest_run(ctx: CampaignContext, run_id: str) -> RunSignals:
    """Read, align and resample one run's three files. Raises :class:`RunFailure`."""
    run = ctx.layout.runs[run_id]
    if run_id in ctx.layout.problems:
        first = run.folder if run.missing else ctx.layout.runsheet_path
        raise RunFailure("; ".join(ctx.layout.problems[run_id]), file=_rel(ctx, first))
    fields: dict[str, object] = {}
    warnings: list[str] = []
    cmap = ctx.channel_map

    # the rim export and the CAN log are parsed first, while little else is held (the rim's
    # parse is the largest transient of a run); the failures are still reported in the order
    # Autobox, rim, CAN
    rim_error: BrakeCampaignError | None = None
    can_error: BrakeCampaignError | None = None
    try:
        rim = read_rim_csv(run.rim_path, cmap, run_id=run_id)
    except BrakeCampaignError as err:
        rim_error = err
    try:
        can = read_can_log(run.can_path, ctx.dbc, cmap,
                           time_offset_s=ctx.config.can_time_offset_s, run_id=run_id)
    except BrakeCampaignError as err:
        can_error = err
    try:
        autobox = read_mdf4(run.autobox_path, cmap, instrument="autobox", run_id=run_id)
    except BrakeCampaignError as err:
        raise RunFailure(str(err), file=_rel(ctx, run.autobox_path)) from err
    warnings += autobox.warnings
    grid = autobox_grid(autobox, run_id=run_id)
    channels = autobox.resample(grid)
    fields["autobox_start_utc"] = autobox.start_time_utc
    fields["duration_s"] = float(grid[-1] - grid[0])
    fields["n_samples"] = int(grid.size)

    try:
        if rim_error is not None:
            raise rim_error
        if rim.start_time_utc is None or autobox.start_time_utc is None:
            raise SignalError(describe("rim or Autobox start time missing: cannot pair the sync "
                                       "pulses", file=run.rim_path, run_id=run_id))
        aligned, fit = align_rim(
            rim, grid, channels["sync_out_v"],
            rim_start_offset_s=start_offset_s(rim.start_time_utc, autobox.start_time_utc),
            run_id=run_id, file=run.rim_path)
    except BrakeCampaignError as err:
        raise RunFailure(str(err), file=_rel(ctx, run.rim_path)) from err
    warnings += rim.warnings
    del rim  # its channels are on the grid now
    channels.update(aligned)
    fields.update(rim_clock_offset_s=fit.offset_s, rim_clock_drift_ppm=fit.drift_ppm,
                  rim_alignment_residual_s=fit.residual_rms_s, rim_sync_edges=fit.n_edges)

    if can_error is not None:
        raise RunFailure(str(can_error), file=_rel(ctx, run.can_path)) from can_error
    warnings += can.warnings
    channels.update(can.resample(grid))

    registry = schema.channels()
    for name, values in channels.items():
        if registry[name].dtype.startswith("float"):
            channels[name] = values.astype(np.float32, copy=False)
    return RunSignals(run_id=run_id, time_s=grid, channels=channels, fields=fields,
                      warnings=warnings)
