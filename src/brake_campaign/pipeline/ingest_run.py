"""One run's raw files to canonical signals on the run's 2 kHz Autobox grid.

The Autobox recording defines the grid (its raster, seconds since the MDF start). The rim is
aligned to it through the sync pulses (:func:`brake_campaign.align.sync.align_rim`), and the
pairing is checked against physics (:func:`brake_campaign.align.start_time.check_rim_start`):
a rim header start time off by whole seconds is corrected when the brake onset and the wheel
vibration agree on by how much (a warning and a QC flag say so), and fails the run when they
do not. The CAN channels, shifted by the campaign's ``can_time_offset_s``, are held onto the
grid. Nothing is written here: the caller stores the result.

Whatever goes wrong with one of the run's files is a :class:`~brake_campaign.errors.RunFailure`
naming that file: an error of the file's reader, and also any other exception raised while the
file was read or aligned, which is a defect of brake_campaign rather than of the data
(``RunFailure.defect``) but fails this run only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign.align.start_time import StartTimeCheck, check_rim_start
from brake_campaign.align.sync import RIM_SYNC_CHANNEL, ClockFit, align_rim, start_offset_s
from brake_campaign.campaign.layout import RUN_FILES
from brake_campaign.core import schema
from brake_campaign.core.hashing import sha256_file
from brake_campaign.core.recording import Recording
from brake_campaign.errors import (
    AlignmentError,
    BrakeCampaignError,
    RunFailure,
    SignalError,
    SyncPulseError,
    defect_message,
    describe,
)
from brake_campaign.ingest.can.frames import read_can_log
from brake_campaign.ingest.mdf.reader import read_autobox
from brake_campaign.ingest.rim_csv.reader import read_rim_csv
from brake_campaign.pipeline.context import CampaignContext
from brake_campaign.pipeline.ingest_vbox import read_run_vbox, vbox_only_signals
from brake_campaign.process.qc import flag

#: The run grid's sample rate [Hz] (campaign-folder spec: one 2,000 Hz raster).
GRID_RATE_HZ = 2000.0
#: Largest relative deviation of the Autobox raster from uniform before it is resampled.
RASTER_TOLERANCE = 1e-6
#: Most grid samples per Autobox sample when the raster is resampled: a recording at a
#: quarter of the grid rate at least; a longer span is a corrupt time stamp, not a raster
MAX_GRID_FACTOR = 4


@dataclass
class RunSignals:
    """A run's canonical channels on its grid, and what ingestion found out on the way."""

    run_id: str
    time_s: np.ndarray
    channels: dict[str, np.ndarray]
    fields: dict[str, object]
    warnings: list[str] = field(default_factory=list)
    qc_flags: list[str] = field(default_factory=list)  # what ingestion found for the QC
    #: the run's VBOX recording, where it has a VBOX file (its own clock: the process step puts
    #: it on the Autobox's)
    vbox: Recording | None = None


def input_hashes(ctx: CampaignContext, run_id: str) -> dict[str, str]:
    """``{autobox_sha256, rim_sha256, can_sha256, vbox_sha256}`` of the run's files that exist
    (``""`` for the others)."""
    run = ctx.layout.runs[run_id]
    out = {}
    for instrument, name in RUN_FILES.items():
        path = run.path(instrument)
        readable = path.is_file() and name not in run.missing  # missing: absent or refused
        out[f"{instrument}_sha256"] = sha256_file(path) if readable else ""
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
    span_s = float(t[-1] - t[0])
    n = int(np.floor(span_s * GRID_RATE_HZ)) + 1 if np.isfinite(span_s) else -1
    if not 0 < n <= MAX_GRID_FACTOR * t.size:  # the grid would cost more than the file holds
        raise SignalError(describe(
            f"the Autobox time base spans {span_s:.6g} s for {t.size} samples: not a "
            f"{GRID_RATE_HZ:g} Hz raster (a corrupt time stamp?)", file=rec.source_path,
            run_id=run_id, channel=longest.name,
            expected=f"at most {MAX_GRID_FACTOR * t.size / GRID_RATE_HZ:.6g} s",
            found=f"{t[0]:.6g} .. {t[-1]:.6g} s"))
    return t[0] + np.arange(n) / GRID_RATE_HZ


def _rel(ctx: CampaignContext, path: Path) -> str:
    try:
        return str(path.relative_to(ctx.campaign_dir))
    except ValueError:
        return str(path)


def run_failure(ctx: CampaignContext, err: Exception, path: Path) -> RunFailure:
    """The failure of a run at its file ``path``: the reader's error as it is, or any other
    exception as a defect (see the module docs)."""
    rel = _rel(ctx, path)
    if isinstance(err, BrakeCampaignError):
        return RunFailure(str(err), file=rel)
    return RunFailure(defect_message(err, doing=f"reading {rel}"), file=rel, defect=True)


