"""How well the ABS phase pins a wheel's μ-slip peak: profile-likelihood intervals of the peak
slip λ* and of μ_max, per run and pooled over runs.

ABS keeps a wheel's slip close to where its controller thinks the peak is (0.07-0.29 in the
thesis's campaigns): the curve is measured on one side of its peak, or across it only briefly,
and beyond the peak its Burckhardt shape is flat. A least-squares λ* is then a number the data
do not give: it can land anywhere on the flat top (0.77-1.0 where the truth was 0.17, with
Δχ² below 0.5 from 0.3 to 1.0). This module says what the data do give.

**Profile of λ*.** With the peak fixed at λ*, Burckhardt's curve is
``μ = c1 [(1 − e^(−c2 λ)) − c2 e^(−c2 λ*) λ]`` (``c3 = c1 c2 e^(−c2 λ*)``): linear in c1, so
for every (λ*, c2) on a grid the best c1 and the residual sum of squares come in closed form
from a few sums. The profile is the least SSR over c2 at each λ*.
**Profile of μ_max**: the same grid with ``c1 = μ_max / h(λ*, c2)``, ``h`` the curve's value at
its peak per unit c1: again closed form for every μ_max.

**From SSR to Δχ².** The residuals of 500 Hz pairs low-passed at 25 Hz are far from
independent: ``Δχ² = (SSR − SSR_min) / (σ̂² τ)``, with ``σ̂² = SSR_min / (n − 3)`` and ``τ``
the residual's integrated autocorrelation time in samples (``1 + 2 Σ ρ_k`` up to the first
negative ρ_k): the number of pairs per independent one. The 95 % interval is where
``Δχ² ≤ 3.84``; where it runs into the grid's end the data do not bound the peak on that side,
and the bound is reported as missing (NaN), a lower bound only for λ* when it is the upper end.

**Pooled.** A campaign's runs of one wheel and one strategy share the tire and its peak slip
(each run keeps its own c1, c2: the friction level moves from run to run): their profiles add,
``Δχ²_pooled(λ*) = Σ_runs Δχ²_run(λ*)`` (:func:`pooled_interval`), from each run's profile on
the coarse grid :data:`POOLED_GRID` that the runs table carries.

Written by hand: profile likelihoods of a three-parameter curve on a grid are a few numpy
lines; statsmodels and scipy give Wald intervals, which a flat-topped curve makes meaningless.
The profile of μ_max, the least SSR over some 18,000 (λ*, c2) pairs for each of 201 values, is
one loop compiled by numba (cached on disk, as :mod:`brake_campaign.core.iir`'s filters)
rather than 3.6 million-element numpy temporaries: the same operations in the same order for
each pair, and a minimum is exact in any order, so the figures are the same to the last bit.
Only the pairs whose own least SSR lies within the interval's level can decide a point inside
the interval (:func:`mu_interval`): some 1,000 of the 15,000 on a simulated campaign's runs,
with the full minimum at the two points just outside; the interval's ends are again the same
bits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import NamedTuple

import numpy as np

#: the λ* grid of a run's profile [1]: fine where ABS keeps the slip, coarser towards lock
SLIP_GRID = np.concatenate([np.arange(0.02, 0.30, 0.0025), np.arange(0.30, 1.0001, 0.02)])
#: the c2 grid the profile minimises over [1]
C2_GRID = np.geomspace(2.0, 400.0, 120)
#: the λ* points a run's profile is kept at in the runs table, for the campaign's pooling [1]:
#: every 0.01 where ABS keeps the slip (a bracketed run's interval is ±0.01-0.02 wide), coarser
#: towards lock, where the profiles are flat
POOLED_GRID = (0.03, 0.04, *(round(0.05 + 0.01 * i, 2) for i in range(21)), 0.30, 0.40, 0.60,
               1.00)
#: Δχ² of a two-sided 95 % interval (one parameter)
CHI2_95 = 3.841
#: a curve's value at its peak per unit c1 on the (λ*, c2) grid [1]:
#: ``h = (1 − e^(−c2 λ*)) − c2 λ* e^(−c2 λ*)``, so that ``μ_max = c1 h``
_E = np.exp(-np.outer(SLIP_GRID, C2_GRID))
PEAK_PER_C1 = (1.0 - _E) - C2_GRID[None, :] * SLIP_GRID[:, None] * _E
del _E


def profile_column(wheel: str, slip: float) -> str:
    """The runs-table column of a wheel's profile Δχ² at a grid slip, e.g.
    ``slip_opt_dchi2_fl_0p12`` [1]."""
    return f"slip_opt_dchi2_{wheel}_{slip:.2f}".replace(".", "p")


@dataclass(frozen=True)
class PeakProfile:
    """The 95 % profile intervals of one run's peak (NaN where the data do not bound it).

    ``slip_lo``/``slip_hi`` [1], ``mu_lo``/``mu_hi`` [1]; ``dchi2`` the profile Δχ² at
    :data:`POOLED_GRID`; ``tau`` the residual's integrated autocorrelation time [samples];
    ``bracketed`` whether the interval of λ* is closed on both sides.
    """

    slip_lo: float = math.nan
    slip_hi: float = math.nan
    mu_lo: float = math.nan
    mu_hi: float = math.nan
    dchi2: tuple[float, ...] = ()
    tau: float = math.nan

    @property
    def bracketed(self) -> bool:
        """Both ends of λ*'s interval inside the grid."""
        return math.isfinite(self.slip_lo) and math.isfinite(self.slip_hi)


