"""What a campaign's runs know together about the tire: the peak slip per wheel and strategy,
and whether the braking force lags a rising load longer than a falling one.

Pure functions of the runs table, applied by :func:`brake_campaign.process.pooling.pool_runs`
after the runs are processed:

* **peak slip, pooled** (:func:`pooled_peak_columns`): the runs of one strategy share their
  tire and its peak slip; their profile Δχ² curves (kept on
  :data:`~brake_campaign.process.forces.peak_profile.POOLED_GRID` in the runs table) add
  (:func:`~brake_campaign.process.forces.peak_profile.pooled_interval`). Each run of the
  group gets the group's ``slip_opt_pooled_{w}`` with its 95 % interval (NaN on a side the
  pooled data do not bound) and the number of runs pooled.
* **rise = fall** (:func:`lag_symmetry_columns`): per run the difference of the two lags
  ``d = rise − fall`` with the uncertainty of the difference (its profile's; runs whose lags
  the data bound on one side only have none and are left out); the campaign's
  weighted mean of ``d`` (weights ``1 / u²``), its uncertainty inflated by the Birge ratio
  where the runs scatter beyond their uncertainties, and the two-sided p-value of ``d = 0``
  (normal). The seed (2.3.2) expects the force to follow a falling load faster; a small p says
  the campaign shows an asymmetry, a large one that it does not.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.special import ndtr  # the normal CDF without importing scipy.stats

from brake_campaign.process.columns import WHEELS
from brake_campaign.process.forces.peak_profile import POOLED_GRID, pooled_interval, profile_column


def _num(frame: pd.DataFrame, column: str) -> np.ndarray:
    if column not in frame.columns:
        return np.full(len(frame), np.nan)
    return np.array(pd.to_numeric(frame[column], errors="coerce"), dtype=np.float64)


def pooled_peak_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs table with ``slip_opt_pooled_{w}``, ``slip_opt_pooled_lo_{w}``,
    ``slip_opt_pooled_hi_{w}`` and ``slip_opt_pooled_runs_{w}`` per wheel, pooled over the
    runs of each strategy (module docstring); a table without the profiles is left alone."""
    if not any(profile_column("fl", x) in runs.columns for x in POOLED_GRID):
        return runs
    out = runs.copy()
    strategy = (out["strategy"].astype(str) if "strategy" in out.columns
                else pd.Series([""] * len(out), index=out.index))
    for w in WHEELS:
        prof = np.column_stack([_num(out, profile_column(w, x)) for x in POOLED_GRID])
        cols = {k: np.full(len(out), np.nan) for k in ("", "lo_", "hi_", "runs_")}
        for s in pd.unique(strategy):
            rows = np.flatnonzero((strategy == s).to_numpy())
            pooled = pooled_interval(prof[rows])
            for key, value in (("", pooled.slip_opt), ("lo_", pooled.slip_lo),
                               ("hi_", pooled.slip_hi), ("runs_", float(pooled.runs))):
                cols[key][rows] = value
        for key, values in cols.items():
            out[f"slip_opt_pooled_{key}{w}"] = values
    return out


def lag_symmetry(rise_s: np.ndarray, fall_s: np.ndarray, diff_u_s: np.ndarray
                 ) -> tuple[float, float, float, int]:
    """The campaign's mean of ``rise − fall`` [s], its standard uncertainty [s], the two-sided
    p-value of a zero difference and the number of runs (module docstring)."""
    d = np.asarray(rise_s, dtype=np.float64) - np.asarray(fall_s, dtype=np.float64)
    u = np.asarray(diff_u_s, dtype=np.float64)
    ok = np.isfinite(d) & np.isfinite(u) & (u > 0)
    d, u = d[ok], u[ok]
    if d.size == 0:
        return math.nan, math.nan, math.nan, 0
    w = 1.0 / (u * u)
    mean = float(np.sum(w * d) / np.sum(w))
    u_mean = math.sqrt(1.0 / float(np.sum(w)))
    if d.size > 1:
        birge = math.sqrt(float(np.sum(w * (d - mean) ** 2)) / (d.size - 1))
        u_mean *= max(birge, 1.0)
    p = 2.0 * float(ndtr(-abs(mean) / u_mean))
    return mean, u_mean, p, int(d.size)


def lag_symmetry_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs table with the campaign's test of rise = fall in every row
    (``fz_to_fb_lag_asymmetry_s``, ``_u_s``, ``_p``, ``_runs``); a table without the lags is
    left alone."""
    if "fz_to_fb_lag_diff_u_s" not in runs.columns:
        return runs
    out = runs.copy()
    mean, u, p, n = lag_symmetry(_num(out, "fz_to_fb_lag_rise_s"), _num(out, "fz_to_fb_lag_fall_s"),
                                 _num(out, "fz_to_fb_lag_diff_u_s"))
    out["fz_to_fb_lag_asymmetry_s"] = mean
    out["fz_to_fb_lag_asymmetry_u_s"] = u
    out["fz_to_fb_lag_asymmetry_p"] = p
    out["fz_to_fb_lag_asymmetry_runs"] = float(n)
    return out
