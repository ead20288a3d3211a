"""The GNSS speed of a VBOX as a reference for the Correvit: its scale during braking, its latency
and its height effect, per run and across a campaign. Pure functions of arrays.

**The model.** Both instruments see the same car on one clock (the VBOX put on the Autobox's
by the trigger edge both record, :mod:`brake_campaign.process.speed.vbox_compare`). The raw
(uncalibrated) Correvit reads, at Autobox time ``t``,

    v_c(t) = k · (1 − c · Δh(t − L)) · v(t − L) + e_c(t),

``k`` its scale, ``L`` its latency [s], ``c`` the relative fall of its scale per metre its height
above the road rises [1/m], ``Δh`` that height less its static one (the processing's estimate
from the suspension travels, ``correvit_height_change_m``); the GNSS speed reads
``v_g(t) = v(t) + e_g(t)``, time-stamped at its epochs (the latency that the VBOX 3i
specification gives, 4 to 20 ms, is that of its real-time outputs, not of the logged samples).

**Per run** (:func:`correvit_against_gnss`): over the braking, from ``settle_s`` after the
trigger (the body's pitch transient, in which the roof antenna moves against the bumper, is
left out) until the GNSS speed falls below ``min_speed_mps``, ``L`` is searched on a grid
(``latency_range_s``, ``latency_step_s``) and refined by a parabola through the least squares
around the best; at each ``L`` the GNSS speed, linear between its samples, is shifted and
fitted by linear least squares: with the height change, ``v_c = k0 v + b v Δh + β Δh'`` (the
last term stands in for the antenna's own motion with the pitch that moves the height; ``c =
−b / k0``), else ``v_c = k v``. The scale reported is the latter's at that latency: the scale
*during braking*, ``k (1 − c Δh)`` over the window, which is what the braking distance sees;
``c`` and the scale at the static height need the height to vary within the run, and GNSS
noise and the antenna's pitch make ``c`` a weak estimate from one run (its uncertainty says
how weak). The standard
uncertainties are the fit's, from its residuals, with the information of the fewer of the GNSS
samples in the window and the residuals' effective independent samples (their lag-one
autocorrelation: the Correvit's coloured noise leaves far fewer than its 2 kHz samples); the
latency's from the curvature of the sum of squares.
What the fit cannot see is said by NaN: no latency where the window holds fewer than
``min_samples`` GNSS samples, no ``c`` without a height change that varies.

**Across a campaign** (:func:`pool_correvit_against_gnss`): each quantity is the
DerSimonian-Laird mean of the runs' (a between-run spread, the scale drifting from day to day,
widens the mean's uncertainty rather than being hidden), with its uncertainty and that spread.

The per-run figures are columns of the runs table (``correvit_scale_vs_gnss``,
``correvit_latency_vs_gnss_s``, ``correvit_height_vs_gnss_per_m`` and their ``_u``); a joint
estimate of the Correvit's constants takes them from there, or calls these functions itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from brake_campaign.process.random_effects import random_effects_mean


@dataclass(frozen=True)
class CorrevitVsGnss:
    """The raw Correvit against the GNSS speed over one run's braking.

    Attributes
    ----------
    scale, scale_u : float
        ``k`` [1] and its standard uncertainty.
    latency_s, latency_u_s : float
        ``L`` [s], positive for a Correvit behind the GNSS, and its standard uncertainty.
    height_per_m, height_per_m_u : float
        ``c`` [1/m] and its standard uncertainty; NaN without a height change.
    residual_mps : float
        Residual standard deviation of the fit [m/s].
    n_gnss : int
        GNSS samples in the window.
    window_s : tuple of float
        The window's start and end [s, Autobox clock].
    at_bound : bool
        The best latency lies at an end of the searched range (it is then not an estimate).
    """

    scale: float
    scale_u: float
    latency_s: float
    latency_u_s: float
    height_per_m: float
    height_per_m_u: float
    residual_mps: float
    n_gnss: int
    window_s: tuple[float, float]
    at_bound: bool = False


@dataclass(frozen=True)
class CorrevitGnssReference:
    """A campaign's Correvit constants against the VBOX: each the runs' random-effects mean,
    its standard uncertainty and the between-run standard deviation ``*_spread``; ``n_runs``
    the runs that gave each."""

    scale: float
    scale_u: float
    scale_spread: float
    latency_s: float
    latency_u_s: float
    latency_spread_s: float
    height_per_m: float
    height_per_m_u: float
    height_spread_per_m: float
    n_runs_scale: int
    n_runs_latency: int
    n_runs_height: int


NO_FIT = CorrevitVsGnss(math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan,
                        0, (math.nan, math.nan))


def correvit_against_gnss(
    time_s: np.ndarray, correvit_mps: np.ndarray, gnss_time_s: np.ndarray,
    gnss_mps: np.ndarray, *, t_trigger_s: float, height_change_m: np.ndarray | None = None,
    valid: np.ndarray | None = None, settle_s: float = 0.5, min_speed_mps: float = 3.0,
    latency_range_s: tuple[float, float] = (-0.03, 0.05), latency_step_s: float = 0.0005,
    min_samples: int = 20,
) -> CorrevitVsGnss:
    """The Correvit's scale, latency and height effect against the GNSS speed in one run.

    Parameters
    ----------
    time_s : ndarray
        The Autobox grid [s].
    correvit_mps : ndarray
        The raw Correvit speed on it [m/s] (NaN samples are left out).
    gnss_time_s : ndarray
        The GNSS samples' times on the Autobox clock [s], increasing.
    gnss_mps : ndarray
        The GNSS speed [m/s].
    t_trigger_s : float
        The trigger [s, Autobox clock].
    height_change_m : ndarray, optional
        The Correvit's height above the road less its static one, on ``time_s`` [m].
    valid : ndarray, optional
        The Correvit's valid bit on ``time_s``: samples at 0 (a dropout: the output reads 0
        or holds) are left out.
    settle_s : float
        The window starts this long after the trigger [s].
    min_speed_mps : float
        The window ends where the GNSS speed falls below it [m/s].
    latency_range_s : tuple of float
        The latencies searched [s].
    latency_step_s : float
        Their step [s].
    min_samples : int
        Fewest GNSS samples in the window for a fit.

    Returns
    -------
    CorrevitVsGnss
        :data:`NO_FIT` where the window holds too few samples.
    """
    t = np.asarray(time_s, dtype=np.float64)
    y = np.asarray(correvit_mps, dtype=np.float64)
    tg = np.asarray(gnss_time_s, dtype=np.float64)
    vg = np.asarray(gnss_mps, dtype=np.float64)
    t0 = t_trigger_s + settle_s
    slow = np.flatnonzero((tg > t0) & (vg < min_speed_mps))
    t1 = float(tg[slow[0]]) if slow.size else float(tg[-1])
    lo, hi = latency_range_s
    sel = (t >= t0 + max(hi, 0.0)) & (t <= t1 + min(lo, 0.0)) & np.isfinite(y)
    if valid is not None:
        sel &= np.asarray(valid) != 0
    n_gnss = int(np.count_nonzero((tg >= t0) & (tg <= t1)))
    if n_gnss < min_samples or np.count_nonzero(sel) < 3 * min_samples:
        return NO_FIT
    ts, ys = t[sel], y[sel]
    dh = None
    if height_change_m is not None:
        h = np.asarray(height_change_m, dtype=np.float64)
        if np.isfinite(h[sel]).all() and float(np.ptp(h[sel])) > 0:
            dh = h
    lags = np.arange(lo, hi + latency_step_s / 2, latency_step_s)
    sse = np.array([_fit(ts, ys, tg, vg, t, dh, lag)[0] for lag in lags])
    best = int(np.nanargmin(sse))
    at_bound = best in (0, lags.size - 1)
    lag, curvature = float(lags[best]), math.nan
    if not at_bound:
        s0, s1, s2 = sse[best - 1:best + 2]
        curvature = (s0 - 2 * s1 + s2) / latency_step_s**2
        if curvature > 0:
            lag -= latency_step_s * (s2 - s0) / (2 * (s0 - 2 * s1 + s2))
    total, coef, cov = _fit(ts, ys, tg, vg, t, None, lag)  # the scale during braking
    inflate = ys.size / min(n_gnss, _effective_samples(ys - coef[0] * np.interp(
        ts - lag, tg, vg)))
    sigma2 = total / max(ys.size - 1, 1)
    k = float(coef[0])
    k_u = math.sqrt(float(cov[0, 0]) * sigma2 * inflate)
    c, c_u = math.nan, math.nan
    if dh is not None:
        # v_c = k0 v + b v dh (+ the pitch's term): c = -b / k0, first-order propagation
        total_h, coef_h, cov_h = _fit(ts, ys, tg, vg, t, dh, lag)
        cov_h = cov_h * total_h / max(ys.size - coef_h.size, 1) * inflate
        k0, b = float(coef_h[0]), float(coef_h[1])
        c = -b / k0
        grad = np.array([b / k0**2, -1.0 / k0])
        c_u = math.sqrt(float(grad @ cov_h[:2, :2] @ grad))
    sigma2_lag = float(sse[best]) / max(ys.size - (1 if dh is None else 3), 1)
    lag_u = math.sqrt(2 * sigma2_lag * inflate / curvature) if curvature > 0 else math.nan
    return CorrevitVsGnss(
        scale=k, scale_u=k_u, latency_s=math.nan if at_bound else lag,
        latency_u_s=math.nan if at_bound else lag_u, height_per_m=c, height_per_m_u=c_u,
        residual_mps=math.sqrt(sigma2), n_gnss=n_gnss, window_s=(t0, t1), at_bound=at_bound)


def _effective_samples(resid: np.ndarray) -> float:
    """Independent samples' worth of residuals with the lag-one autocorrelation ``ρ`` they
    show, ``n (1 − ρ) / (1 + ρ)`` (at least 2): a Correvit's coloured noise is worth fewer."""
    r = resid - resid.mean()
    denom = float(r @ r)
    rho = float(r[1:] @ r[:-1]) / denom if denom > 0 else 0.0
    rho = min(max(rho, 0.0), 0.9999)
    return max(2.0, resid.size * (1 - rho) / (1 + rho))


