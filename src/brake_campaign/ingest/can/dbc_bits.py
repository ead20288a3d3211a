"""Bit layout of DBC signals in a classic 8-byte CAN payload: vectorised extract and encode.

A signal is cut out of (or written into) the payload seen as one ``uint64`` word, little-endian
for Intel signals and big-endian for Motorola ones, for all frames at once: :func:`decode_payload`
turns payloads ``(N, 8) uint8`` of one message into physical values as cantools computes them,
:func:`encode_payload` is its inverse. Pure functions of arrays, no I/O; the frame type and the
decoding of a whole log into a Recording are in :mod:`brake_campaign.ingest.can.frames`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from brake_campaign.errors import ConfigError, describe

if TYPE_CHECKING:
    from cantools.database.can import Message, Signal

MAX_CLASSIC_LENGTH = 8


# --- bit layout of one signal in the 8-byte payload ------------------------------------------

@dataclass(frozen=True)
class SignalLayout:
    """Where a DBC signal sits in the payload seen as one 64-bit word.

    Intel (little-endian) signals are read from the payload as a little-endian ``uint64``
    (byte 0 lowest), Motorola (big-endian) ones from it as a big-endian ``uint64`` (byte 0
    highest); ``shift`` is the position of the signal's least significant bit in that word.
    """

    name: str
    big_endian: bool
    shift: int
    length: int
    is_signed: bool
    is_float: bool
    scale: float
    offset: float
    minimum: float | None
    maximum: float | None


def signal_layout(signal: Signal, message: Message) -> SignalLayout:
    """The :class:`SignalLayout` of a cantools signal (raise for what does not fit 8 bytes)."""
    length = int(signal.length)
    if signal.byte_order == "little_endian":
        shift = int(signal.start)
    else:
        msb = (7 - signal.start // 8) * 8 + signal.start % 8
        shift = msb - length + 1
    if shift < 0 or shift + length > 64 or message.length > MAX_CLASSIC_LENGTH:
        raise ConfigError(describe(
            f"signal {message.name}.{signal.name} does not fit a classic 8-byte CAN payload",
            expected="start and length within 64 bits",
            found=f"start {signal.start}, length {length}, message length {message.length}"))
    if signal.is_float and length not in (32, 64):
        raise ConfigError(f"signal {message.name}.{signal.name}: float signals must be 32 or 64 "
                          f"bits, found {length}")
    return SignalLayout(signal.name, signal.byte_order == "big_endian", shift, length,
                        bool(signal.is_signed), bool(signal.is_float), float(signal.scale),
                        float(signal.offset), signal.minimum, signal.maximum)


def _mask(length: int) -> np.uint64:
    return np.uint64((1 << length) - 1)


def payload_words(data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The payloads ``(N, 8) uint8`` as little- and big-endian ``uint64`` words (pure)."""
    data = np.ascontiguousarray(data, dtype=np.uint8)
    le = data.view("<u8").reshape(-1).astype(np.uint64, copy=False)
    return le, le.byteswap()


def extract_raw(le: np.ndarray, be: np.ndarray | None, layout: SignalLayout) -> np.ndarray:
    """Unsigned raw bits of one signal as ``uint64`` (pure)."""
    word = be if layout.big_endian else le
    if word is None:
        raise ValueError("big-endian word needed for a Motorola signal")
    raw = word >> np.uint64(layout.shift)
    if layout.length < 64:
        raw &= _mask(layout.length)
    return raw


def raw_to_physical(raw: np.ndarray, layout: SignalLayout, *, scaling: bool = True
                    ) -> np.ndarray:
    """Raw bits to the DBC's physical value, as cantools computes it (``raw * scale + offset``).

    Returns float64 when scaled (the DBC unit) and int64/uint64/float when ``scaling=False``.
    """
    value: np.ndarray
    if layout.is_float:
        if layout.length == 32:
            with np.errstate(invalid="ignore"):  # signalling NaN payloads stay NaN
                value = raw.astype(np.uint32).view(np.float32).astype(np.float64)
        else:
            value = raw.view(np.float64)
    elif layout.is_signed:
        if layout.length == 64:
            value = raw.view(np.int64)
        else:
            value = raw.astype(np.int64)
            value -= ((value >> (layout.length - 1)) & 1) << layout.length
    else:
        value = raw
    if not scaling:
        return value
    return value.astype(np.float64) * layout.scale + layout.offset


