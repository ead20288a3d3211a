"""Vector BLF CAN logs (binary logging format) into :class:`CanFrames`, through python-can.

python-can's ``BLFReader`` yields one ``Message`` per object; this module only collects their
fields into arrays (BLF is compressed object by object, there is no column to read at once).
Timestamps become seconds since the BLF header's start time, which is also the log's
``start_time_utc`` (python-can reads the header's SYSTEMTIME as UTC); the subtraction from an
absolute POSIX time leaves them good to about 0.5 us. Channels are BLF's own 1-based numbers.
CAN FD frames (BLF's CAN_FD_MESSAGE and CAN_FD_MESSAGE_64 objects) keep their up to 64 data
bytes and their FD and bit-rate-switch flags; remote frames and error frames are left out.

Refused with the file named: an empty file, a file that does not start with ``LOGG``, a file
shorter than its header says (cut off), and objects python-can cannot parse.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from datetime import UTC, datetime
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from brake_campaign.errors import InputFileError, describe
from brake_campaign.ingest.can.frames import CanFrames, payload_width

if TYPE_CHECKING:
    from brake_campaign.ingest.inspection import InspectionReport

SOURCE_FORMAT = "blf"
MAGIC = b"LOGG"
_FILE_SIZE = struct.Struct("<4sL8xQ")  # signature, header size, (app info), file size


def read_blf_frames(path: str | PathLike[str], *, run_id: str | None = None) -> CanFrames:
    """Read a Vector BLF log into :class:`CanFrames` (opened read-only).

    Parameters
    ----------
    path : path
        The ``.blf`` file.
    run_id : str, optional
        For error messages.

    Returns
    -------
    CanFrames
        Timestamps [s] since the BLF start time, BLF channel numbers (1-based).
    """
    import can

    path = Path(path)
    _check_header(path, run_id)
    ts, ids, ext, dlc, chan, fd, brs = [], [], [], [], [], [], []
    payloads: list[bytes] = []
    try:
        reader = can.BLFReader(str(path))
        with reader:
            start = float(reader.start_timestamp)
            for msg in reader:
                if msg.is_error_frame or msg.is_remote_frame:
                    continue
                ts.append(msg.timestamp)
                ids.append(msg.arbitration_id)
                ext.append(msg.is_extended_id)
                dlc.append(len(msg.data))
                chan.append(msg.channel)
                fd.append(msg.is_fd)
                brs.append(msg.bitrate_switch)
                payloads.append(bytes(msg.data))
    except (can.io.blf.BLFParseError, struct.error, zlib.error, ValueError) as err:
        raise InputFileError(describe(f"BLF log does not parse: {err!r}", file=path,
                                      run_id=run_id)) from err
    n = len(ts)
    width = payload_width(max(dlc, default=0))
    data = b"".join(p.ljust(width, b"\0") for p in payloads)
    return CanFrames(
        timestamps_s=np.asarray(ts, np.float64) - start,
        arbitration_id=np.asarray(ids, np.uint32),
        is_extended=np.asarray(ext, bool),
        dlc=np.asarray(dlc, np.uint8),
        data=np.frombuffer(data, np.uint8).reshape(n, width),
        channel=np.asarray(chan, np.int16) + 1,
        source_path=path, source_format=SOURCE_FORMAT,
        start_time_utc=datetime.fromtimestamp(start, tz=UTC),
        is_fd=np.asarray(fd, bool), bitrate_switch=np.asarray(brs, bool),
    )


def _check_header(path: Path, run_id: str | None) -> None:
    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            head = fh.read(_FILE_SIZE.size)
    except OSError as err:
        raise InputFileError(describe(f"cannot read BLF log: {err}", file=path, run_id=run_id)
                             ) from err
    if size == 0:
        raise InputFileError(describe("BLF log is empty (0 bytes)", file=path, run_id=run_id))
    if not head.startswith(MAGIC) or len(head) < _FILE_SIZE.size:
        raise InputFileError(describe("not a BLF log", file=path, run_id=run_id,
                                      expected=f"first bytes {MAGIC!r}", found=repr(head[:8])))
    _, _, declared = _FILE_SIZE.unpack(head)
    if size < declared:
        raise InputFileError(describe(
            "BLF log is shorter than its header says: the file was cut off", file=path,
            run_id=run_id, expected=f"{declared} bytes", found=f"{size}"))


def inspect_blf(path: str | PathLike[str], *,
                dbc: Sequence[str | PathLike[str]] | None = None) -> InspectionReport:
    """What a Vector BLF log holds: one row per bus channel and frame id; with DBCs, the
    message of each id and a row per signal with its range and unit."""
    from brake_campaign.ingest.can.log_inspection import inspect_can_log

    return inspect_can_log(path, read_blf_frames, SOURCE_FORMAT, dbc=dbc)
