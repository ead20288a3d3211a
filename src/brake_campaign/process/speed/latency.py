"""The Correvit's latency and its height sensitivity against the Autobox's accelerometer.

The Correvit's speed reaches the Autobox a few milliseconds late (its internal processing);
the accelerometer ``a_x_body`` is an analog channel of the Autobox itself, on time. At a
constant speed the latency does nothing, but from the trigger to standstill the calibrated
speed read ``L`` late runs ``v0 L`` too far (about 56 mm for 2 ms at 100 km/h) and the velocity
integral ``v0² L`` too much. The Correvit's scale may also depend on its height above the road,
``1 − c Δh``: while braking the rear bumper rises, and a sensitivity ``c`` would read the speed
low by ``c Δh`` (0.7 % for 7 cm at 0.1 % per cm). Whether a sensor has such a sensitivity, and
how large, no data sheet we could find says; a latency absorbs whatever height model it is given
(the two both change the speed where the deceleration changes), so the two are estimated
together, by one least-squares fit of the calibrated speed against the accelerometer around the
brake onset and through the braking:

* the reference is the integrated acceleration ``u(t) = ∫ a dt``, the accelerometer read as
  a speed; gravity along the pitched body (``g θ``, 0.35 m/s² at 2° of pitch) is removed with
  the pitch of :func:`brake_campaign.process.speed.body_height.correvit_height_m`;
* the model of the calibrated speed ``y`` is
  ``c0 + c1 (t − t_a) + g u(t − L) − c ȳ Δh``: an offset and a drift absorb what is left of
  gravity and the accelerometer's offset, ``g`` its gain, and ``ȳ Δh`` is the height regressor,
  the speed low-passed (``smoothing_hz``) times the height change from the gap's. The speed in
  it must be the smoothed one: the raw speed's noise in a regressor correlates with the same
  noise in ``y`` and biased ``c`` by 25 % and ``L`` by 4 ms on simulation (the effect is larger
  than the signal once both sides are prewhitened);
* the Correvit's noise is coloured (first order, about 10 ms): both sides are prewhitened with
  its AR(1) coefficient ``ρ`` (estimated from the speed's residuals before the trigger), which
  turns the speed into, to within ``1 − ρ``, its derivative, and the acceleration likewise;
* ``L`` minimises the residual sum of squares over a grid of lags, refined by a parabola
  through the best three, the other coefficients linear at each lag; the covariance of
  ``(L, c)`` is ``σ_e² (JᵀJ)⁻¹`` with the Jacobian of all coefficients at the optimum (``L``'s
  column ``−g a(t − L)``) and ``σ_e²`` the whitened residuals' variance.

During steady ABS braking neither is identified (a constant ``Δh`` is a gain, a constant
deceleration an offset): the information is in the changes, the onset, the ABS cycles and the
body's pitching, and the Correvit's coloured noise leaves a run's estimates uncertain by
milliseconds and by a few thousandths per metre, correlated. Both are fixed for a vehicle
set-up, so the campaign pools the runs (:mod:`brake_campaign.process.pooling`); the height
model's own scale error goes into ``c``, which is what the correction needs. The pooled
estimates' accuracy on simulated campaigns is on the documentation's methods page of the speed
step and in ``benchmarks/accuracy_realistic.py --worlds``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_campaign.process._signal import linear_fit, lowpass, window

GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class LatencyEstimate:
    """The latency [s] (positive: the Correvit is late) and its standard uncertainty [s], the
    AR(1) coefficient of the speed's noise [1], why none was estimated (empty if one was), and,
    where the height regressor was fitted, the height sensitivity beyond the one the speed was
    corrected with [1/m], its standard uncertainty [1/m] and its correlation with the latency
    [1]. ``at_bound`` says the best lag was the search's bound."""

    latency_s: float
    latency_u_s: float
    ar1: float
    problem: str = ""
    height_per_m: float = math.nan
    height_u_per_m: float = math.nan
    correlation: float = math.nan
    at_bound: bool = False

    @property
    def joint(self) -> bool:
        """Whether the height sensitivity was estimated too."""
        return math.isfinite(self.height_per_m)


def ar1_coefficient(time_s: np.ndarray, speed_mps: np.ndarray, t_from_s: float, t_to_s: float
                    ) -> float:
    """Lag-one autocorrelation [1] of the speed's residuals about a line in ``[t_from, t_to]``."""
    sl = window(time_s, t_from_s, t_to_s)
    t, v = time_s[sl], speed_mps[sl]
    if t.size < 50:
        return math.nan
    at, slope, _ = linear_fit(t, v, float(t[0]))
    r = v - (at + slope * (t - t[0]))
    r = r - r.mean()
    den = float(r @ r)
    return float(r[1:] @ r[:-1]) / den if den > 0 else math.nan


def _cumulative(time_s: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(time_s))))


