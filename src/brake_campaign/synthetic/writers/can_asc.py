"""Write Vector ASC CAN logs, and build the campaign's CAN frames from canonical signals.

:func:`write_asc` formats all lines at once in a byte matrix (no Python loop over frames)
in the layout python-can's ``ASCWriter`` and CANoe use::

    date Wed Jun 03 09:14:02.125 2026
    base hex  timestamps absolute
    internal events logged
    Begin Triggerblock Wed Jun 03 09:14:02.125 2026
       0.000000 Start of measurement
       0.010000 1  1A0             Rx   d 8 10 27 10 27 10 27 10 27
    End TriggerBlock

Timestamps are written to the microsecond. The date line carries ``start_time_utc`` (ASC has
no time zone field; :mod:`brake_campaign.ingest.can.asc` reads it back as UTC). CAN FD frames
get CANoe's FD line (``<time> CANFD <channel> Rx <id> <brs> <esi> <dlc> <length> <bytes>`` and
its trailing columns, as python-can's ``ASCWriter`` writes it), formatted one by one (the
campaign's own logs are classic).

:func:`frames_from_canonical` is what the simulator calls: canonical signals in, the DBC
messages of the channel map's ``[can]`` table out, every ``period_s``, quantised as the DBC
says (:func:`brake_campaign.ingest.can.frames.encode_payload`).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from datetime import datetime
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from brake_campaign.core import schema
from brake_campaign.core.atomic import atomic_write_bytes
from brake_campaign.errors import ConfigError, SignalError, describe
from brake_campaign.ingest.can.frames import (
    FD_LENGTHS,
    INSTRUMENT,
    MAX_CLASSIC_LENGTH,
    CanFrames,
    encode_payload,
    signal_layout,
)

if TYPE_CHECKING:
    from cantools.database.can import Database

    from brake_campaign.core.channel_map import ChannelMap

_DAYS = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")
_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")
_HEX_CHARS = np.frombuffer(b"0123456789ABCDEF", np.uint8)
_ID_WIDTH = 15  # python-can: "{id:<15}"
_SPACE, _ZERO, _NEWLINE = ord(" "), ord("0"), ord("\n")


def asc_date(moment: datetime) -> str:
    """``"Wed Jun 03 09:14:02.125 2026"``: the ASC header date (English names, milliseconds)."""
    return (f"{_DAYS[moment.weekday()]} {_MONTHS[moment.month - 1]} {moment.day:02d} "
            f"{moment:%H:%M:%S}.{moment.microsecond // 1000:03d} {moment.year}")


def format_asc_lines(frames: CanFrames) -> bytes:
    """The frame lines of an ASC log, vectorised (pure): one ``bytes`` with newlines."""
    n = len(frames)
    if n == 0:
        return b""
    if (frames.timestamps_s < 0).any() or not np.isfinite(frames.timestamps_s).all():
        raise SignalError(describe("CAN timestamps must be finite and >= 0 for an ASC log",
                                   file=frames.source_path))
    fd = frames.fd
    if fd.any():
        return _with_fd_lines(frames, fd)
    micros = np.rint(frames.timestamps_s * 1e6).astype(np.int64)
    seconds, fraction = np.divmod(micros, 1_000_000)
    int_width = max(4, len(str(int(seconds.max()))))
    chan_width = max(1, len(str(int(frames.channel.max()))))
    fields = [
        _decimal_digits(seconds, int_width, pad=_SPACE),
        _const(n, b"."),
        _decimal_digits(fraction, 6, pad=_ZERO),
        _const(n, b" "),
        _left(_decimal_digits(frames.channel.astype(np.int64), chan_width, pad=_SPACE)),
        _const(n, b"  "),
        _id_field(frames.arbitration_id, frames.is_extended),
        _const(n, b" Rx   d "),
        _HEX_CHARS[np.minimum(frames.dlc, 15)][:, None],
    ]
    hex_bytes = np.empty((n, MAX_CLASSIC_LENGTH, 3), np.uint8)
    hex_bytes[:, :, 0] = _SPACE
    data = frames.data[:, :MAX_CLASSIC_LENGTH]
    hex_bytes[:, :, 1] = _HEX_CHARS[data >> 4]
    hex_bytes[:, :, 2] = _HEX_CHARS[data & 0x0F]
    prefix = np.concatenate(fields, axis=1)
    matrix = np.concatenate(
        [prefix, hex_bytes.reshape(n, 3 * MAX_CLASSIC_LENGTH), _const(n, b"\n")], axis=1)
    line_end = prefix.shape[1] + 3 * frames.dlc.astype(np.int64)
    matrix[np.arange(n), line_end] = _NEWLINE
    keep = np.arange(matrix.shape[1])[None, :] <= line_end[:, None]
    return matrix[keep].tobytes()


def _with_fd_lines(frames: CanFrames, fd: np.ndarray) -> bytes:
    """The lines of a log with CAN FD frames: the classic ones vectorised, the FD ones each."""
    lines: list[bytes] = [b""] * len(frames)
    classic = np.flatnonzero(~fd)
    if classic.size:
        text = format_asc_lines(frames.take(classic))
        for k, line in zip(classic.tolist(), text.splitlines(keepends=True), strict=True):
            lines[k] = line
    brs = np.asarray(frames.bitrate_switch)
    for k in np.flatnonzero(fd).tolist():
        length = int(frames.dlc[k])
        ident = f"{int(frames.arbitration_id[k]):X}" + ("x" if frames.is_extended[k] else "")
        flags = (1 << 12) | (1 << 13 if brs[k] else 0)
        data = bytes(frames.data[k, :length]).hex(" ").upper()
        code = int(np.searchsorted(np.array(FD_LENGTHS), length))
        lines[k] = (f"{frames.timestamps_s[k]: 9.6f} CANFD {int(frames.channel[k]):>3} Rx   "
                    f"{ident:>8}  {'':>32} {int(brs[k])} 0 {code:x} {length:>2} {data} "
                    f"{0:>8} {0:>4} {flags:>8X} {0:>8} {0:>8} {0:>8} {0:>8} {0:>8}\n"
                    ).encode("ascii")
    return b"".join(lines)


def write_asc(path: str | PathLike[str], frames: CanFrames, *, start_time_utc: datetime) -> Path:
    """Write ``frames`` as a Vector ASC log, atomically.

    Parameters
    ----------
    path : path
        Target ``.asc`` file (replaced atomically).
    frames : CanFrames
        Frames with timestamps [s] since the log's zero (>= 0), 1-based channels.
    start_time_utc : datetime
        Wall-clock time of the log's zero, written in the date lines.

    Returns
    -------
    Path
        The written file.
    """
    date = asc_date(start_time_utc)
    header = (f"date {date}\nbase hex  timestamps absolute\ninternal events logged\n"
              f"Begin Triggerblock {date}\n   0.000000 Start of measurement\n").encode("ascii")
    body = format_asc_lines(frames)
    return atomic_write_bytes(path, [header, body, b"End TriggerBlock\n"])


def _const(n: int, text: bytes) -> np.ndarray:
    return np.broadcast_to(np.frombuffer(text, np.uint8), (n, len(text)))


def _decimal_digits(values: np.ndarray, width: int, *, pad: int) -> np.ndarray:
    """Non-negative integers right-aligned in ``width`` characters, padded with ``pad``."""
    out = np.full((values.size, width), pad, np.uint8)
    rest = values.astype(np.int64).copy()
    for col in range(width - 1, -1, -1):
        digit = (rest % 10).astype(np.uint8) + _ZERO
        show = (rest > 0) | (col == width - 1) | (pad == _ZERO)
        out[:, col] = np.where(show, digit, out[:, col])
        rest //= 10
    return out


def _left(field: np.ndarray) -> np.ndarray:
    """Right-aligned space-padded text left-aligned (for the channel number)."""
    lead = (field == _SPACE).sum(axis=1)
    cols = (np.arange(field.shape[1])[None, :] + lead[:, None]) % field.shape[1]
    shifted = np.take_along_axis(field, cols, axis=1)
    shifted[np.arange(field.shape[1])[None, :] >= field.shape[1] - lead[:, None]] = _SPACE
    return shifted


def _id_field(arbitration_id: np.ndarray, is_extended: np.ndarray) -> np.ndarray:
    """Hex ids without leading zeros, ``x`` after extended ones, left-aligned in 15 chars."""
    ident = arbitration_id.astype(np.uint64)
    n_digits = np.ones(ident.size, np.int64)
    for k in range(1, 8):
        n_digits = np.where(ident >> np.uint64(4 * k) > 0, k + 1, n_digits)
    out = np.full((ident.size, _ID_WIDTH), _SPACE, np.uint8)
    for col in range(8):
        power = n_digits - 1 - col
        nibble = (ident >> (4 * np.maximum(power, 0)).astype(np.uint64)) & np.uint64(0xF)
        out[:, col] = np.where(power >= 0, _HEX_CHARS[nibble.astype(np.intp)], out[:, col])
    rows = np.flatnonzero(is_extended)
    out[rows, n_digits[rows]] = ord("x")
    return out


def frames_from_canonical(
    db: Database, channel_map: ChannelMap, time_s: np.ndarray,
    canonical: Mapping[str, np.ndarray], *, period_s: float = 0.01, time_offset_s: float = 0.0,
    counters: Collection[str] = ("damper_alive",), channel: int = 1, stagger_s: float = 0.0002,
    message_periods_s: Mapping[str, float] | None = None,
) -> CanFrames:
    """CAN frames of the channel map's DBC messages, sent every ``period_s``, from canonical
    signals (for the simulator).

    Parameters
    ----------
    db : cantools Database
        The campaign DBC.
    channel_map : ChannelMap
        Its ``[can]`` table says which message signal carries which canonical channel, and
        in which raw unit (``speed_wheel_fl_mps`` -> ``ABS_WheelSpeeds.WheelSpeed_FL`` [km/h]).
    time_s : float64 (M,)
        Time base of the canonical signals [s] (Autobox clock), increasing.
    canonical : mapping
        Canonical name -> values on ``time_s`` in the canonical unit. A message is sent when
        all its mapped canonical channels are given (or are counters); partly given is an error.
    period_s : float
        Send period of every message [s] not in ``message_periods_s``.
    time_offset_s : float
        CAN log time minus Autobox time [s], added to the frame times.
    counters : canonical names
        Channels generated as rolling counters (0, 1, ... wrapping at the signal's bit width).
    channel : int
        Bus channel of the frames (1-based).
    stagger_s : float
        Delay of the n-th message after the first within each period [s] (bus serialisation).
    message_periods_s : mapping, optional
        Message name -> its own send period [s] (``PT_ClutchGear``: 0.02).

    Returns
    -------
    CanFrames
        All messages' frames in time order. Unmapped signals of a message carry raw 0.
        Messages longer than 8 bytes (or marked CAN FD in the DBC) are CAN FD frames.
    """
    time_s = np.asarray(time_s, np.float64)
    if time_s.ndim != 1 or time_s.size == 0 or (np.diff(time_s) <= 0).any():
        raise SignalError("frames_from_canonical: time_s must be a non-empty increasing array")
    per_message: dict[str, dict[str, str]] = {}
    for raw_name, mapping in channel_map.for_instrument(INSTRUMENT).items():
        msg_name, sig_name = raw_name.split(".", 1)
        per_message.setdefault(msg_name, {})[sig_name] = mapping.canonical
    registry = schema.channels()
    by_canonical = channel_map.by_canonical(INSTRUMENT)
    periods = dict(message_periods_s or {})
    parts = []
    for k, (msg_name, signals) in enumerate(per_message.items()):
        given = [c for c in signals.values() if c in canonical]
        if not given:
            continue
        missing = [c for c in signals.values() if c not in canonical and c not in counters]
        if missing:
            raise ConfigError(f"CAN message {msg_name}: canonical signal(s) {missing} missing "
                              f"(given: {given})")
        message = db.get_message_by_name(msg_name)
        period = float(periods.get(msg_name, period_s))
        n_frames = int(np.floor((time_s[-1] - time_s[0]) / period + 1e-9)) + 1
        send_t = time_s[0] + period * np.arange(n_frames) + k * stagger_s
        physical: dict[str, np.ndarray] = {}
        for sig in message.signals:
            name = signals.get(sig.name)
            if name is None:
                physical[sig.name] = np.full(n_frames, float(sig.offset))
            elif name not in canonical:
                lay = signal_layout(sig, message)
                raw = np.arange(n_frames) % (1 << lay.length)
                physical[sig.name] = raw * lay.scale + lay.offset
            else:
                values = np.asarray(canonical[name], np.float64)
                if values.shape != time_s.shape or not np.isfinite(values).all():
                    raise SignalError(describe(
                        "canonical signal must be finite and on time_s", channel=name,
                        expected=f"{time_s.size} finite values",
                        found=f"shape {values.shape}, {int((~np.isfinite(values)).sum())} "
                              "non-finite"))
                hold = not registry[name].dtype.startswith("float")
                sampled = _sample(time_s, values, send_t, hold=hold)
                physical[sig.name] = by_canonical[name].conversion.scaled_to_raw(sampled)
        data = encode_payload(message, physical)
        fd = bool(message.is_fd) or message.length > MAX_CLASSIC_LENGTH
        parts.append((send_t + time_offset_s, message.frame_id, message.is_extended_frame,
                      message.length, data, fd))
    if not parts:
        raise ConfigError("frames_from_canonical: no CAN message has its canonical signals "
                          f"given (given: {sorted(canonical)})")
    ts = np.concatenate([p[0] for p in parts])
    order = np.argsort(ts, kind="stable")
    width = max(p[4].shape[1] for p in parts)
    data = np.zeros((ts.size, width), np.uint8)
    row = 0
    for p in parts:
        data[row:row + p[4].shape[0], :p[4].shape[1]] = p[4]
        row += p[4].shape[0]

    def column(k: int, dtype) -> np.ndarray:
        return np.concatenate([np.full(p[0].size, p[k], dtype) for p in parts])[order]

    return CanFrames(
        timestamps_s=ts[order], arbitration_id=column(1, np.uint32),
        is_extended=column(2, bool), dlc=column(3, np.uint8), data=data[order],
        channel=np.full(ts.size, channel, np.int16), is_fd=column(5, bool),
        bitrate_switch=column(5, bool))


def _sample(t_src: np.ndarray, values: np.ndarray, t_dst: np.ndarray, *, hold: bool
            ) -> np.ndarray:
    """Values at ``t_dst``: linear (floats) or last sample (codes), edges held."""
    if hold:
        idx = np.clip(np.searchsorted(t_src, t_dst, side="right") - 1, 0, t_src.size - 1)
        return values[idx]
    return np.interp(t_dst, t_src, values)
