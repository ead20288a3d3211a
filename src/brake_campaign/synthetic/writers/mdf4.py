"""Write MDF 4.10 files as the dSPACE Autobox does (and MDF 3.30 archives as older ControlDesk
versions did), for the simulator and for tests.

:func:`write_mdf4` writes named raw channels on one raster (one channel group), or on
several rasters (``groups``), optionally with value-to-text conversions, so that tests can
make any file the reader must handle. :func:`write_autobox_mdf4` writes canonical channels
under the raw names and raw units of a channel map: the simulator's ``autobox.mf4``.
Arrays are written in the dtype they come in (``write_autobox_mdf4`` casts to the registry
dtype: float32, bits as uint8). Timestamps are written as given, even when they do not
increase, so that tests can make faulty files.

``version="3.30"`` (or any ``3.x``) writes the same content as MDF 3: the file is built as MDF
4.10 and converted by asammdf (``MDF.convert``), with the header's time stamp set to the exact
start (UTC offset 0) and no wall-clock text, so that the same input gives the same bytes.
"""

from __future__ import annotations

import re
import time
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime, timedelta
from os import PathLike
from pathlib import Path
from typing import Any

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


def autobox_file_name(mdf_version: str) -> str:
    """``autobox.mf4`` for MDF 4, ``autobox.mdf`` for an MDF 3 archive (campaign-folder spec)."""
    if mdf_version.startswith("4."):
        return "autobox.mf4"
    if mdf_version.startswith("3."):
        return "autobox.mdf"
    raise ConfigError(describe("unknown MDF version", expected="4.10 or 3.x",
                               found=repr(mdf_version)))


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
    version: str = MDF_VERSION,
) -> Path:
    """Write an MDF 4.10 (or MDF 3, ``version="3.30"``) file atomically.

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
    version : str
        ``"4.10"``, or an MDF 3 version (``"3.30"``): the same channels converted to MDF 3.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if not version.startswith(("3.", "4.")):
        raise ValueError(f"{path}: MDF version {version!r}: expected 4.x or 3.x")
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
        if version.startswith("3."):
            return _save_mdf3_atomically(mdf, path, version, mdf.header.abs_time)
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
    version: str = MDF_VERSION,
) -> Path:
    """Write canonical Autobox channels as ``autobox.mf4``: raw names, raw units, one raster
    (``version="3.30"``: as the MDF 3 archive ``autobox.mdf``).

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
    version : str
        MDF version: ``"4.10"`` or an MDF 3 version (see :func:`write_mdf4`).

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
                      comments=comments, version=version)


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


def _save_mdf3_atomically(mdf: MDF, path: Path, version: str, abs_time_ns: int) -> Path:
    """Convert to MDF ``version`` (3.x) and save to a temporary file beside ``path``, renamed
    over it."""
    mdf3 = mdf.convert(version)
    try:
        header: Any = mdf3.header  # the MDF 3 header block
        header.comment = "written by brake_campaign"
        header.author = ""  # asammdf puts the login name here (and in the HD block itself)
        header.author_field = b""
        header.abs_time = abs_time_ns  # the exact start, UTC offset 0 (asammdf goes via float)
        header.tz_offset = 0
        # asammdf forces an .mdf suffix on MDF 3: give it a fresh .mdf name
        with atomic_path(path, suffix=".tmp.mdf") as tmp:
            written = Path(mdf3.save(tmp, overwrite=True))
            if written != tmp:
                raise OSError(f"asammdf wrote {written} instead of {tmp}")
            _stamp_history(tmp, abs_time_ns)
    finally:
        mdf3.close()
    return path


# asammdf's MDF 3 save appends "<time.asctime()>: updated by asammdf <version>" to the header
# comment, whatever the comment is; the stamp has a fixed width of 24 characters
_ASCTIME_STAMP = re.compile(rb"\n([A-Z][a-z]{2} [A-Z][a-z]{2} [ \d]\d \d\d:\d\d:\d\d \d{4})"
                            rb": updated by ")


def _stamp_history(path: Path, abs_time_ns: int) -> None:
    """Replace the wall-clock stamp asammdf wrote into the MDF 3 header comment by the
    recording start (the same width: no block moves), so that two writes give the same bytes."""
    data = bytearray(path.read_bytes())
    match = _ASCTIME_STAMP.search(data)
    if match is None:
        return
    start = datetime.fromtimestamp(abs_time_ns // 10**9, UTC)
    stamp = time.asctime(start.timetuple()).encode("ascii")
    if len(stamp) == len(match.group(1)):
        data[match.start(1):match.end(1)] = stamp
        path.write_bytes(bytes(data))