def _fit(ts: np.ndarray, ys: np.ndarray, tg: np.ndarray, vg: np.ndarray, t: np.ndarray,
         dh: np.ndarray | None, lag: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Sum of squares, coefficients ``(k[, k c])`` and ``(XᵀX)⁻¹`` at one latency."""
    x = np.interp(ts - lag, tg, vg)
    if dh is None:
        cols = [x]
    else:
        h = np.interp(ts - lag, t, dh)
        # the antenna on the roof moves with the pitch that moves the Correvit's height: the
        # height's rate stands in for it (a nuisance term, its coefficient not reported)
        cols = [x, x * h, np.gradient(h, ts)]
    a = np.column_stack(cols)
    gram = a.T @ a
    coef = np.linalg.solve(gram, a.T @ ys)
    resid = ys - a @ coef
    return float(resid @ resid), coef, np.linalg.inv(gram)


def pool_correvit_against_gnss(runs: Sequence[CorrevitVsGnss]) -> CorrevitGnssReference:
    """A campaign's Correvit constants against the VBOX from its runs' fits (the module's
    pooling); NaN where no run gives a quantity."""
    def pooled(values: list[float], us: list[float]) -> tuple[float, float, float, int]:
        x, u = np.asarray(values, dtype=np.float64), np.asarray(us, dtype=np.float64)
        ok = np.isfinite(x) & np.isfinite(u) & (u > 0)
        if not ok.any():
            return math.nan, math.nan, math.nan, 0
        mean, mean_u, spread = random_effects_mean(x[ok], u[ok])
        return mean, mean_u, spread, int(ok.sum())

    k = pooled([r.scale for r in runs], [r.scale_u for r in runs])
    lag = pooled([r.latency_s for r in runs], [r.latency_u_s for r in runs])
    c = pooled([r.height_per_m for r in runs], [r.height_per_m_u for r in runs])
    return CorrevitGnssReference(
        scale=k[0], scale_u=k[1], scale_spread=k[2], latency_s=lag[0], latency_u_s=lag[1],
        latency_spread_s=lag[2], height_per_m=c[0], height_per_m_u=c[1],
        height_spread_per_m=c[2], n_runs_scale=k[3], n_runs_latency=lag[3], n_runs_height=c[3])


def reference_from_runs(runs_table) -> CorrevitGnssReference:
    """:func:`pool_correvit_against_gnss` of a runs table's ``correvit_*_vs_gnss`` columns."""
    def col(name: str) -> np.ndarray:
        if name not in runs_table.columns:
            return np.full(len(runs_table), np.nan)
        return np.asarray(runs_table[name], dtype=np.float64)

    fits = [CorrevitVsGnss(float(k), float(ku), float(lag), float(lu), float(c), float(cu),
                           math.nan, 0, (math.nan, math.nan))
            for k, ku, lag, lu, c, cu in zip(
                col("correvit_scale_vs_gnss"), col("correvit_scale_vs_gnss_u"),
                col("correvit_latency_vs_gnss_s"), col("correvit_latency_vs_gnss_u_s"),
                col("correvit_height_vs_gnss_per_m"), col("correvit_height_vs_gnss_per_m_u"),
                strict=True)]
    return pool_correvit_against_gnss(fits)
