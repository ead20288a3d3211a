"""Zero-phase anti-alias low-pass before resampling (:func:`brake_campaign.align.sync.align_rim`).

A Butterworth filter (order :data:`ANTIALIAS_ORDER` each way, applied forward and backward,
-3 dB at :data:`ANTIALIAS_FRACTION` times the target rate) removes the content that would fold
down when a channel is resampled to a slower grid, and adds no delay. The channels of one time
base are filtered together, block by block (:func:`sosfiltfilt_rows`: scipy's ``sosfiltfilt``
without its slow subnormal tail on channels that sit at exactly zero). The design and the
filter loop are :mod:`brake_campaign.core.iir`'s (scipy's arithmetic, without importing
``scipy.signal`` on the ingest path).
"""

from __future__ import annotations

import functools

import numpy as np

from brake_campaign.core import iir
from brake_campaign.core.masks import runs_of
from brake_campaign.errors import SignalError, describe

#: anti-alias cut-off as a fraction of the target sample rate, and the filter order
ANTIALIAS_FRACTION = 0.4
ANTIALIAS_ORDER = 8
#: the zero-phase filter runs in blocks of this many samples; between blocks, filter states
#: below STATE_FLUSH times the channel's largest magnitude are set to zero (see
#: :func:`sosfiltfilt_rows`)
FILTER_BLOCK = 2048
STATE_FLUSH = 1e-100


@functools.lru_cache(maxsize=16)
def _antialias_sos(cutoff_hz: float, source_rate_hz: float) -> np.ndarray:
    """The anti-alias Butterworth design (the same for every channel of a run: designed once)."""
    return iir.butter_sos(ANTIALIAS_ORDER, cutoff_hz, source_rate_hz)


def antialias_filter(time_s: np.ndarray, values: np.ndarray, target_rate_hz: float
                     ) -> np.ndarray:
    """Zero-phase low-pass of ``values`` before resampling to ``target_rate_hz`` [Hz].

    ``values`` is one channel (shape ``(n,)``) or several on the same time base (shape
    ``(n, k)``, samples along axis 0), filtered independently. No-op when the target is not
    slower than the source or the record is too short to filter. NaN samples stay NaN; for
    the filter they are bridged linearly, so the samples next to a NaN burst see the bridge
    through the filter's impulse response (about 2 ms).
    """
    values = np.asarray(values)
    time_s = np.asarray(time_s, dtype=np.float64)
    plan = _antialias_plan(time_s, target_rate_hz)
    if plan is None:
        return values
    sos, pad = plan
    rows = np.atleast_2d(values.T)  # (channels, samples)
    buffer = np.empty((rows.shape[0], rows.shape[1] + 2 * pad))
    buffer[:, pad:pad + rows.shape[1]] = rows
    _filter_padded(sos, buffer, pad, time_s)
    out = buffer[:, pad:pad + rows.shape[1]]
    return out[0] if values.ndim == 1 else out.T


def _antialias_plan(time_s: np.ndarray, target_rate_hz: float) -> tuple[np.ndarray, int] | None:
    """The anti-alias filter (second-order sections) and its padding [samples] for a record
    on ``time_s`` resampled to ``target_rate_hz``; None when there is nothing to filter."""
    n = time_s.size
    if n < 2:
        return None
    source_rate_hz = 1.0 / float(np.median(np.diff(time_s)))
    cutoff_hz = ANTIALIAS_FRACTION * target_rate_hz
    if cutoff_hz >= 0.45 * source_rate_hz:
        return None
    sos = _antialias_sos(round(cutoff_hz, 6), round(source_rate_hz, 6))
    padlen = 3 * (2 * sos.shape[0] + 1)
    if n <= padlen:
        return None
    return sos, padlen


def _filter_padded(sos: np.ndarray, buffer: np.ndarray, pad: int, time_s: np.ndarray) -> None:
    """Filter the rows ``buffer[:, pad:-pad]`` in place (:func:`sosfiltfilt_rows`, odd
    padding written into the margins); NaN samples are bridged for the filter and stay NaN."""
    rows = buffer[:, pad:buffer.shape[1] - pad]
    nan = np.isnan(rows)
    if nan.any():
        all_nan = nan.all(axis=1)
        for i in np.flatnonzero(nan.any(axis=1) & ~all_nan):
            bad = nan[i]
            rows[i, bad] = np.interp(time_s[bad], time_s[~bad], rows[i, ~bad])
        rows[all_nan] = 0.0
    else:
        nan = None
    # only a run of exact zeros longer than zero_run_limit lets a state decay into subnormal
    # numbers; without one (a measured channel with noise) one call each way is the same
    # arithmetic without the per-block overhead
    block = FILTER_BLOCK if _has_long_zero_run(rows, zero_run_limit(sos)) else buffer.shape[1]
    _sosfiltfilt_padded(sos, buffer, pad, block)
    if nan is not None:
        rows[nan] = np.nan


