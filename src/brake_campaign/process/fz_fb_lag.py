"""The delay of the braking force behind the wheel load (seed 2.3.2), per direction.

A changed wheel load must first deform the tread before it changes the braking force; a lifted
wheel loses its force at once. The model: the braking force is the friction curve's μ at the
tire's transient slip times an *effective* load that follows the wheel load through a
first-order lag whose time constant is a length over the speed (the tire's relaxation length,
Pacejka 2006, 7.2), one length for a rising and one for a falling load::

    dF_z,eff/dt = (F_z − F_z,eff) v / σ_rise    while F_z > F_z,eff
    dF_z,eff/dt = (F_z − F_z,eff) v / σ_fall    while F_z < F_z,eff

discretised exactly for an input held over each sample (``a = 1 − exp(−v Δt / σ)``), so that
the lag does not depend on the sample rate it is computed at.

Method: a grid search of (σ_rise, σ_fall) minimising the squared residual of
``F_B ≈ c μ̂(κ') F_z,eff`` (``c`` by least squares), refined by a parabola per direction. The lags
reported are ``σ / v̄`` over the window's mean speed; their uncertainty is the curvature
estimate of the residual (``u² = 2 s² / H``, ``s²`` the residual variance with an effective
count of independent samples of 2 x bandwidth x duration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FzFbLag:
    """Rise and fall lags [s], their uncertainties [s], the lengths [m] and the mean speed."""

    rise_s: float = math.nan
    fall_s: float = math.nan
    rise_u_s: float = math.nan
    fall_u_s: float = math.nan
    sigma_rise_m: float = math.nan
    sigma_fall_m: float = math.nan
    speed_mps: float = math.nan


def effective_load(fz_n: np.ndarray, speed_mps: np.ndarray, dt_s: float,
                   sigma_rise_m: np.ndarray, sigma_fall_m: np.ndarray) -> np.ndarray:
    """Effective loads [N], one column per (σ_rise, σ_fall) pair [m], of a wheel load [N]."""
    fz = np.asarray(fz_n, dtype=np.float64)
    v = np.maximum(np.asarray(speed_mps, dtype=np.float64), 0.5)
    sr = np.maximum(np.asarray(sigma_rise_m, dtype=np.float64), 1e-9)
    sf = np.maximum(np.asarray(sigma_fall_m, dtype=np.float64), 1e-9)
    if sr.size == 1:                      # one pair: a plain loop on floats is fastest
        return _effective_load_1(fz.tolist(), v.tolist(), dt_s, float(sr[0]),
                                 float(sf[0]))[:, None]
    out = np.empty((fz.size, sr.size))
    x = np.full(sr.size, fz[0])
    a_rise = -np.expm1(-np.outer(v * dt_s, 1.0 / sr))     # 1 - exp(-v dt / sigma)
    a_fall = -np.expm1(-np.outer(v * dt_s, 1.0 / sf))
    for i in range(fz.size):
        x = x + np.where(fz[i] > x, a_rise[i], a_fall[i]) * (fz[i] - x)
        out[i] = x
    return out


def _effective_load_1(fz: list[float], v: list[float], dt: float, sr: float, sf: float
                      ) -> np.ndarray:
    vv = np.asarray(v) * dt
    a_rise = (-np.expm1(-vv / sr)).tolist()
    a_fall = (-np.expm1(-vv / sf)).tolist()
    out = [0.0] * len(fz)
    x = fz[0]
    for i, f in enumerate(fz):
        x += (a_rise[i] if f > x else a_fall[i]) * (f - x)
        out[i] = x
    return np.array(out)


def transient_slip(slip: np.ndarray, speed_mps: np.ndarray, dt_s: float, sigma_m: float
                   ) -> np.ndarray:
    """The tire's transient slip [1]: the slip [1] through the lag σ / v [m, m/s]."""
    s = np.asarray(slip, dtype=np.float64)
    if sigma_m <= 0:
        return s.copy()
    v = np.maximum(np.asarray(speed_mps, dtype=np.float64), 0.5)
    a = -np.expm1(-v * dt_s / sigma_m)
    from scipy import signal

    if np.ptp(a) < 1e-12:
        out, _ = signal.lfilter([a[0]], [1.0, a[0] - 1.0], s, zi=[s[0] * (1.0 - a[0])])
        return np.asarray(out)
    out = [0.0] * s.size
    x = float(s[0])
    for i, (si, ai) in enumerate(zip(s.tolist(), a.tolist(), strict=True)):
        x += ai * (si - x)
        out[i] = x
    return np.array(out)


