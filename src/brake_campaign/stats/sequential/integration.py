"""The recursive numerical integration of group-sequential densities (Jennison & Turnbull ch. 19).

The z-statistics ``Z_1, ..., Z_K`` of a group-sequential test on an effect ``theta`` are
jointly normal with ``E[Z_k] = theta sqrt(I_k)`` and ``Cov(Z_j, Z_k) = sqrt(I_j / I_k)``
(``j <= k``), ``I_k`` the information (inverse variance of the estimate) at look ``k``: the
canonical joint distribution of Jennison & Turnbull (2000), section 3.1. The chance of
reaching look ``k`` without having stopped, with ``Z_k`` near ``z``, has the density::

    h_1(z) = phi(z - theta sqrt(I_1)),
    h_k(z) = integral over C_{k-1} of h_{k-1}(u) sqrt(I_k / D_k)
             phi((z sqrt(I_k) - u sqrt(I_{k-1}) - theta D_k) / sqrt(D_k)) du,
    D_k = I_k - I_{k-1},

where ``C_{k-1}`` is the continuation region of look ``k - 1`` (Armitage, McPherson & Rowe
1969; Jennison & Turnbull 2000, section 19.2). Each integral is Simpson's rule on the grid of
section 19.2.1: ``6 r - 1`` points around the mean, evenly spaced within 3 standard deviations
and spreading out logarithmically to 8, cut at the region's ends, with midpoints added
(``r = 18``, the book's choice and gsDesign's, is accurate to about 1e-6 in a crossing
probability). A continuation region may be one interval (a one-sided or a two-sided test) or
several (a two-sided test with an inner futility wedge).

Written here on numpy and scipy: no well-kept Python library does this (see
:mod:`brake_campaign.stats.sequential`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import special

#: Jennison & Turnbull's grid parameter (section 19.2.1): 6 r - 1 points before trimming
GRID_R = 18

Region = Sequence[tuple[float, float]]


@dataclass(frozen=True)
class Stage:
    """Where the paths that have not stopped are, after one look.

    Attributes
    ----------
    z : ndarray
        Grid points of the look's z-statistic inside its continuation region [1].
    mass : ndarray
        Simpson weight times density at each point: summed, the chance of having continued.
    info : float
        Information at the look [1/unit^2 of the effect]; 0 before the first look.
    """

    z: np.ndarray
    mass: np.ndarray
    info: float

    @property
    def continuing(self) -> float:
        """Chance [1] of having continued past this look."""
        return float(self.mass.sum())


#: the state before the first look: every path at z = 0 with zero information
START = Stage(z=np.zeros(1), mass=np.ones(1), info=0.0)


def _norm_cdf(x: np.ndarray) -> np.ndarray:
    return special.ndtr(x)


def _norm_pdf(x: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * x * x) / np.sqrt(2.0 * np.pi)


def grid(mean: float, lo: float, hi: float, r: int = GRID_R) -> tuple[np.ndarray, np.ndarray]:
    """Simpson's-rule points and weights on ``[lo, hi]`` for a density centred at ``mean``.

    Parameters
    ----------
    mean : float
        Mean of the z-statistic at the look [1].
    lo, hi : float
        Ends of the interval [1] (infinite ends are replaced by the grid's outermost points).
    r : int
        Grid parameter (Jennison & Turnbull 2000, section 19.2.1).

    Returns
    -------
    z, w : ndarray
        Points and Simpson weights (an odd number of points; a single point of weight 0 where
        the interval holds no mass).
    """
    i = np.arange(1, 6 * r)
    x = np.empty(i.size)
    left = i < r
    mid = (i >= r) & (i <= 5 * r)
    right = i > 5 * r
    x[left] = -3.0 - 4.0 * np.log(r / i[left])
    x[mid] = -3.0 + 3.0 * (i[mid] - r) / (2.0 * r)
    x[right] = 3.0 + 4.0 * np.log(r / (6 * r - i[right]))
    x = x + mean
    if not hi > lo:
        return np.array([lo]), np.zeros(1)
    inside = x[(x > lo) & (x < hi)]
    ends = []
    if np.isfinite(lo) and lo > x[0]:
        ends.append(lo)
    pts = np.concatenate([ends, inside])
    if np.isfinite(hi) and hi < x[-1]:
        pts = np.append(pts, hi)
    if pts.size < 2:
        # the interval lies between two grid points, or beyond the grid (no mass worth
        # counting beyond 8 sd): Simpson on its two ends
        a = max(lo, x[0] - 1.0) if np.isfinite(lo) else x[0]
        b = min(hi, x[-1] + 1.0) if np.isfinite(hi) else x[-1]
        if not b > a:
            return np.array([a]), np.zeros(1)
        pts = np.array([a, b])
    m = pts.size
    z = np.empty(2 * m - 1)
    z[0::2] = pts
    z[1::2] = 0.5 * (pts[:-1] + pts[1:])
    d = np.diff(pts)
    w = np.zeros(2 * m - 1)
    w[1::2] = 4.0 * d / 6.0
    w[0:-1:2] += d / 6.0
    w[2::2] += d / 6.0
    return z, w


def _check_increasing(prev: Stage, info: float) -> None:
    if not info > prev.info:
        raise ValueError(f"information must increase from look to look: {prev.info} then {info}")


def _standardised(prev: Stage, info: float, theta: float,
                  x: np.ndarray) -> tuple[np.ndarray, float]:
    """The increment's standard normal argument at each (x, previous z), and d(arg)/dx."""
    shift, sd, root = _scaled(prev, info, theta)
    return (x[:, None] * root - shift[None, :]) / sd, root / sd


def _scaled(prev: Stage, info: float, theta: float) -> tuple[np.ndarray, float, float]:
    _check_increasing(prev, info)
    delta = info - prev.info
    return prev.z * np.sqrt(prev.info) + theta * delta, np.sqrt(delta), np.sqrt(info)


def cdf(prev: Stage, info: float, theta: float, x: np.ndarray | float) -> np.ndarray:
    """Chance of having continued to this look with its z-statistic at or below ``x``.

    Parameters
    ----------
    prev : Stage
        The previous look (:data:`START` for the first).
    info : float
        Information at this look [1/unit^2].
    theta : float
        The effect [unit].
    x : float or ndarray
        Values of this look's z-statistic [1].

    Returns
    -------
    ndarray
        ``P(continued to this look, Z <= x)`` [1], shaped like ``x``.
    """
    arg, _ = _standardised(prev, info, theta, np.atleast_1d(np.asarray(x, dtype=float)))
    out = _norm_cdf(arg) @ prev.mass
    return out.reshape(np.shape(x))


def density(prev: Stage, info: float, theta: float, x: np.ndarray | float) -> np.ndarray:
    """Density of having continued to this look with its z-statistic at ``x``.

    Parameters
    ----------
    prev : Stage
    info : float
        Information at this look [1/unit^2].
    theta : float
        The effect [unit].
    x : float or ndarray
        Values of this look's z-statistic [1].

    Returns
    -------
    ndarray
        ``h_k(x)`` [1], shaped like ``x``: the derivative of :func:`cdf` in ``x``.
    """
    arg, slope = _standardised(prev, info, theta, np.atleast_1d(np.asarray(x, dtype=float)))
    out = (_norm_pdf(arg) @ prev.mass) * slope
    return out.reshape(np.shape(x))


def advance(prev: Stage, info: float, theta: float, region: Region, r: int = GRID_R) -> Stage:
    """The paths that continue past this look, on a grid over its continuation region.

    Parameters
    ----------
    prev : Stage
        The previous look (:data:`START` for the first).
    info : float
        Information at this look [1/unit^2].
    theta : float
        The effect [unit].
    region : sequence of (lo, hi)
        Disjoint intervals of the z-statistic [1] where the test continues.
    r : int
        Grid parameter.

    Returns
    -------
    Stage
    """
    _check_increasing(prev, info)
    mean = theta * np.sqrt(info)
    zs, ws = [], []
    for lo, hi in region:
        if hi > lo:
            z, w = grid(mean, lo, hi, r)
            zs.append(z)
            ws.append(w)
    if not zs:
        return Stage(z=np.zeros(1), mass=np.zeros(1), info=info)
    z = np.concatenate(zs)
    w = np.concatenate(ws)
    return Stage(z=z, mass=density(prev, info, theta, z) * w, info=info)


def crossing(prev: Stage, info: float, theta: float, lower: float, upper: float
             ) -> tuple[float, float]:
    """Chances of stopping at this look below ``lower`` and above ``upper``.

    Parameters
    ----------
    prev : Stage
    info : float
        Information at this look [1/unit^2].
    theta : float
        The effect [unit].
    lower, upper : float
        Bounds of the z-statistic [1] (``-inf`` / ``inf`` for none).

    Returns
    -------
    below, above : float
        ``P(continued to this look, Z < lower)`` and ``P(continued, Z > upper)`` [1].
    """
    total = prev.continuing
    lo, hi = cdf(prev, info, theta, np.array([lower, upper]))
    below = float(lo) if np.isfinite(lower) else (0.0 if lower < 0 else total)
    above = float(total - hi) if np.isfinite(upper) else (0.0 if upper > 0 else total)
    return max(below, 0.0), max(above, 0.0)