def sosfiltfilt_rows(sos: np.ndarray, x: np.ndarray, *, padlen: int,
                     block: int = FILTER_BLOCK) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x, axis=-1, padtype="odd", padlen=padlen)`` of finite
    rows, computed block by block so that decaying filter states cannot turn subnormal.

    A channel that sits at exactly zero between events (a brake torque between stops, the
    sync voltage between pulses) lets the filter states decay into subnormal floating-point
    numbers, where every operation is tens of times slower (13 ms instead of 1 ms for one
    channel of 20 s at 2.5 kHz). Between blocks of ``block`` samples the states below
    :data:`STATE_FLUSH` times the row's largest magnitude are set to zero; otherwise the
    arithmetic is scipy's, in the same order (the tests check it bit for bit).

    Parameters
    ----------
    sos : numpy.ndarray
        Second-order sections, shape ``(n_sections, 6)``.
    x : numpy.ndarray
        Finite samples, shape ``(channels, samples)``; not changed.
    padlen : int
        Samples of odd extension at either end; fewer than the row length.
    block : int
        Samples per block.

    Returns
    -------
    numpy.ndarray
        The filtered rows, shape of ``x``, float64.
    """
    x = np.asarray(x, dtype=np.float64)
    k, n = x.shape
    if not 0 < padlen < n:
        raise SignalError(describe("pad length must be shorter than the record",
                                   expected=f"0 < padlen < {n}", found=str(padlen)))
    buffer = np.empty((k, n + 2 * padlen))
    buffer[:, padlen:padlen + n] = x
    _sosfiltfilt_padded(sos, buffer, padlen, block)
    return buffer[:, padlen:padlen + n]


def zero_run_limit(sos: np.ndarray) -> int:
    """Longest run of exactly-zero input [samples] after which no state of the filter can have
    decayed into subnormal numbers: a quarter of what its slowest pole takes to bring a state
    from 1 down to the smallest normal double (a state starts larger, so it takes longer)."""
    return _zero_run_limit(np.ascontiguousarray(sos, dtype=np.float64).tobytes())


@functools.lru_cache(maxsize=16)
def _zero_run_limit(sos_bytes: bytes) -> int:
    poles = iir.sos_poles(np.frombuffer(sos_bytes).reshape(-1, 6))
    slowest = float(np.abs(poles).max())
    return int(np.log(np.finfo(np.float64).tiny) / np.log(slowest) / 4)


def _has_long_zero_run(x: np.ndarray, limit: int) -> bool:
    """Whether a row of ``x`` holds more than ``limit`` consecutive exact zeros."""
    zero = x == 0.0
    for i in np.flatnonzero(np.count_nonzero(zero, axis=1) > limit):
        if np.diff(runs_of(zero[i]), axis=1).max() > limit:
            return True
    return False


def _sosfiltfilt_padded(sos: np.ndarray, buffer: np.ndarray, pad: int, block: int) -> None:
    """:func:`sosfiltfilt_rows` in place: the rows are ``buffer[:, pad:-pad]``; the odd
    extension goes into the margins, and the result replaces the rows."""
    n = buffer.shape[1] - 2 * pad
    x = buffer[:, pad:pad + n]
    largest = np.maximum(x.max(axis=1), -x.min(axis=1))  # max |x| without a copy of |x|
    # odd extension, as scipy.signal's odd_ext
    buffer[:, :pad] = 2 * x[:, :1] - x[:, pad:0:-1]
    buffer[:, pad + n:] = 2 * x[:, -1:] - x[:, -2:-(pad + 2):-1]
    zi = iir.sosfilt_zi(sos)[None, :, :]  # (1, sections, 2): steady state for a unit step
    floor = STATE_FLUSH * largest
    iir.sosfilt_rows(sos, buffer, zi * buffer[:, :1, None], floor=floor, block=block)
    iir.sosfilt_rows(sos, buffer, zi * buffer[:, -1:, None], floor=floor, block=block,
                     backward=True)