def integrated_autocorrelation(residual: np.ndarray) -> float:
    """``1 + 2 Σ ρ_k`` up to the first non-positive autocorrelation ρ_k [samples]."""
    r = np.asarray(residual, dtype=np.float64)
    r = r - r.mean()
    n = r.size
    if n < 4 or float(r @ r) <= 0:
        return 1.0
    spec = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(spec * np.conj(spec))[:n] / float(r @ r)
    neg = np.flatnonzero(acf[1:] <= 0)
    stop = int(neg[0]) + 1 if neg.size else n
    return float(1.0 + 2.0 * np.sum(acf[1:stop]))


def _interval(grid: np.ndarray, dchi2: np.ndarray, level: float) -> tuple[float, float]:
    """The ends of ``{x: Δχ²(x) ≤ level}`` on a grid, linearly interpolated; NaN where the set
    reaches the grid's end on that side."""
    inside = np.flatnonzero(dchi2 <= level)
    if inside.size == 0:
        return math.nan, math.nan
    i, j = int(inside[0]), int(inside[-1])

    def cross(a: int, b: int) -> float:
        ya, yb = dchi2[a] - level, dchi2[b] - level
        return float(grid[a] + (grid[b] - grid[a]) * ya / (ya - yb)) if ya != yb else \
            float(grid[b])

    lo = math.nan if i == 0 else cross(i - 1, i)
    hi = math.nan if j == grid.size - 1 else cross(j, j + 1)
    return lo, hi


def peak_profile(slip: np.ndarray, mu: np.ndarray, *, max_points: int = 800) -> PeakProfile:
    """Profile-likelihood intervals of λ* and μ_max from (slip, μ) pairs [1] in time order.

    The pairs the Burckhardt fit uses (slip in [0, 1], finite; at most ``max_points``, evenly
    spaced). Empty where fewer than 50 pairs.
    """
    s = np.asarray(slip, dtype=np.float64)
    y = np.asarray(mu, dtype=np.float64)
    ok = np.isfinite(s) & np.isfinite(y) & (s >= 0.0) & (s <= 1.0)
    s, y = s[ok], y[ok]
    if s.size < 50 or np.ptp(s) < 0.02:
        return PeakProfile()
    if s.size > max_points:
        idx = np.linspace(0, s.size - 1, max_points).astype(np.int64)
        s, y = s[idx], y[idx]
    n = s.size
    a, b, gy, gg, yy, c1, ssr = pair_sums(s, y)
    j_best = np.argmin(ssr, axis=1)
    prof = ssr[np.arange(SLIP_GRID.size), j_best]
    i0 = int(np.argmin(prof))
    ssr_min = float(prof[i0])
    if not math.isfinite(ssr_min):
        return PeakProfile()
    j0 = int(j_best[i0])
    fit = c1[i0, j0] * (a[:, j0] - b[i0, j0] * s)
    tau = integrated_autocorrelation(y - fit)
    scale = max(ssr_min, 1e-30) / max(n - 3, 1) * tau
    dchi2 = (prof - ssr_min) / scale
    fine = np.linspace(SLIP_GRID[0], SLIP_GRID[-1], 8000)
    slip_lo, slip_hi = _interval(fine, _hermite(SLIP_GRID, dchi2, fine), CHI2_95)
    h = PEAK_PER_C1
    mu_best = float(c1[i0, j0] * h[i0, j0])
    finite = np.isfinite(ssr) & (h > 0)
    grid = mu_best + np.linspace(-0.25, 0.25, 201) * max(abs(mu_best), 0.1)
    mu_lo, mu_hi = mu_interval(grid, h[finite], gy[finite], gg[finite], yy, ssr[finite],
                               ssr_min, scale)
    at = np.interp(np.asarray(POOLED_GRID), SLIP_GRID, dchi2)
    return PeakProfile(slip_lo, slip_hi, mu_lo, mu_hi, tuple(float(x) for x in at), tau)


