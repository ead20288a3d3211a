"""The campaign's estimate of the Correvit's latency and height sensitivity from its runs'.

Every run's joint fit (:func:`brake_campaign.process.speed.latency.estimate_latency`) gives a
latency ``L_i`` and a height sensitivity ``c_i`` with their standard uncertainties and their
correlation. Both are fixed for a vehicle set-up, so the campaign's estimate is their
generalised-least-squares mean ``m = (Σ W_i)⁻¹ Σ W_i x_i`` with ``W_i`` the inverse of run
``i``'s covariance, and its covariance ``(Σ W_i)⁻¹`` inflated by the Birge ratio
``B = sqrt(χ² / (2 (n − 1)))`` where the runs scatter more than their uncertainties say (the
inflation is a QC finding when ``B`` exceeds :data:`BIRGE_LIMIT`,
:mod:`brake_campaign.process.campaign_qc`). Runs more than :data:`OUTLIER_U` standard
uncertainties (or as many times the runs' robust spread, whichever is larger) off the median in
either coordinate are left out. Runs with a latency only (no height change known) pool in one
dimension the same way.

What the runs share beyond their statistics (the height model's shape, the vehicle's own
parameters) no scatter shows: a model error estimated on simulated campaigns is added to the
covariance (:func:`with_model_error`; the process options ``correvit_latency_model_u_s``,
``correvit_height_model_u_per_m`` and their correlation ``correvit_model_error_corr``).

Where the lab measured one of the two (``vehicle.toml``), the measurement is used with its own
uncertainty and the other is the campaign's estimate conditional on it: for a calibrated
sensitivity ``c_cal ± u``, ``L = L̂ + β (c_cal − ĉ)`` with ``β = Σ_Lc / Σ_cc``, its variance
``Σ_LL − Σ_Lc² / Σ_cc + β² u²`` and its covariance with ``c`` ``β u²``; the campaign's own
``ĉ`` stays as a check of the calibration.

Hand-written: a two-parameter weighted mean with a Birge ratio is a few lines of linear algebra
that no library offers in this form (statsmodels' WLS takes one response at a time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: a run this many standard uncertainties (or times the runs' spread) off the median is left out
OUTLIER_U = 4.0
#: a Birge ratio above this is a campaign-level QC finding (the runs disagree)
BIRGE_LIMIT = 2.0


@dataclass(frozen=True)
class JointEstimate:
    """The campaign's latency [s] and height sensitivity [1/m] (NaN where not estimated), their
    covariance (``[[var_L, cov], [cov, var_c]]``, s and 1/m, Birge-inflated), the Birge ratio
    [1], the runs used and the runs' weights (0 for those left out)."""

    latency_s: float
    height_per_m: float
    cov: np.ndarray
    birge: float
    n_used: int
    used: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def latency_u_s(self) -> float:
        """The latency's standard uncertainty [s]."""
        return math.sqrt(max(float(self.cov[0, 0]), 0.0))

    @property
    def height_u_per_m(self) -> float:
        """The height sensitivity's standard uncertainty [1/m]."""
        return math.sqrt(max(float(self.cov[1, 1]), 0.0))

    @property
    def correlation(self) -> float:
        """The correlation of the two estimates [1] (0 where either is exact)."""
        u_l, u_c = self.latency_u_s, self.height_u_per_m
        return float(self.cov[0, 1]) / (u_l * u_c) if u_l > 0 and u_c > 0 else 0.0


NOT_ESTIMATED = JointEstimate(math.nan, math.nan, np.full((2, 2), np.nan), math.nan, 0)