def estimate_latency(time_s: np.ndarray, speed_mps: np.ndarray, accel_mps2: np.ndarray, *,
                     t_from_s: float, t_to_s: float, ar1: float, max_lag_s: float = 0.010,
                     pitch_rad: np.ndarray | None = None,
                     height_change_m: np.ndarray | None = None,
                     smoothing_hz: float = 10.0,
                     valid: np.ndarray | None = None) -> LatencyEstimate:
    """The Correvit's latency, and with ``height_change_m`` its height sensitivity, from the
    calibrated speed and the accelerometer (module docs).

    Parameters
    ----------
    time_s : ndarray
        Sample times [s], uniform.
    speed_mps : ndarray
        Calibrated Correvit speed, dropouts bridged linearly (not with the accelerometer,
        whose timing is the reference) [m/s].
    accel_mps2 : ndarray
        ``a_x_body``, positive forwards [m/s²].
    t_from_s, t_to_s : float
        The window: from before the brake onset to before standstill [s].
    ar1 : float
        AR(1) coefficient of the speed's noise [1] (:func:`ar1_coefficient`).
    max_lag_s : float
        Lags searched, ``[−max_lag, +max_lag]`` [s].
    pitch_rad : ndarray, optional
        Body pitch, nose down positive, relative to its level before the trigger [rad];
        ``g θ`` is added back to the accelerometer's reading.
    height_change_m : ndarray, optional
        The Correvit's height change from its mean over the 5 m gap [m]; its sensitivity is
        fitted beside the latency (what is left of it after any correction of the speed).
    smoothing_hz : float
        Low-pass of the speed in the height regressor [Hz].
    valid : ndarray of bool, optional
        Samples the Correvit measured (False inside its dropouts, where ``speed_mps`` is a
        bridge): the fit leaves out every whitened residual that involves one of them.
    """
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(speed_mps, dtype=np.float64)
    a = np.asarray(accel_mps2, dtype=np.float64)
    if not (math.isfinite(t_from_s) and math.isfinite(t_to_s) and t_to_s > t_from_s + 0.3):
        return LatencyEstimate(math.nan, math.nan, ar1, "no braking window")
    if not np.isfinite(a).all() or not np.isfinite(v).all():
        return LatencyEstimate(math.nan, math.nan, ar1, "speed or acceleration not finite")
    if pitch_rad is not None:
        a = a + GRAVITY_MPS2 * np.nan_to_num(np.asarray(pitch_rad, dtype=np.float64))
    rho = ar1 if math.isfinite(ar1) and 0.0 <= ar1 < 0.999 else 0.0
    dt = float(np.median(np.diff(t)))
    sl = window(t, t_from_s, t_to_s)
    pad = int(math.ceil(max_lag_s / dt)) + 2
    if sl.start - pad < 0 or sl.stop + pad > t.size:
        return LatencyEstimate(math.nan, math.nan, rho, "window too near the record's ends")

    u = _cumulative(t, a)
    keep = np.ones(sl.stop - sl.start - 1, dtype=bool)
    if valid is not None:
        ok = np.asarray(valid, dtype=bool)[sl]
        keep = ok[1:] & ok[:-1]
        if keep.sum() < 0.5 * keep.size:
            return LatencyEstimate(math.nan, math.nan, rho,
                                   "the Correvit drops out over most of the window")

    def whiten(x: np.ndarray, _keep: np.ndarray = keep) -> np.ndarray:
        return (x[1:] - rho * x[:-1])[_keep]

    yw = whiten(v[sl])
    tw = t[sl] - t[sl.start]
    fixed = [np.full(yw.size, 1.0 - rho), whiten(tw)]
    joint = height_change_m is not None
    if joint:
        dh = np.asarray(height_change_m, dtype=np.float64)
        if dh.shape != v.shape or not np.isfinite(dh[sl]).all():
            return LatencyEstimate(math.nan, math.nan, rho, "height change not finite")
        smooth = lowpass(v, 1.0 / dt, smoothing_hz)
        fixed.append(whiten(-(smooth * dh)[sl]))
    lags = np.arange(-pad + 2, pad - 1) * dt
    sse = np.empty(lags.size)
    for i, lag in enumerate(lags):
        shifted = np.interp(t[sl] - lag, t, u)
        x = np.column_stack((*fixed, whiten(shifted)))
        coef, *_ = np.linalg.lstsq(x, yw, rcond=None)
        r = yw - x @ coef
        sse[i] = float(r @ r)
    i = int(np.argmin(sse))
    if i == 0 or i == lags.size - 1:
        return LatencyEstimate(math.nan, math.nan, rho,
                               f"no minimum within ±{max_lag_s * 1e3:.0f} ms", at_bound=True)
    s0, s1, s2 = sse[i - 1], sse[i], sse[i + 1]
    if not s0 - 2 * s1 + s2 > 0:
        return LatencyEstimate(math.nan, math.nan, rho, "flat residual sum")
    lag = float(lags[i] + 0.5 * dt * (s0 - s2) / (s0 - 2 * s1 + s2))
    x = np.column_stack((*fixed, whiten(np.interp(t[sl] - lag, t, u))))
    coef, *_ = np.linalg.lstsq(x, yw, rcond=None)
    resid = yw - x @ coef
    jac = np.column_stack((x, whiten(-coef[-1] * np.interp(t[sl] - lag, t, a))))
    sigma2 = float(resid @ resid) / max(yw.size - jac.shape[1], 1)
    try:
        cov = sigma2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return LatencyEstimate(math.nan, math.nan, rho, "singular fit")
    u_lag = math.sqrt(max(float(cov[-1, -1]), 0.0))
    if not joint:
        return LatencyEstimate(lag, u_lag, rho)
    ih = len(fixed) - 1
    u_c = math.sqrt(max(float(cov[ih, ih]), 0.0))
    corr = float(cov[ih, -1]) / (u_c * u_lag) if u_c > 0 and u_lag > 0 else 0.0
    return LatencyEstimate(lag, u_lag, rho, height_per_m=float(coef[ih]), height_u_per_m=u_c,
                           correlation=corr)