class PairSums(NamedTuple):
    """One run's least-squares sums on the (λ*, c2) grid (module docs) [1]: ``a`` the shape's
    first term ``1 − e^(−c2 λ)`` per pair of the run and c2, ``b`` its slope
    ``c2 e^(−c2 λ*)`` per (λ*, c2), ``gy`` and ``gg`` the shape's products with μ and with
    itself, ``yy`` the sum of μ², ``c1`` the best c1 and ``ssr`` its residual sum of squares
    per (λ*, c2) (inf where that c1 is not positive)."""

    a: np.ndarray
    b: np.ndarray
    gy: np.ndarray
    gg: np.ndarray
    yy: float
    c1: np.ndarray
    ssr: np.ndarray


def pair_sums(s: np.ndarray, y: np.ndarray) -> PairSums:
    """The sums of :class:`PairSums` from the run's slips ``s`` and friction coefficients
    ``y`` [1] (the pairs :func:`peak_profile` keeps)."""
    a = 1.0 - np.exp(-np.outer(s, C2_GRID))             # (n, c2)
    ay, aa, a_s = a.T @ y, np.einsum("ij,ij->j", a, a), a.T @ s
    sy, ss, yy = float(s @ y), float(s @ s), float(y @ y)
    # b(λ*, c2) = c2 exp(−c2 λ*): the shape g = a − b s
    b = C2_GRID[None, :] * np.exp(-np.outer(SLIP_GRID, C2_GRID))   # (λ*, c2)
    gy = ay[None, :] - b * sy
    gg = aa[None, :] - 2.0 * b * a_s[None, :] + b * b * ss
    with np.errstate(divide="ignore", invalid="ignore"):
        c1 = gy / gg
        ssr = np.where((c1 > 0) & (gg > 0), yy - gy * c1, np.inf)
    return PairSums(a, b, gy, gg, yy, c1, ssr)


def mu_interval(mu_max: np.ndarray, h: np.ndarray, gy: np.ndarray, gg: np.ndarray, yy: float,
                ssr: np.ndarray, ssr_min: float, scale: float) -> tuple[float, float]:
    """The 95 % interval of μ_max [1] on the grid ``mu_max``: the ends of
    ``_interval(mu_max, (mu_profile(...) − ssr_min) / scale, CHI2_95)`` to the last bit, from
    the pairs that can reach the interval only.

    ``ssr`` is each pair's least SSR over c1 (``yy − gy²/gg``): no μ_max makes a pair's SSR
    smaller, so a pair whose ``ssr`` lies above the interval's SSR level (with a margin far
    above the rounding of either expression) decides no grid point inside the interval; the
    minimum over the other pairs is then exact there, and outside it is above the level, as
    the full minimum. The full minimum is needed at the two points just outside the interval,
    for the linear crossing. Where the SSR could overflow (and a pair give NaN), every pair is
    used, as in :func:`mu_profile`.
    """
    grid = np.asarray(mu_max, dtype=np.float64)
    if h.size == 0 or not np.isfinite(scale):
        return _interval(grid, (mu_profile(grid, h, gy, gg, yy) - ssr_min) / scale, CHI2_95)
    q_max = float(np.max(np.abs(grid))) / h
    size = abs(yy) + 2.0 * q_max * np.abs(gy) + q_max * q_max * gg + np.abs(gy * (gy / gg))
    if not (np.isfinite(size).all() and float(size.max()) < 1e300):
        return _interval(grid, (mu_profile(grid, h, gy, gg, yy) - ssr_min) / scale, CHI2_95)
    level_ssr = ssr_min + CHI2_95 * scale
    level_ssr += 1e-12 * (abs(ssr_min) + CHI2_95 * abs(scale))
    near = ssr - 1e-12 * size <= level_ssr
    if not near.any():
        return math.nan, math.nan
    dchi2 = (mu_profile(grid, h[near], gy[near], gg[near], yy) - ssr_min) / scale
    inside = np.flatnonzero(dchi2 <= CHI2_95)
    if inside.size == 0:
        return math.nan, math.nan
    ends = [k for k in (int(inside[0]) - 1, int(inside[-1]) + 1) if 0 <= k < grid.size]
    dchi2[ends] = (mu_profile(grid[ends], h, gy, gg, yy) - ssr_min) / scale
    return _interval(grid, dchi2, CHI2_95)


