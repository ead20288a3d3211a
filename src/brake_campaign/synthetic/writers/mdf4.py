"""Write MDF 4.10 files as the dSPACE Autobox does, for the simulator and for tests.

:func:`write_mdf4` writes named raw channels on one raster (one channel group), or on
several rasters (``groups``), optionally with value-to-text conversions, so that tests can
make any file the reader must handle. :func:`write_autobox_mdf4` writes canonical channels
under the raw names and raw units of a channel map: the simulator's ``autobox.mf4``.
Arrays are written in the dtype they come in (``write_autobox_mdf4`` casts to the registry
dtype: float32, bits as uint8). Timestamps are written as given, even when they do not
increase, so that tests can make faulty files.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import UTC, datetime, timedelta
from os import PathLike
from pathlib import Path

import numpy as np
import numpy.typing as npt
from asammdf import MDF, Signal
from asammdf.blocks.v4_blocks import FileHistory

from brake_campaign import __version__
from brake_campaign.core import schema
from brake_campaign.core.atomic import atomic_path
from brake_campaign.core.channel_map import ChannelMap
from brake_campaign.errors import ConfigError, SignalError, describe
from brake_campaign.ingest.mdf.reader import to_registry_dtype

MDF_VERSION = "4.10"

_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
_MICROSECOND = timedelta(microseconds=1)

Group = tuple[npt.ArrayLike, Mapping[str, npt.ArrayLike]]


def write_mdf4(
    path: str | PathLike[str],
    time_s: npt.ArrayLike,
    signals: Mapping[str, npt.ArrayLike],
    units: Mapping[str, str],
    *,
    start_time_utc: datetime,
    comments: Mapping[str, str] | None = None,
    groups: Sequence[Group] | None = None,
    value_tables: Mapping[str, Mapping[int, str]] | None = None,
) -> Path:
    """Write an MDF 4.10 file atomically.

    Parameters
    ----------
    path : path-like
        Target file; replaced atomically if it exists.
    time_s : array_like
        Master of the first channel group [s since ``start_time_utc``].
    signals : mapping of str to array_like
        Raw channel name -> samples on ``time_s`` (written in their dtype).
    units : mapping of str to str
        Raw channel name -> unit string written to the file (a channel not listed gets
        none).
    start_time_utc : datetime
        Recording start, timezone-aware.
    comments : mapping of str to str, optional
        Raw channel name -> channel comment.
    groups : sequence of (time_s, signals), optional
        Further channel groups, each with its own master [s] (other rasters).
    value_tables : mapping of str to mapping of int to str, optional
        Raw channel name -> code -> text: a value-to-text conversion on that channel.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if start_time_utc.tzinfo is None or start_time_utc.utcoffset() is None:
        raise ValueError(f"{path}: start_time_utc must be timezone-aware, got {start_time_utc}")
    comments = comments or {}
    value_tables = value_tables or {}
    all_groups: list[Group] = [(time_s, signals), *(groups or [])]

    mdf = MDF(version=MDF_VERSION)
    try:
        start = start_time_utc.astimezone(UTC)
        mdf.header.start_time = start
        # asammdf goes through float seconds; set the exact integer nanoseconds
        mdf.header.abs_time = (start - _EPOCH) // _MICROSECOND * 1000
        mdf.file_history[:] = [_history_block(mdf.header.abs_time)]
        for number, (group_time, group_signals) in enumerate(all_groups):
            t = np.asarray(group_time, dtype=np.float64)
            entries = [
                _signal(path, name, np.asarray(values), t, units, comments, value_tables)
                for name, values in group_signals.items()
            ]
            if not entries:
                raise ValueError(f"{path}: channel group {number} has no channels")
            raster = f"{np.median(np.diff(t)) * 1e3:g} ms raster" if t.size > 1 else "raster"
            mdf.append(entries, comment=raster, common_timebase=True)
        return _save_atomically(mdf, path)
    finally:
        mdf.close()


