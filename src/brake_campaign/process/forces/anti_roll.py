"""The anti-roll coupling of an axle in the wheel-load model: the front anti-roll bar and the
rear torsion beam (Table 3.1 names both and gives no stiffness).

An anti-roll element adds to each wheel's load its rate at the wheel times the difference of
the two travels of the axle, ``k (s − s_other)`` (positive in compression): where the left and
right travels differ (an uneven road, a roll), the more compressed wheel carries more. Without
it the per-wheel loads are wrong by exactly that much.

Where ``vehicle.toml`` gives no rate (there is no published figure for this car), the front
rate is estimated from the run itself: the measuring rim's contact-patch load at FL, less the
wheel-load model without the element, regressed on the left-right travel difference
(:func:`estimate_rate`), both band-passed to :data:`ESTIMATION_BAND_HZ`, 0.5-8 Hz: below, the
model's static errors; above, in the wheel-hop band, the rim's contact-patch load is the
inverse of its own dynamics near their resonance, off by more than the element's share (with
the true contact-patch load every band gives the simulated rate within 5 %, with the rim's the
hop band gives a fifth of it). The rear has no rim: its rate is ``vehicle.toml``'s or missing
(the loads then carry no anti-roll term, and the runs table says so).

Written by hand: a band-limited regression slope with a block jackknife (numpy).
"""

from __future__ import annotations

import math

import numpy as np

from brake_campaign.process.forces.brake_factor import slope_with_jackknife
from brake_campaign.process.forces.load_dynamics import band_limited

#: the band the rate is estimated in [Hz] (module docstring)
ESTIMATION_BAND_HZ = (0.5, 8.0)


def estimate_rate(residual_n: np.ndarray, travel_difference_m: np.ndarray,
                  sample_rate_hz: float, *, block_samples: int,
                  segments: list[int] | None = None) -> tuple[float, float, int]:
    """An axle's anti-roll rate [N/m] from one wheel's load residual [N] (a reference load
    less the model's without the element) and the travel difference ``s − s_other`` [m].

    ``segments`` gives the lengths of the windows the arrays hold one after the other (one
    window where None); each is band-limited on its own to :data:`ESTIMATION_BAND_HZ`. The
    rate is the slope through the origin over all of them, its uncertainty the block jackknife's
    (``block_samples`` per block). Returns ``(rate, u, blocks)``; NaN where a window holds a
    NaN or there is no travel difference.
    """
    lo, hi = ESTIMATION_BAND_HZ
    res = np.asarray(residual_n, dtype=np.float64)
    dif = np.asarray(travel_difference_m, dtype=np.float64)
    edges = np.cumsum([0, *(segments or [res.size])])
    r = np.concatenate([band_limited(res[a:b], sample_rate_hz, lo, hi)
                        for a, b in zip(edges[:-1], edges[1:], strict=True)])
    d = np.concatenate([band_limited(dif[a:b], sample_rate_hz, lo, hi)
                        for a, b in zip(edges[:-1], edges[1:], strict=True)])
    if not (np.isfinite(r).all() and np.isfinite(d).all()) or float(d @ d) <= 0:
        return math.nan, math.nan, 0
    return slope_with_jackknife(d, r, block_samples)


def anti_roll_loads_n(travels_m: list[np.ndarray | None], rates_npm: tuple[float, float]
                      ) -> list[np.ndarray | None]:
    """Each wheel's anti-roll load [N], ``k (s − s_other)``, from the four travels [m] (fl, fr,
    rl, rr; None where absent) and the front and rear rates [N/m] (NaN: none)."""
    out: list[np.ndarray | None] = [None] * 4
    for axle, (a, b) in enumerate(((0, 1), (2, 3))):
        k = rates_npm[axle]
        sa, sb = travels_m[a], travels_m[b]
        if not math.isfinite(k) or sa is None or sb is None:
            continue
        out[a] = k * (np.asarray(sa) - np.asarray(sb))
        out[b] = -np.asarray(out[a])
    return out