def _keep(x: np.ndarray, u: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """``ok`` without the runs far off the median (module docstring); unchanged below 3."""
    if ok.sum() < 3:
        return ok
    centre = float(np.median(x[ok]))
    spread = 1.4826 * float(np.median(np.abs(x[ok] - centre)))
    limit = OUTLIER_U * np.maximum(np.where(ok, u, 1.0), spread)
    keep = ok & (np.abs(x - centre) <= limit)
    return keep if keep.sum() >= 2 else ok


def pool_joint(latency_s: np.ndarray, latency_u_s: np.ndarray, height_per_m: np.ndarray,
               height_u_per_m: np.ndarray, correlation: np.ndarray) -> JointEstimate:
    """The GLS mean of the runs' ``(L, c)`` (module docstring).

    Runs with a finite latency but no height sensitivity are pooled for the latency alone when
    no run has both (``height_per_m`` of the result NaN).
    """
    lat, u_l = np.asarray(latency_s, np.float64), np.asarray(latency_u_s, np.float64)
    c, u_c = np.asarray(height_per_m, np.float64), np.asarray(height_u_per_m, np.float64)
    rho = np.clip(np.nan_to_num(np.asarray(correlation, np.float64)), -0.99, 0.99)
    ok_l = np.isfinite(lat) & np.isfinite(u_l) & (u_l > 0)
    ok = ok_l & np.isfinite(c) & np.isfinite(u_c) & (u_c > 0)
    if not ok.any():
        if not ok_l.any():
            return NOT_ESTIMATED
        keep1 = _keep(lat, u_l, ok_l)
        w1 = 1.0 / u_l[keep1] ** 2
        mean1 = float(np.sum(w1 * lat[keep1]) / np.sum(w1))
        var1 = 1.0 / float(np.sum(w1))
        n1 = int(keep1.sum())
        birge1 = (math.sqrt(float(np.sum(w1 * (lat[keep1] - mean1) ** 2)) / (n1 - 1))
                  if n1 > 1 else math.nan)
        var1 *= max(1.0, birge1 if math.isfinite(birge1) else 1.0) ** 2
        return JointEstimate(mean1, math.nan, np.array([[var1, 0.0], [0.0, np.nan]]), birge1,
                             n1, keep1)
    keep = _keep(lat, u_l, ok) & _keep(c, u_c, ok)
    if keep.sum() < 1:
        keep = ok
    idx = np.flatnonzero(keep)
    w_sum = np.zeros((2, 2))
    wx_sum = np.zeros(2)
    weights = []
    for i in idx:
        cov_i = np.array([[u_l[i] ** 2, rho[i] * u_l[i] * u_c[i]],
                          [rho[i] * u_l[i] * u_c[i], u_c[i] ** 2]])
        w_i = np.linalg.inv(cov_i)
        weights.append(w_i)
        w_sum += w_i
        wx_sum += w_i @ np.array([lat[i], c[i]])
    cov = np.linalg.inv(w_sum)
    mean = cov @ wx_sum
    n = idx.size
    birge = math.nan
    if n > 1:
        chi2 = sum(float((np.array([lat[i], c[i]]) - mean) @ w_i @ (np.array([lat[i], c[i]])
                                                                      - mean))
                   for i, w_i in zip(idx, weights, strict=True))
        birge = math.sqrt(chi2 / (2 * (n - 1)))
        cov = cov * max(1.0, birge) ** 2
    return JointEstimate(float(mean[0]), float(mean[1]), cov, birge, int(n), keep)


def with_model_error(est: JointEstimate, latency_u_s: float, height_u_per_m: float,
                     correlation: float = 0.0) -> JointEstimate:
    """``est`` with a model error added to its covariance, independent of its statistics,
    its two parts correlated by ``correlation`` (NaN or absent terms add nothing)."""
    cov = np.array(est.cov, dtype=np.float64)
    has_l = math.isfinite(est.latency_s) and math.isfinite(latency_u_s)
    has_c = math.isfinite(est.height_per_m) and math.isfinite(height_u_per_m)
    if has_l:
        cov[0, 0] += latency_u_s**2
    if has_c:
        cov[1, 1] += height_u_per_m**2
    if has_l and has_c and math.isfinite(correlation):
        cov[0, 1] += correlation * latency_u_s * height_u_per_m
        cov[1, 0] = cov[0, 1]
    return JointEstimate(est.latency_s, est.height_per_m, cov, est.birge, est.n_used, est.used)


def given_height(est: JointEstimate, height_per_m: float, height_u_per_m: float
                 ) -> JointEstimate:
    """The latency conditional on a calibrated height sensitivity (module docstring); the
    latency alone where the campaign has no height estimate."""
    cov = np.array(est.cov, dtype=np.float64)
    if not math.isfinite(est.height_per_m) or not cov[1, 1] > 0:
        out = np.array([[cov[0, 0], 0.0], [0.0, height_u_per_m**2]])
        return JointEstimate(est.latency_s, height_per_m, out, est.birge, est.n_used, est.used)
    beta = cov[0, 1] / cov[1, 1]
    lat = est.latency_s + beta * (height_per_m - est.height_per_m)
    var_l = cov[0, 0] - cov[0, 1] ** 2 / cov[1, 1] + beta**2 * height_u_per_m**2
    cross = beta * height_u_per_m**2
    out = np.array([[var_l, cross], [cross, height_u_per_m**2]])
    return JointEstimate(lat, height_per_m, out, est.birge, est.n_used, est.used)


def given_latency(est: JointEstimate, latency_s: float, latency_u_s: float) -> JointEstimate:
    """The height sensitivity conditional on a calibrated latency (as :func:`given_height`)."""
    cov = np.array(est.cov, dtype=np.float64)
    if not math.isfinite(est.height_per_m):
        out = np.array([[latency_u_s**2, 0.0], [0.0, np.nan]])
        return JointEstimate(latency_s, math.nan, out, est.birge, est.n_used, est.used)
    if not cov[0, 0] > 0:
        return est
    gamma = cov[0, 1] / cov[0, 0]
    c = est.height_per_m + gamma * (latency_s - est.latency_s)
    var_c = cov[1, 1] - cov[0, 1] ** 2 / cov[0, 0] + gamma**2 * latency_u_s**2
    cross = gamma * latency_u_s**2
    out = np.array([[latency_u_s**2, cross], [cross, var_c]])
    return JointEstimate(latency_s, c, out, est.birge, est.n_used, est.used)