def write_autobox_mdf4(
    path: str | PathLike[str],
    time_s: npt.ArrayLike,
    canonical_signals: Mapping[str, npt.ArrayLike],
    channel_map: ChannelMap,
    *,
    start_time_utc: datetime,
) -> Path:
    """Write canonical Autobox channels as ``autobox.mf4``: raw names, raw units, one raster.

    Parameters
    ----------
    path : path-like
        Target file (``runs/<run_id>/autobox.mf4``); replaced atomically.
    time_s : array_like
        Sample times of the single raster [s since ``start_time_utc``] (2 kHz in the spec).
    canonical_signals : mapping of str to array_like
        Canonical name -> values in the canonical unit (``speed_correvit_mps`` [m/s] ...).
    channel_map : ChannelMap
        Its ``autobox`` table gives each channel's raw name and raw unit.
    start_time_utc : datetime
        Recording start, timezone-aware.

    Returns
    -------
    Path
        The file written.
    """
    by_canonical = channel_map.by_canonical("autobox")
    registry = schema.channels()
    raw_signals: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    comments: dict[str, str] = {}
    for name, values in canonical_signals.items():
        if name not in by_canonical:
            raise ConfigError(
                f"channel map {channel_map.name!r} [autobox] has no raw name for {name!r}; "
                f"it maps {', '.join(sorted(by_canonical)) or 'nothing'}"
            )
        mapping = by_canonical[name]
        spec = registry[name]
        raw = mapping.conversion.scaled_to_raw(np.asarray(values))
        raw_signals[mapping.raw_name] = to_registry_dtype(raw, spec.dtype, file=path,
                                                          channel=name)
        units[mapping.raw_name] = mapping.raw_unit
        comments[mapping.raw_name] = spec.description
    return write_mdf4(path, time_s, raw_signals, units, start_time_utc=start_time_utc,
                      comments=comments)


def _signal(path: Path, name: str, values: np.ndarray, time_s: np.ndarray,
            units: Mapping[str, str], comments: Mapping[str, str],
            value_tables: Mapping[str, Mapping[int, str]]) -> Signal:
    if values.shape != time_s.shape:
        raise SignalError(describe("samples and timestamps differ in length", file=path,
                                   channel=name, expected=f"{time_s.shape[0]} samples",
                                   found=str(values.shape)))
    conversion: dict[str, object] | None = None
    if name in value_tables:
        conversion = {"default": b""}
        for i, (code, text) in enumerate(value_tables[name].items()):
            conversion[f"val_{i}"] = code
            conversion[f"text_{i}"] = text.encode("utf-8")
    return Signal(samples=values, timestamps=time_s, name=name, unit=units.get(name, ""),
                  comment=comments.get(name, ""), conversion=conversion)


def _history_block(abs_time_ns: int) -> FileHistory:
    """The MDF file-history entry of a file written here, at the recording start [ns, UTC]."""
    fh = FileHistory()
    fh.time_stamp = datetime.fromtimestamp(abs_time_ns // 10**9, UTC)  # the constructor's
    fh.abs_time = abs_time_ns  # wall-clock stamp replaced, then the exact nanoseconds set
    fh.comment = ("<FHcomment><TX>written by brake_campaign</TX><tool_id>brake_campaign"
                  "</tool_id><tool_vendor>brake_campaign</tool_vendor>"
                  f"<tool_version>{__version__}</tool_version></FHcomment>")
    return fh


def _save_atomically(mdf: MDF, path: Path) -> Path:
    """Save to a temporary file beside ``path``, then rename it over ``path``."""
    # asammdf forces an .mf4 suffix and renames on collision: give it a fresh .mf4 name
    with atomic_path(path, suffix=".tmp.mf4") as tmp:
        # our own history block, stamped with the recording start: asammdf's would carry the
        # wall clock and make two writes of the same data differ
        written = Path(mdf.save(tmp, overwrite=True, compression=0, add_history_block=False))
        if written != tmp:
            raise OSError(f"asammdf wrote {written} instead of {tmp}")
    return path