def decode_payload(data: np.ndarray, message: Message, signals: Iterable[str] | None = None,
                   *, scaling: bool = True) -> dict[str, np.ndarray]:
    """Decode payloads ``(N, 8) uint8`` of one message, vectorised (pure).

    Parameters
    ----------
    data : uint8 (N, 8)
        Payloads, zero-padded to 8 bytes.
    message : cantools Message
        The DBC message the payloads belong to (not multiplexed).
    signals : names, optional
        Signals to decode; all of the message's by default.
    scaling : bool
        Apply the DBC's scale and offset (``True``) or return raw integers.

    Returns
    -------
    dict
        Signal name -> values in the DBC's unit (float64 when scaled).
    """
    wanted = [s.name for s in message.signals] if signals is None else list(signals)
    by_name = {s.name: s for s in message.signals}
    layouts = []
    for name in wanted:
        if name not in by_name:
            raise ConfigError(f"DBC message {message.name} has no signal {name!r}; it has "
                              f"{sorted(by_name)}")
        if by_name[name].multiplexer_ids:
            raise ConfigError(f"signal {message.name}.{name} is multiplexed; multiplexed "
                              "signals are not supported by the vectorised decoder")
        layouts.append(signal_layout(by_name[name], message))
    le, be = payload_words(data)
    return {lay.name: raw_to_physical(extract_raw(le, be, lay), lay, scaling=scaling)
            for lay in layouts}


def encode_payload(message: Message, signals: Mapping[str, np.ndarray]) -> np.ndarray:
    """Physical signal values to payloads ``(N, 8) uint8``, vectorised: the inverse of decoding.

    Values are clipped to the signal's DBC range ``[minimum, maximum]`` where the DBC gives
    one, quantised to its scale (rounded half to even, as cantools' ``round``) and clipped to
    what its bits can hold. Bytes beyond the message length and unused bits are zero.
    """
    missing = [s.name for s in message.signals if s.name not in signals]
    if missing:
        raise ConfigError(f"cannot encode {message.name}: no values for signal(s) {missing}")
    n = len(np.asarray(signals[message.signals[0].name])) if message.signals else 0
    le = np.zeros(n, np.uint64)
    be = np.zeros(n, np.uint64)
    for sig in message.signals:
        lay = signal_layout(sig, message)
        given = np.asarray(signals[sig.name])
        if given.shape != (n,):
            raise ConfigError(f"cannot encode {message.name}: signal {sig.name} must be a 1-d "
                              f"array of {n} values, found shape {given.shape}")
        if given.dtype.kind in "iu" and not lay.is_float and lay.scale == 1 and lay.offset == 0:
            bits = _integer_bits(given, lay)  # exact, also beyond 2**53
        else:
            lo = lay.minimum if lay.minimum is not None else -np.inf
            hi = lay.maximum if lay.maximum is not None else np.inf
            value = np.clip(given.astype(np.float64), lo, hi)
            bits = _raw_bits((value - lay.offset) / lay.scale, lay)
        word = be if lay.big_endian else le
        word |= bits << np.uint64(lay.shift)
    return (le.astype("<u8").view(np.uint8).reshape(n, 8)
            | be.astype(">u8").view(np.uint8).reshape(n, 8))


def _raw_bits(raw_f: np.ndarray, lay: SignalLayout) -> np.ndarray:
    if lay.is_float:
        if lay.length == 32:
            return raw_f.astype(np.float32).view(np.uint32).astype(np.uint64)
        return raw_f.view(np.uint64)
    raw_f = np.rint(raw_f)
    if lay.is_signed:
        lo, hi = -(2.0 ** (lay.length - 1)), 2.0 ** (lay.length - 1) - 1
        ints = np.clip(raw_f, lo, hi).astype(np.int64)
        return ints.view(np.uint64) & _mask(lay.length) if lay.length < 64 else ints.view(np.uint64)
    ints = np.clip(raw_f, 0.0, 2.0 ** lay.length - 1)
    return ints.astype(np.uint64)


def _integer_bits(raw: np.ndarray, lay: SignalLayout) -> np.ndarray:
    """Integer raw values (scale 1, offset 0) to bits, clipped in integer arithmetic."""
    if lay.is_signed:
        lo, hi = -(1 << (lay.length - 1)), (1 << (lay.length - 1)) - 1
    else:
        lo, hi = 0, (1 << lay.length) - 1
    if lay.minimum is not None:
        lo = max(lo, math.ceil(lay.minimum))
    if lay.maximum is not None:
        hi = min(hi, math.floor(lay.maximum))
    if lay.is_signed:
        ints = np.clip(raw.astype(np.int64), lo, hi)
        return ints.view(np.uint64) & _mask(lay.length) if lay.length < 64 else ints.view(np.uint64)
    if raw.dtype.kind == "i":
        raw = np.maximum(raw, 0)
    return np.clip(raw.astype(np.uint64), np.uint64(lo), np.uint64(hi))
