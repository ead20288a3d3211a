"""The anti-roll coupling of an axle in the wheel-load model: the front anti-roll bar and the
rear torsion beam (Table 3.1 names both and gives no stiffness).

An anti-roll element adds to each wheel's load its rate at the wheel times the difference of
the two travels of the axle, ``k (s − s_other)`` (positive in compression): where the left and
right travels differ (an uneven road, a roll), the more compressed wheel carries more. Without
it the per-wheel loads are wrong by exactly that much.

Where ``vehicle.toml`` gives no rate (there is no published figure for this car), the front
rate is estimated from the run itself: the measuring rim's contact-patch load at FL, less the
wheel-load model without the element, regressed on the left-right travel difference
(:func:`estimate_rate`), both band-passed to :data:`ESTIMATION_BAND_HZ`, the body band
0.5-3 Hz: below, the model's static errors; above, the ABS's cycles and the wheel hop, where
the rim's contact-patch load carries the rim's and the tire's own dynamics (with the true
contact-patch load every band gives the simulated rate within 5 %; with the rim's, 3-8 Hz gave
5-26 % less than 0.5-3 Hz on every simulated run, and 0.5-8 Hz 2-12 % less: a bias the
stated uncertainty did not hold). The rear has no rim: its rate is ``vehicle.toml``'s or
missing (the loads then carry no anti-roll term, and the runs table says so).

**Uncertainty.** A record band-limited to a width ``B`` over ``T`` holds about ``2 B T``
independent values (Bendat & Piersol, *Random Data*, 4th ed. 2010, 8.2: the statistical degrees
of freedom of a band-limited record), far fewer than its samples: the slope's variance is the
residual's mean square over the regressor's, over ``2 B T − 1`` summed over the windows.
Where the windows' own slopes (steady driving, the MFDD window) scatter beyond their
uncertainties the model errs differently in each, and the uncertainty is raised by the Birge
ratio of the windows (Birge 1932, Phys. Rev. 40, 207), as the campaign's lag test does.

Written by hand: a band-limited regression slope with its degrees of freedom (numpy).
"""

from __future__ import annotations

import math

import numpy as np

from brake_campaign.process.forces.load_dynamics import LOAD_BANDS, band_limited

#: the band the rate is estimated in [Hz] (module docstring): the wheel-load bands' body band
ESTIMATION_BAND_HZ = LOAD_BANDS["body"]


def estimate_rate(residual_n: np.ndarray, travel_difference_m: np.ndarray,
                  sample_rate_hz: float, *, segments: list[int] | None = None
                  ) -> tuple[float, float, float]:
    """An axle's anti-roll rate [N/m] from one wheel's load residual [N] (a reference load
    less the model's without the element) and the travel difference ``s − s_other`` [m].

    ``segments`` gives the lengths of the windows the arrays hold one after the other (one
    window where None); each is band-limited on its own to :data:`ESTIMATION_BAND_HZ`. The
    rate is the slope through the origin over all of them; its standard uncertainty that of
    the band-limited records' degrees of freedom, raised by the windows' Birge ratio where
    they disagree (module docstring). Returns ``(rate, u, degrees of freedom)``; NaN where a
    window holds a NaN or there is no travel difference.
    """
    lo, hi = ESTIMATION_BAND_HZ
    res = np.asarray(residual_n, dtype=np.float64)
    dif = np.asarray(travel_difference_m, dtype=np.float64)
    edges = np.cumsum([0, *(segments or [res.size])])
    parts = [(band_limited(res[a:b], sample_rate_hz, lo, hi),
              band_limited(dif[a:b], sample_rate_hz, lo, hi))
             for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]
    r = np.concatenate([x for x, _ in parts])
    d = np.concatenate([x for _, x in parts])
    if not (np.isfinite(r).all() and np.isfinite(d).all()) or float(d @ d) <= 0:
        return math.nan, math.nan, 0.0
    rate = float(d @ r / (d @ d))
    dof = [2.0 * (hi - lo) * x.size / sample_rate_hz for x, _ in parts]
    total = sum(dof)
    if total <= 1.0:
        return rate, math.nan, total
    u = _slope_u(r, d, rate, total)
    # the windows' own slopes against the common one (Birge ratio)
    own = [(k, _slope_u(rr, dd, k, n)) for (rr, dd), n in zip(parts, dof, strict=True)
           if n > 1.0 and float(dd @ dd) > 0 for k in (float(dd @ rr / (dd @ dd)),)]
    if len(own) > 1:
        chi2 = sum(((k - rate) / uk) ** 2 for k, uk in own if uk > 0)
        u *= max(1.0, math.sqrt(chi2 / (len(own) - 1)))
    return rate, u, total


def _slope_u(r: np.ndarray, d: np.ndarray, slope: float, dof: float) -> float:
    """Standard uncertainty of a slope through the origin of ``r`` on ``d`` with ``dof``
    independent values: ``√(Σe² / Σd² / (dof − 1))``, ``e`` the residual."""
    e = r - slope * d
    return math.sqrt(float(e @ e) / float(d @ d) / (dof - 1.0))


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