def ingest_run(ctx: CampaignContext, run_id: str) -> RunSignals:
    """Read, align and resample one run's files. Raises :class:`RunFailure`.

    A run of a VBOX alone (no Autobox recording) is its VBOX's channels on the VBOX's samples
    (:func:`brake_campaign.pipeline.ingest_vbox.vbox_only_signals`); a VBOX beside the
    Autobox is read and handed on in ``RunSignals.vbox``.
    """
    run = ctx.layout.runs[run_id]
    if run_id in ctx.layout.problems:
        first = run.folder if run.missing else ctx.layout.runsheet_path
        raise RunFailure("; ".join(ctx.layout.problems[run_id]), file=_rel(ctx, first))
    fields: dict[str, object] = {}
    warnings: list[str] = []
    cmap = ctx.channel_map
    vbox = None
    if run.vbox_path is not None:
        try:
            vbox = read_run_vbox(ctx, run)
        except Exception as err:
            raise run_failure(ctx, err, run.vbox_path) from err
        if run.vbox_only:
            time_s, channels, fields = vbox_only_signals(ctx, run_id, vbox)
            return RunSignals(run_id=run_id, time_s=time_s, channels=channels, fields=fields,
                              warnings=list(vbox.warnings), vbox=vbox)
        warnings += vbox.warnings

    # the rim export and the CAN log are parsed first, while little else is held (the rim's
    # parse is the largest transient of a run); the failures are still reported in the order
    # Autobox, rim, CAN
    # (``except Exception``: any failure at a file fails the run at that file; run_failure)
    rim_error: Exception | None = None
    can_error: Exception | None = None
    try:
        rim = read_rim_csv(run.rim_path, cmap, run_id=run_id)
    except Exception as err:
        rim_error = err
    try:
        can = read_can_log(run.can_path, ctx.dbc, cmap,
                           time_offset_s=ctx.config.can_time_offset_s, run_id=run_id)
    except Exception as err:
        can_error = err
    try:
        autobox = read_autobox(run.autobox_path, cmap, run_id=run_id)
        grid = autobox_grid(autobox, run_id=run_id)
        channels = autobox.resample(grid)
    except Exception as err:
        raise run_failure(ctx, err, run.autobox_path) from err
    warnings += autobox.warnings
    fields["run_kind"] = "autobox"
    fields["autobox_start_utc"] = autobox.start_time_utc
    mismatch = start_mismatch(ctx, run_id, autobox.start_time_utc)
    if mismatch:
        warnings.append(mismatch)
        qc_flags_early = [flag("start_mismatch", mismatch)]
    else:
        qc_flags_early = []
    fields["duration_s"] = float(grid[-1] - grid[0])
    fields["n_samples"] = int(grid.size)

    try:
        if rim_error is not None:
            raise rim_error
        if rim.start_time_utc is None or autobox.start_time_utc is None:
            raise SignalError(describe("rim or Autobox start time missing: cannot pair the sync "
                                       "pulses", file=run.rim_path, run_id=run_id))
        offset_s = start_offset_s(rim.start_time_utc, autobox.start_time_utc)
        aligned, fit = align_rim(rim, grid, channels["sync_out_v"], rim_start_offset_s=offset_s,
                                 run_id=run_id, file=run.rim_path,
                                 autobox_file=run.autobox_path)
        check = rim_start_check(rim, fit, grid, channels)
        if check.shift_s is None:
            raise AlignmentError(describe(
                "the sync pulses pair, but the physics does not say which second is which: "
                f"the rim's StartTime_UTC may be off by whole seconds ({check.summary()})",
                file=run.rim_path, run_id=run_id,
                expected="one whole-second shift that the brake onset and the wheel "
                         "vibration both admit"))
        if check.shift_s:
            aligned, fit = align_rim(rim, grid, channels["sync_out_v"],
                                     rim_start_offset_s=offset_s - check.shift_s,
                                     run_id=run_id, file=run.rim_path)
    except SyncPulseError as err:  # a recording cut short fails at its file, not the rim's
        raise run_failure(ctx, err, run.autobox_path if err.side == "autobox"
                          else run.rim_path) from err
    except Exception as err:
        raise run_failure(ctx, err, run.rim_path) from err
    warnings += rim.warnings
    qc_flags = qc_flags_early
    if check.verdict == "corrected":
        shift = int(check.shift_s or 0)
        text = (f"the rim's StartTime_UTC is {abs(shift)} s {'late' if shift > 0 else 'early'}; "
                f"corrected by {-shift:+d} s ({check.summary()})")
        warnings.append(text)
        qc_flags.append(flag("rim_start_corrected", text))
    elif check.verdict == "unchecked":
        warnings.append("the rim's sync pairing could not be checked against physics "
                        f"({check.summary()})")
    del rim  # its channels are on the grid now
    channels.update(aligned)
    fields.update(rim_clock_offset_s=fit.offset_s, rim_clock_drift_ppm=fit.drift_ppm,
                  rim_alignment_residual_s=fit.residual_rms_s, rim_sync_edges=fit.n_edges,
                  rim_start_correction_s=float(-(check.shift_s or 0)))

    try:
        if can_error is not None:
            raise can_error
        warnings += can.warnings
        channels.update(can.resample(grid))
    except Exception as err:
        raise run_failure(ctx, err, run.can_path) from err

    registry = schema.channels()
    files = {"autobox": run.autobox_path, "rim": run.rim_path, "can": run.can_path}
    for name in list(channels):
        spec = registry[name]
        if spec.dtype.startswith("float"):  # codes and bits: their readers check the dtype
            at = files.get(spec.instrument, run.autobox_path)
            try:
                channels[name], text = outside_valid_range(channels[name], spec, file=at,
                                                           run_id=run_id)
            except SignalError as err:
                raise run_failure(ctx, err, at) from err
            if text:
                warnings.append(text)
                qc_flags.append(flag("out_of_range", text))
    for name, values in channels.items():
        if registry[name].dtype == "float32":
            channels[name] = values.astype(np.float32, copy=False)
    if vbox is not None:
        fields["vbox_start_utc"] = vbox.start_time_utc
    return RunSignals(run_id=run_id, time_s=grid, channels=channels, fields=fields,
                      warnings=warnings, qc_flags=qc_flags, vbox=vbox)


