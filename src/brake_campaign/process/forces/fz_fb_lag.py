"""The delay of the braking force behind the wheel load ([Thesis]_, 2.3.2), per direction.

A changed wheel load must first deform the tread before it changes the braking force; a lifted
wheel loses its force at once. The model: the braking force is the friction curve's μ at the
tire's transient slip times an *effective* load that follows the wheel load through a
first-order lag whose time constant is a length over the speed (the tire's relaxation length,
Pacejka 2006, 7.2), one length for a rising and one for a falling load::

    dF_z,eff/dt = (F_z − F_z,eff) v / σ_rise    while F_z > F_z,eff
    dF_z,eff/dt = (F_z − F_z,eff) v / σ_fall    while F_z < F_z,eff

discretised exactly for an input held over each sample (``a = 1 − exp(−v Δt / σ)``), so that
the lag does not depend on the sample rate it is computed at.

Method: a grid search of (σ_rise, σ_fall) (coarse over the whole range, then fine around the
coarse minimum) minimising the squared residual of
``F_B ≈ F_z,eff (c μ̂(κ') + d dκ'/dt) + e`` (``c``, ``d``, ``e`` by least squares for each pair:
the friction curve at the transient slip, the carcass damping proportional to the slip's rate),
refined by a parabola per direction. The lags reported are ``σ / v̄`` over the window's mean
speed.

How well the window knows them:

* **Profile limits.** The SSR over the grid, minimised over the other direction, is each
  length's profile; ``Δχ² = (SSR − SSR_min) / (σ̂² τ)`` with ``σ̂² = SSR_min / (n − 5)`` and
  ``τ`` the best fit's residual's integrated autocorrelation time (the residual is coloured at
  the ABS frequency; :func:`~brake_campaign.process.forces.peak_profile
  .integrated_autocorrelation`). The 95 % interval is ``Δχ² ≤ 3.84``; a length whose minimum
  sits at its bound 0 gets the one-sided 95 % upper limit (``Δχ² ≤ 2.71``) and 0 as its lower
  end: the data say it is short, not that it is exactly zero.
* **Uncertainties from the profile.** A length's standard uncertainty is the larger of its
  profile interval's half-widths over 1.96 (one-sided at the bound 0: the upper limit over
  1.645); that of ``rise − fall`` the same of the profile of the difference, the SSR on both grids
  minimised along each line ``σ_rise − σ_fall = d``. NaN where the grid (to ``sigma_max_m``)
  does not reach a limit: the data bound the length on one side only, and the lag is a bound
  (and so is the difference, whose grid the open length cuts off).
  The profile's ``τ`` counts the residual's correlation; the fit's windows hold two to five
  blocks of three ABS cycles, too few for a block bootstrap's variance (with two blocks a
  resample has three distinct values; on simulated campaigns its standard deviations covered
  the truth in 25-83 % of the runs where the profile's intervals covered 92-100 %).
* **Block bootstrap.** Where the window holds at least :data:`BOOTSTRAP_MIN_BLOCKS` circular
  moving blocks of at least three ABS cycles (:data:`BOOTSTRAP_CYCLES`; the residual's
  structure is the cycle's), the fit is repeated on :data:`BOOTSTRAP_SAMPLES` resamples of the
  blocks' sums of both grids (no new effective loads; a resample whose minimum lies off the
  fine grid takes the coarse grid's): an uncertainty below the bootstrap's standard deviation
  is raised to it. The generator is seeded, so a run gives the same figures every time.
  Uncertainties are never below the fine grid's resolution ``step / √12 / v̄``.

The effective loads of the grid's pairs are one recursion per pair over the samples, a loop
no numpy or scipy function does (the lag switches with the sign of the input's step): it is
compiled by numba (cached on disk, as :mod:`brake_campaign.core.iir`'s filters) and does the
same floating-point operations in the same order as the numpy loop it replaced, so the lags
are the same to the last bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from brake_campaign.core import iir
from brake_campaign.process.forces.peak_profile import integrated_autocorrelation

#: a bootstrap block spans at least this many ABS cycles
BOOTSTRAP_CYCLES = 3
#: resamples of the block bootstrap
BOOTSTRAP_SAMPLES = 200
#: fewest blocks a window must hold for the block bootstrap (Hall, Horowitz & Jing 1995,
#: Biometrika 82, 561: its variance estimate needs many blocks; with a handful it is biased low)
BOOTSTRAP_MIN_BLOCKS = 10
#: normal quantiles of a two-sided and a one-sided 95 % interval
Z95_TWO_SIDED = 1.959964
Z95_ONE_SIDED = 1.644854
#: Δχ² of a one-sided 95 % limit
CHI2_95_ONE_SIDED = 2.706


@dataclass(frozen=True)
class FzFbLag:
    """Rise and fall lags [s], their uncertainties [s], the lengths [m] and the mean speed.

    ``*_lo_s`` / ``*_hi_s`` the profile's 95 % limits (``lo`` 0 and ``hi`` one-sided where the
    length sits at its bound 0; NaN where the grid does not reach the limit); ``*_u_s`` and
    ``diff_u_s`` (of ``rise − fall``) the profile's standard uncertainties, raised to the block
    bootstrap's where it runs (NaN where the profile is open on a side); ``blocks`` the
    bootstrap's blocks per resample (0 where the window holds too few).
    """

    rise_s: float = math.nan
    fall_s: float = math.nan
    rise_u_s: float = math.nan
    fall_u_s: float = math.nan
    sigma_rise_m: float = math.nan
    sigma_fall_m: float = math.nan
    speed_mps: float = math.nan
    rise_lo_s: float = math.nan
    rise_hi_s: float = math.nan
    fall_lo_s: float = math.nan
    fall_hi_s: float = math.nan
    diff_u_s: float = math.nan
    blocks: int = 0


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
    a_rise = -np.expm1(-np.outer(v * dt_s, 1.0 / sr))     # 1 - exp(-v dt / sigma)
    a_fall = -np.expm1(-np.outer(v * dt_s, 1.0 / sf))
    if fz.size:
        _compiled_lag()(fz, a_rise, a_fall, out)
    return out


@cache
def _compiled_lag() -> Callable[..., None]:
    """:func:`_lag_kernel` compiled (and cached on disk) by numba, imported at the first
    call as :mod:`brake_campaign.core.iir` does."""
    # start-up: +140 ms CPU if at the top (numba's import, median of 5 fresh processes)
    from numba import njit

    return njit(cache=True, nogil=True)(_lag_kernel)


def _lag_kernel(fz: np.ndarray, a_rise: np.ndarray, a_fall: np.ndarray, out: np.ndarray
                ) -> None:
    """``out[i, j]``: the effective load of pair ``j`` after sample ``i``, from ``fz[0]``;
    per sample ``x += a (f - x)``, ``a`` the rise or the fall coefficient as ``f > x``."""
    n, m = a_rise.shape
    x = np.empty(m)
    for j in range(m):
        x[j] = fz[0]
    for i in range(n):
        f = fz[i]
        for j in range(m):
            xj = x[j]
            a = a_rise[i, j] if f > xj else a_fall[i, j]
            xj = xj + a * (f - xj)
            x[j] = xj
            out[i, j] = xj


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
    if np.ptp(a) < 1e-12:  # scipy.signal.lfilter's loop, by core.iir (no scipy import)
        return iir.lfilter([a[0]], [1.0, a[0] - 1.0], s, zi=[s[0] * (1.0 - a[0])])[0]
    out = [0.0] * s.size
    x = float(s[0])
    for i, (si, ai) in enumerate(zip(s.tolist(), a.tolist(), strict=True)):
        x += ai * (si - x)
        out[i] = x
    return np.array(out)


def fz_fb_lag(fb_n: np.ndarray, fz_n: np.ndarray, mu_shape: np.ndarray, speed_mps: np.ndarray,
              dt_s: float, *, slip_rate_ps: np.ndarray | None = None,
              sigma_max_m: float = 1.0, rise_step_m: float = 0.01, fall_step_m: float = 0.02,
              abs_period_s: float = math.nan, seed: int = 0) -> FzFbLag:
    """Fit the rise and fall relaxation lengths of ``F_B ≈ F_z,eff (c μ̂ + d dκ'/dt) + e``
    (module docstring), with their profile limits and block-bootstrap uncertainties.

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
    slip_rate_ps : ndarray, optional
        The transient slip's rate dκ'/dt [1/s]: the carcass damping's force, proportional to
        it and to the load, is fitted alongside (without it the slip swings of the ABS, a
        quarter period ahead of the slip, pass for a lag of the load).
    abs_period_s : float
        One ABS cycle [s]: a bootstrap block spans :data:`BOOTSTRAP_CYCLES` of them (the
        thesis's 8.8 Hz where unknown).
    seed : int
        Seed of the bootstrap's generator.
    """
    fb = np.asarray(fb_n, dtype=np.float64)
    fz = np.asarray(fz_n, dtype=np.float64)
    mu = np.asarray(mu_shape, dtype=np.float64)
    v = np.asarray(speed_mps, dtype=np.float64)
    rate = (np.zeros(fb.size) if slip_rate_ps is None
            else np.asarray(slip_rate_ps, dtype=np.float64))
    if fb.size < 100 or not (np.isfinite(fb).all() and np.isfinite(fz).all()
                             and np.isfinite(mu).all() and np.isfinite(v).all()
                             and np.isfinite(rate).all()):
        return FzFbLag()

    def regressors(rise: np.ndarray, fall: np.ndarray) -> list[np.ndarray]:
        rr, ff = np.meshgrid(rise, fall, indexing="ij")
        eff = effective_load(fz, v, dt_s, rr.ravel(), ff.ravel())
        out = [eff * mu[:, None]]
        if slip_rate_ps is not None:
            out.append(eff * rate[:, None])
        return out

    # coarse (four steps) over the whole range, then fine around the coarse minimum
    coarse_r = np.arange(0.0, sigma_max_m + 1e-12, COARSE * rise_step_m)
    coarse_f = np.arange(0.0, sigma_max_m + 1e-12, COARSE * fall_step_m)
    ssr_c = _ssr(_block_sums(regressors(coarse_r, coarse_f), fb, fb.size, 1)[:, :, 0]
                 ).reshape(coarse_r.size, coarse_f.size)
    i, j = (int(x) for x in np.unravel_index(int(np.argmin(ssr_c)), ssr_c.shape))
    rise = _around(coarse_r[i], rise_step_m, sigma_max_m)
    fall = _around(coarse_f[j], fall_step_m, sigma_max_m)
    per_sample = _block_sums(regressors(rise, fall), fb, 1, fb.size)   # (q, columns, n)
    total = per_sample.sum(axis=2)
    ssr = _ssr(total).reshape(rise.size, fall.size)
    i, j = (int(x) for x in np.unravel_index(int(np.argmin(ssr)), ssr.shape))
    s_rise, _ = _refine(rise, ssr[:, j], i)
    s_fall, _ = _refine(fall, ssr[i, :], j)
    v_mean = float(v.mean())
    # profile limits: the fine grid where it reaches, the coarse beyond
    n_par = 5 if slip_rate_ps is not None else 4
    tau = _best_residual_tau(fb, fz, mu, rate if slip_rate_ps is not None else None, v, dt_s,
                             s_rise, s_fall)
    scale = max(float(ssr[i, j]), 1e-30) / max(fb.size - n_par, 1) * tau
    limits = []
    for fine_x, fine_p, coarse_x, coarse_p in ((rise, ssr.min(axis=1), coarse_r,
                                                 ssr_c.min(axis=1)),
                                                (fall, ssr.min(axis=0), coarse_f,
                                                 ssr_c.min(axis=0))):
        keep = (coarse_x < fine_x[0] - 1e-12) | (coarse_x > fine_x[-1] + 1e-12)
        x = np.concatenate((fine_x, coarse_x[keep]))
        prof = np.concatenate((fine_p, coarse_p[keep]))
        order = np.argsort(x)
        limits.append(_profile_limits(x[order], (prof[order] - float(ssr[i, j])) / scale))
    d_lo, d_hi = _difference_limits(((rise, fall, ssr), (coarse_r, coarse_f, ssr_c)),
                                    float(ssr[i, j]), scale)
    floor = np.array([rise_step_m, fall_step_m]) / math.sqrt(12.0)
    u_rise, u_fall = (max(_profile_u(est, *lim), fl) / v_mean
                      for est, lim, fl in zip((s_rise, s_fall), limits, floor, strict=True))
    d_hat = s_rise - s_fall
    u_diff = max(max(d_hi - d_hat, d_hat - d_lo) / Z95_TWO_SIDED, float(np.hypot(*floor))) \
        / v_mean
    if not (math.isfinite(u_rise) and math.isfinite(u_fall)):
        u_diff = math.nan              # the grid's end would bound the difference, not the data
    # block bootstrap over blocks of three ABS cycles, where the window holds enough of them
    period = abs_period_s if math.isfinite(abs_period_s) and abs_period_s > 0 else 1 / 8.8
    block = max(int(math.ceil(BOOTSTRAP_CYCLES * period / dt_s)), 1)
    blocks = int(math.ceil(fb.size / block))
    if blocks >= BOOTSTRAP_MIN_BLOCKS:
        coarse_sums = _block_sums(regressors(coarse_r, coarse_f), fb, 1, fb.size)
        boot = _bootstrap(per_sample, rise, fall, coarse_sums, coarse_r, coarse_f, block, seed)
        sd = boot.std(axis=0, ddof=1) / v_mean
        u_rise, u_fall = max(u_rise, float(sd[0])), max(u_fall, float(sd[1]))
        u_diff = max(u_diff, float(np.std(boot[:, 0] - boot[:, 1], ddof=1)) / v_mean)
    else:
        blocks = 0
    (r_lo, r_hi), (f_lo, f_hi) = limits
    return FzFbLag(rise_s=s_rise / v_mean, fall_s=s_fall / v_mean, rise_u_s=u_rise,
                   fall_u_s=u_fall, sigma_rise_m=s_rise, sigma_fall_m=s_fall,
                   speed_mps=v_mean, rise_lo_s=r_lo / v_mean, rise_hi_s=r_hi / v_mean,
                   fall_lo_s=f_lo / v_mean, fall_hi_s=f_hi / v_mean, diff_u_s=u_diff,
                   blocks=blocks)


def _best_residual_tau(fb: np.ndarray, fz: np.ndarray, mu: np.ndarray,
                       rate: np.ndarray | None, v: np.ndarray, dt_s: float, s_rise: float,
                       s_fall: float) -> float:
    """The integrated autocorrelation time of the best fit's residual [samples]."""
    eff = effective_load(fz, v, dt_s, np.array([s_rise]), np.array([s_fall]))[:, 0]
    cols = [eff * mu] + ([eff * rate] if rate is not None else []) + [np.ones(fb.size)]
    x = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(x, fb, rcond=None)
    return integrated_autocorrelation(fb - x @ coef)


def _profile_u(estimate: float, lo: float, hi: float) -> float:
    """A standard uncertainty [m] from a 95 % profile interval: the larger of its two
    half-widths about the estimate over 1.96 (so that ±1.96 u holds the interval, which a
    likelihood over a lag is seldom symmetric about), the one-sided upper limit over 1.645
    where the estimate sits at the bound 0; NaN where the interval is open."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return math.nan
    if estimate <= 1e-12:
        return hi / Z95_ONE_SIDED
    return max(hi - estimate, estimate - lo) / Z95_TWO_SIDED


def _difference_limits(grids: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...],
                       ssr_min: float, scale: float) -> tuple[float, float]:
    """The 95 % profile interval of ``σ_rise − σ_fall`` [m] from the SSR on grids of the two
    lengths (each ``(rise, fall, ssr)``): the least Δχ² along each value of the difference;
    NaN ends where the set reaches the grids' range."""
    d = np.concatenate([np.subtract.outer(r, f).ravel() for r, f, _ in grids])
    chi = np.concatenate([(np.asarray(q).ravel() - ssr_min) / scale for _, _, q in grids])
    key = np.round(d, 9)
    values, inverse = np.unique(key, return_inverse=True)
    prof = np.full(values.size, np.inf)
    np.minimum.at(prof, inverse, chi)
    inside = np.flatnonzero(prof <= 3.841)
    if inside.size == 0:
        return math.nan, math.nan
    a, b = int(inside[0]), int(inside[-1])
    lo = math.nan if a == 0 else float(values[a - 1] + (values[a] - values[a - 1])
                                       * (prof[a - 1] - 3.841) / (prof[a - 1] - prof[a]))
    hi = math.nan if b == values.size - 1 else float(
        values[b] + (values[b + 1] - values[b]) * (3.841 - prof[b]) / (prof[b + 1] - prof[b]))
    return lo, hi


def _profile_limits(x: np.ndarray, dchi2: np.ndarray) -> tuple[float, float]:
    """95 % limits of a length from its profile Δχ² on a grid starting at the bound 0: two-sided
    where the minimum lies inside, ``(0, one-sided upper)`` where it sits at 0; NaN where the
    grid does not reach the limit."""
    i = int(np.argmin(dchi2))
    at_bound = i == 0 and x[0] <= 1e-12
    level = CHI2_95_ONE_SIDED if at_bound else 3.841

    def cross(a: int, b: int) -> float:
        ya, yb = dchi2[a] - level, dchi2[b] - level
        return float(x[a] + (x[b] - x[a]) * ya / (ya - yb)) if ya != yb else float(x[b])

    above = np.flatnonzero(dchi2[i:] > level)
    hi = cross(i + int(above[0]) - 1, i + int(above[0])) if above.size else math.nan
    if at_bound:
        return 0.0, hi
    below = np.flatnonzero(dchi2[:i] > level)
    # the grid starts at the bound 0: a profile below the level all the way down includes it
    lo = cross(int(below[-1]), int(below[-1]) + 1) if below.size else float(x[0])
    return lo, hi


def _bootstrap(per_sample: np.ndarray, rise: np.ndarray, fall: np.ndarray,
               coarse_sums: np.ndarray, coarse_r: np.ndarray, coarse_f: np.ndarray,
               block: int, seed: int) -> np.ndarray:
    """Circular moving-block bootstrap of the fit: (resamples, 2) lengths [m]; the same blocks
    summed on the fine and on the coarse grid, the coarse grid's estimate where a resample's
    minimum lies off the fine grid (which would hold it at its edge)."""
    n = per_sample.shape[2]
    k = int(math.ceil(n / block))
    rng = np.random.default_rng(seed)
    starts = rng.integers(0, n, size=(BOOTSTRAP_SAMPLES, k))

    def resampled(sums: np.ndarray) -> np.ndarray:
        q, cols, _ = sums.shape
        wrap = np.concatenate((sums, sums[:, :, :block]), axis=2)
        prefix = np.concatenate((np.zeros((q, cols, 1)), np.cumsum(wrap, axis=2)), axis=2)
        return _ssr((prefix[:, :, starts + block] - prefix[:, :, starts]).sum(axis=3)).T

    ssr = resampled(per_sample).reshape(BOOTSTRAP_SAMPLES, rise.size, fall.size)
    ssr_c = resampled(coarse_sums).reshape(BOOTSTRAP_SAMPLES, coarse_r.size, coarse_f.size)
    out = np.empty((BOOTSTRAP_SAMPLES, 2))
    for b in range(BOOTSTRAP_SAMPLES):
        ic, jc = (int(x) for x in np.unravel_index(int(np.argmin(ssr_c[b])), ssr_c[b].shape))
        ib, jb = (int(x) for x in np.unravel_index(int(np.argmin(ssr[b])), ssr[b].shape))
        on_fine = (rise[0] - 1e-12 <= coarse_r[ic] <= rise[-1] + 1e-12
                   and fall[0] - 1e-12 <= coarse_f[jc] <= fall[-1] + 1e-12)
        if on_fine:
            out[b] = (_refine(rise, ssr[b][:, jb], ib)[0], _refine(fall, ssr[b][ib, :], jb)[0])
        else:
            out[b] = (_refine(coarse_r, ssr_c[b][:, jc], ic)[0],
                      _refine(coarse_f, ssr_c[b][ic, :], jc)[0])
    return out


#: the coarse grid's step in fine steps
COARSE = 4


#: how far the fine grid reaches either side of the coarse minimum [m]: room for the
#: bootstrap's estimates, which must not be held at its edge
FINE_REACH_M = 0.12


def _around(x: float, step: float, top: float) -> np.ndarray:
    """The fine grid within :data:`FINE_REACH_M` either side of ``x``, inside ``[0, top]``."""
    reach = max(FINE_REACH_M, COARSE * step)
    lo = max(0.0, x - reach)
    hi = min(top, x + reach)
    return np.arange(lo, hi + 1e-12, step)


def _block_sums(regressors: list[np.ndarray], y: np.ndarray, n_block: int, k: int
                ) -> np.ndarray:
    """The sums a least-squares fit needs, per grid column and block of ``n_block`` samples:
    shape (quantities, columns, blocks); the quantities are those :func:`_ssr` reads."""
    m = n_block * k
    xs = [x[:m].reshape(k, n_block, -1) for x in regressors]
    yb = y[:m].reshape(k, n_block)
    g = xs[0].shape[2]
    out = [np.broadcast_to(np.full(k, float(n_block)), (g, k)),
           np.broadcast_to(yb.sum(axis=1), (g, k)), np.broadcast_to((yb * yb).sum(axis=1),
                                                                     (g, k))]
    for a, xa in enumerate(xs):
        out.append(xa.sum(axis=1).T)
        out.append(np.einsum("knj,kn->jk", xa, yb))
        for xb in xs[a:]:
            out.append(np.einsum("knj,knj->jk", xa, xb))
    return np.stack(out)


def _ssr(sums: np.ndarray) -> np.ndarray:
    """Residual sum of squares of ``y ≈ X c + e`` per column from :func:`_block_sums`' sums."""
    n, sy, syy = sums[0], sums[1], sums[2]
    rest = sums[3:]
    p = 1 if rest.shape[0] == 3 else 2
    if p == 1:
        sx, sxy, sxx = rest
        cxx = sxx - sx * sx / n
        cxy = sxy - sx * sy / n
        return np.asarray(syy - sy * sy / n - cxy * cxy / cxx)
    s1, s1y, s11, s12, s2, s2y, s22 = rest
    c11, c22, c12 = s11 - s1 * s1 / n, s22 - s2 * s2 / n, s12 - s1 * s2 / n
    c1y, c2y = s1y - s1 * sy / n, s2y - s2 * sy / n
    det = c11 * c22 - c12 * c12
    b1 = (c22 * c1y - c12 * c2y) / det
    b2 = (c11 * c2y - c12 * c1y) / det
    return np.asarray(syy - sy * sy / n - b1 * c1y - b2 * c2y)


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