def fz_fb_lag(fb_n: np.ndarray, fz_n: np.ndarray, mu_shape: np.ndarray, speed_mps: np.ndarray,
              dt_s: float, *, bandwidth_hz: float = 25.0, sigma_max_m: float = 0.5,
              rise_step_m: float = 0.01, fall_step_m: float = 0.02) -> FzFbLag:
    """Fit the rise and fall relaxation lengths of ``F_B ≈ c μ̂ F_z,eff`` (module docstring).

    Parameters
    ----------
    fb_n, fz_n : ndarray
        Braking force and contact-patch wheel load over the window [N] (finite).
    mu_shape : ndarray
        The friction curve's μ at the transient slip [1] (ones: no slip term).
    speed_mps : ndarray
        Vehicle speed [m/s].
    dt_s : float
        Sample interval [s].
    """
    fb = np.asarray(fb_n, dtype=np.float64)
    fz = np.asarray(fz_n, dtype=np.float64)
    mu = np.asarray(mu_shape, dtype=np.float64)
    v = np.asarray(speed_mps, dtype=np.float64)
    if fb.size < 100 or not (np.isfinite(fb).all() and np.isfinite(fz).all()
                             and np.isfinite(mu).all() and np.isfinite(v).all()):
        return FzFbLag()
    rise = np.arange(0.0, sigma_max_m + 1e-12, rise_step_m)
    fall = np.arange(0.0, sigma_max_m + 1e-12, fall_step_m)
    rr, ff = np.meshgrid(rise, fall, indexing="ij")
    eff = effective_load(fz, v, dt_s, rr.ravel(), ff.ravel())
    x = eff * mu[:, None]
    xm = x - x.mean(axis=0)
    ym = fb - fb.mean()
    c = (xm * ym[:, None]).sum(axis=0) / (xm * xm).sum(axis=0)
    ssr = ((ym[:, None] - c * xm) ** 2).sum(axis=0).reshape(rr.shape)
    i, j = (int(x) for x in np.unravel_index(int(np.argmin(ssr)), ssr.shape))
    s_rise, h_rise = _refine(rise, ssr[:, j], i)
    s_fall, h_fall = _refine(fall, ssr[i, :], j)
    n_eff = max(2.0 * bandwidth_hz * fb.size * dt_s, 3.0)
    s2 = float(ssr[i, j]) / (n_eff - 3.0) if n_eff > 3.0 else math.nan
    v_mean = float(v.mean())

    def u(h: float) -> float:
        return math.sqrt(2.0 * s2 / h) / v_mean if h > 0 and math.isfinite(s2) else math.nan

    return FzFbLag(rise_s=s_rise / v_mean, fall_s=s_fall / v_mean, rise_u_s=u(h_rise),
                   fall_u_s=u(h_fall), sigma_rise_m=s_rise, sigma_fall_m=s_fall,
                   speed_mps=v_mean)


def _refine(x: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Parabola through the minimum and its neighbours: (abscissa, curvature d²y/dx²)."""
    if x.size < 3:
        return float(x[i]), math.nan
    k = min(max(i, 1), x.size - 2)
    y0, y1, y2 = y[k - 1], y[k], y[k + 1]
    h = float(x[1] - x[0])
    curv = (y0 - 2 * y1 + y2) / (h * h)
    if i in (0, x.size - 1) or curv <= 0:
        return float(x[i]), float(curv)
    off = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return float(x[k] + off * h), float(curv)