#: largest gap [s] between a run sheet's ``start_utc`` and the Autobox recording's start that is
#: not flagged: a row is noted within minutes of its run; a gap of whole hours is local time
#: written as UTC (the weather is taken at the run sheet's time)
MAX_START_GAP_S = 600.0


def start_mismatch(ctx: CampaignContext, run_id: str, recorded: datetime | None) -> str:
    """A note when the run sheet's start of ``run_id`` is more than :data:`MAX_START_GAP_S`
    from the recording's start ``recorded`` (empty otherwise, or where either is unknown)."""
    position = ctx.layout.runsheet.row_position(run_id)
    if recorded is None or position is None:
        return ""
    start = ctx.layout.runsheet.table["start_utc"].iloc[position]
    if pd.isna(start):
        return ""
    sheet = pd.Timestamp(start).tz_convert("UTC")
    gap_s = (pd.Timestamp(recorded).tz_convert("UTC") - sheet).total_seconds()
    if abs(gap_s) <= MAX_START_GAP_S:
        return ""
    return (f"the run sheet's start_utc {sheet:%Y-%m-%dT%H:%M:%SZ} is {gap_s / 3600:+.2f} h "
            f"from the Autobox recording's start {pd.Timestamp(recorded):%Y-%m-%dT%H:%M:%SZ}: "
            "local time written as UTC? The weather is taken at the run sheet's time")


#: more than this share of a channel's finite samples outside its valid range is no spike but a
#: channel in another unit (a rim in kN read as N) or a broken sensor: the run fails by channel
MAX_OUT_OF_RANGE_FRACTION = 0.5


def outside_valid_range(values: np.ndarray, spec: schema.ChannelSpec, *,
                        file: Path | None = None, run_id: str | None = None
                        ) -> tuple[np.ndarray, str]:
    """``values`` with the samples outside the channel's valid range set to NaN, and a note
    saying how many (empty where none was).

    Raises
    ------
    SignalError
        More than :data:`MAX_OUT_OF_RANGE_FRACTION` of the finite samples are outside, or an
        infinite one is: a wrong unit or a broken channel, not a spike.
    """
    lo, hi = spec.valid_range
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(values)
        outside = ~np.isnan(values) & ~((values >= lo) & (values <= hi))
    n_out, n_finite = int(outside.sum()), int(finite.sum())
    if not n_out:
        return values, ""
    worst = float(np.nanmax(np.abs(np.asarray(values, np.float64)[outside])))
    text = (f"{spec.name}: {n_out} of {values.size} samples outside its valid range "
            f"[{lo:g}, {hi:g}] {spec.unit} (largest |value| {worst:.3g})")
    if n_out > MAX_OUT_OF_RANGE_FRACTION * max(n_finite, 1):
        raise SignalError(describe(f"{text}: a channel in another unit or a broken sensor",
                                   file=file, run_id=run_id, channel=spec.name,
                                   expected=f"values in [{lo:g}, {hi:g}] {spec.unit}"))
    out = np.array(values, dtype=np.float64 if values.dtype.kind != "f" else values.dtype)
    out[outside] = np.nan
    return out, text + "; set to NaN"


def rim_start_check(rim: Recording, fit: ClockFit, grid: np.ndarray,
                    channels: dict[str, np.ndarray]) -> StartTimeCheck:
    """:func:`~brake_campaign.align.start_time.check_rim_start` of a run's rim recording (its
    own samples, on the Autobox clock by the pairing ``fit``) and Autobox channels (on
    ``grid``); a channel that is absent, or on another time base than the sync, is None."""
    t_rim = rim.channels[RIM_SYNC_CHANNEL].time_s

    def rim_values(name: str) -> np.ndarray | None:
        ch = rim.channels.get(name)
        if ch is None or ch.time_s.shape != t_rim.shape or not (
                ch.time_s is t_rim or np.array_equal(ch.time_s, t_rim)):
            return None
        return ch.values

    return check_rim_start(grid, fit.to_autobox(t_rim), p_bmc_bar=channels.get("p_bmc_bar"),
                           fx_rim_n=rim_values("fx_rim_fl_n"),
                           a_z_wheel_mps2=channels.get("a_z_wheel_fl_mps2"),
                           fz_rim_n=rim_values("fz_rim_fl_n"))
