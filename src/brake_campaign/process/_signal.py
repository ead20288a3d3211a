"""Numerical building blocks shared by the processing modules (arrays in, arrays out).

Signals are sampled on a time grid ``time_s``; between samples they are taken as linear.
Integrals are exact for such piecewise-linear signals, also between samples, which is what
makes the analytic cases of the tests exact to rounding.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from brake_campaign.core import iir
from brake_campaign.core.masks import runs_of as runs_of  # shared with the ingestors


def sample_rate_hz(time_s: np.ndarray) -> float:
    """Sample rate [Hz] of a (nearly) uniform time grid [s]."""
    return 1.0 / float(np.median(np.diff(time_s)))


@lru_cache(maxsize=32)
def _butter_sos(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    return iir.butter_sos(order, cutoff_hz, fs_hz)


def lowpass(x: np.ndarray, fs_hz: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass (forward-backward) of a finite signal.

    ``scipy.signal.sosfiltfilt`` of ``scipy.signal.butter``'s sections, computed by
    :mod:`brake_campaign.core.iir` (the same arithmetic, without importing scipy.signal). A
    2-D array is filtered row by row (along its last axis) in one call.
    """
    n = x.shape[-1]
    if n < 16 or cutoff_hz >= 0.5 * fs_hz:
        return x.copy()
    sos = _butter_sos(int(order), float(cutoff_hz), float(round(fs_hz, 6)))
    return iir.sosfiltfilt(sos, x, padlen=min(n - 1, int(3 * fs_hz / cutoff_hz)))


def derivative(x: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """Central-difference derivative along the last axis; a scalar spacing on a uniform grid
    (much faster)."""
    d = np.diff(time_s)
    dt = float(d.mean())
    if np.max(np.abs(d - dt)) <= 1e-9 * max(abs(dt), 1e-300) + 1e-12:
        return np.gradient(x, dt, axis=-1)
    return np.gradient(x, time_s, axis=-1)


class PiecewiseLinear:
    """A sampled signal read as linear between samples, with exact integrals of v and v².

    ``integral(t)`` is the integral of v from ``time_s[0]`` to ``t`` [unit·s],
    ``integral_sq(t)`` that of v² [unit²·s]; ``value(t)`` interpolates.
    """

    def __init__(self, time_s: np.ndarray, values: np.ndarray) -> None:
        self.t = np.asarray(time_s, dtype=np.float64)
        self.v = np.asarray(values, dtype=np.float64)
        h = np.diff(self.t)
        v0, v1 = self.v[:-1], self.v[1:]
        self.cum = np.concatenate(([0.0], np.cumsum(h * (v0 + v1) / 2)))
        self.cum_sq = np.concatenate(([0.0], np.cumsum(h * (v0 * v0 + v0 * v1 + v1 * v1) / 3)))

    def _segment(self, t: float) -> tuple[int, float, float, float]:
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        i = min(max(i, 0), self.t.size - 2)
        h = self.t[i + 1] - self.t[i]
        slope = (self.v[i + 1] - self.v[i]) / h
        return i, t - self.t[i], self.v[i], slope

    def value(self, t: float) -> float:
        i, tau, vi, s = self._segment(t)
        return float(vi + s * tau)

    def integral(self, t: float) -> float:
        i, tau, vi, s = self._segment(t)
        return float(self.cum[i] + vi * tau + s * tau * tau / 2)

    def integral_sq(self, t: float) -> float:
        i, tau, vi, s = self._segment(t)
        return float(self.cum_sq[i] + vi * vi * tau + vi * s * tau * tau + s * s * tau**3 / 3)


def window(time_s: np.ndarray, t_from: float, t_to: float) -> slice:
    """Index slice of the samples with ``t_from <= time_s <= t_to``."""
    i0 = int(np.searchsorted(time_s, t_from, side="left"))
    i1 = int(np.searchsorted(time_s, t_to, side="right"))
    return slice(i0, i1)


def linear_fit(t: np.ndarray, y: np.ndarray, t_ref: float) -> tuple[float, float, float]:
    """Least-squares line through ``(t, y)``: value at ``t_ref``, slope, residual std.

    Returns NaNs where fewer than three finite points remain.
    """
    ok = np.isfinite(y)
    if np.count_nonzero(ok) < 3:
        return math.nan, math.nan, math.nan
    tt = t[ok] - t_ref
    yy = y[ok]
    tm, ym = tt.mean(), yy.mean()
    dt = tt - tm
    sxx = float(dt @ dt)
    if sxx == 0.0:
        return math.nan, math.nan, math.nan
    slope = float(dt @ (yy - ym)) / sxx
    at_ref = float(ym - slope * tm)
    resid = yy - (at_ref + slope * tt)
    dof = max(yy.size - 2, 1)
    return at_ref, slope, float(math.sqrt(float(resid @ resid) / dof))


def first_index_below(y: np.ndarray, level: float, start: int) -> int:
    """First index ``>= start`` with ``y < level``, or -1."""
    idx = np.flatnonzero(y[start:] < level)
    return int(idx[0]) + start if idx.size else -1


def crossing_time(t: np.ndarray, y: np.ndarray, i: int, level: float) -> float:
    """Time where ``y`` crosses ``level`` between samples ``i - 1`` and ``i`` (linear)."""
    if i <= 0:
        return float(t[max(i, 0)])
    y0, y1 = y[i - 1], y[i]
    if y1 == y0:
        return float(t[i])
    return float(t[i - 1] + (level - y0) / (y1 - y0) * (t[i] - t[i - 1]))