def mu_profile(mu_max: np.ndarray, h: np.ndarray, gy: np.ndarray, gg: np.ndarray, yy: float
               ) -> np.ndarray:
    """The least SSR over the (λ*, c2) pairs for each μ_max [1]: with ``c1 = μ_max / h`` the
    SSR of a pair is ``yy − 2 c1 gy + c1² gg`` (``h``, ``gy``, ``gg`` one value per pair, finite,
    ``h > 0``); NaN where a pair's SSR is NaN, as :func:`numpy.min`."""
    grid = np.ascontiguousarray(mu_max, dtype=np.float64)
    hh = np.ascontiguousarray(h, dtype=np.float64)
    if hh.size == 0:                 # numpy's error for a minimum over nothing
        return np.min(np.empty((grid.size, 0)), axis=1)
    out = np.empty(grid.size)
    _compiled_mu_profile()(grid, hh, np.ascontiguousarray(gy, dtype=np.float64),
                           np.ascontiguousarray(gg, dtype=np.float64), float(yy), out)
    return out


@cache
def _compiled_mu_profile() -> Callable[..., None]:
    """:func:`_mu_profile_kernel` compiled (and cached on disk) by numba, imported at the
    first call as :mod:`brake_campaign.core.iir` does."""
    # start-up: +140 ms CPU if at the top (numba's import, median of 5 fresh processes)
    from numba import njit

    return njit(cache=True, nogil=True)(_mu_profile_kernel)


def _mu_profile_kernel(grid: np.ndarray, hh: np.ndarray, gy: np.ndarray, gg: np.ndarray,
                       yy: float, out: np.ndarray) -> None:
    # per pair the operations of yy - 2.0 * q * gy + q * q * gg, in numpy's order
    for i in range(grid.size):
        g = grid[i]
        best = np.inf
        for j in range(hh.size):
            q = g / hh[j]
            v = (yy - (2.0 * q) * gy[j]) + (q * q) * gg[j]
            if v != v:
                best = np.nan
                break
            if v < best:
                best = v
        out[i] = best


@dataclass(frozen=True)
class PooledPeak:
    """The pooled λ* of several runs [1] with its 95 % interval (NaN ends: not bounded)."""

    slip_opt: float = math.nan
    slip_lo: float = math.nan
    slip_hi: float = math.nan
    runs: int = 0


def pooled_interval(profiles: np.ndarray) -> PooledPeak:
    """λ* and its 95 % interval from the runs' Δχ² profiles on :data:`POOLED_GRID` (one row per
    run; rows holding a NaN are left out): the profiles add."""
    p = np.asarray(profiles, dtype=np.float64)
    p = p[np.isfinite(p).all(axis=1)] if p.ndim == 2 else np.empty((0, len(POOLED_GRID)))
    if p.shape[0] == 0:
        return PooledPeak()
    total = p.sum(axis=0)
    grid = np.asarray(POOLED_GRID)
    fine = np.linspace(grid[0], grid[-1], 4000)
    curve = _hermite(grid, total, fine)
    i = int(np.argmin(curve))
    d = curve - curve[i]
    lo, hi = _interval(fine, d, CHI2_95)
    return PooledPeak(float(fine[i]), lo, hi, int(p.shape[0]))


def _hermite(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Monotone cubic Hermite interpolation (Fritsch-Carlson) of ``y(x)`` at ``at``: smooth
    between the grid's points, where a straight line would make a profile's minimum a kink
    on a grid point and its interval too narrow, and without overshoot (a profile stays
    non-negative)."""
    h = np.diff(x)
    delta = np.diff(y) / h
    m = np.zeros(x.size)
    m[0], m[-1] = delta[0], delta[-1]
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    same = delta[:-1] * delta[1:] > 0              # a local extremum gets a flat tangent
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    m[1:-1] = np.where(same, harmonic, 0.0)
    k = np.clip(np.searchsorted(x, at) - 1, 0, x.size - 2)
    t = (at - x[k]) / h[k]
    h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
    h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
    return h00 * y[k] + h10 * h[k] * m[k] + h01 * y[k + 1] + h11 * h[k] * m[k + 1]
