"""Reflector edges through the light barrier's analog front end ([Thesis]_, section 3.2.2).

A reflector's edge does not switch the light barrier at once: it crosses a beam of finite width
``b``, so the light seen rises as a ramp over ``W = b / v`` (about 0.2 ms at 100 km/h), and the
photodiode's analog front end, a first-order low-pass of time constant ``tau`` (0.1-0.3 ms),
delays and rounds it. The true passing time, the beam's centre on the reflector's edge, is the
ramp's midpoint ``t_on``; the voltage's own midpoint crossing comes up to ``tau ln 2`` later
(0.07-0.2 ms, 2-6 mm at 100 km/h), and a 2 kHz sample holds one or two points on the edge.

:func:`fit_edges` fits the front end's response (the closed form of
:func:`ramp_response`) to the samples of every pulse of a run at once::

    x(t) = low_j + A_j [R(t; t_on,j − W/2, W, tau) − R(t; t_off,j − W/2, W, tau)]

with, per pulse ``j``, the level before it ``low_j`` (a slowly varying sunlight offset moves
it), the swing ``A_j`` and the rising and falling passing times; ``tau`` and ``W`` are common
to the pulses (one front end, one beam; ``W`` the beam width over the speed). Two pulses of a
few samples hold too little to tell ``tau`` from the edge times well (it trades against them),
so both have a prior, entered as one more residual each: a bench calibration of the light
barrier where ``vehicle.toml`` has one, else wide priors that assume no data sheet
(``light_barrier_beam_width_m`` 20 ± 20 mm, ``light_barrier_tau_s`` 0.4 ± 0.25 ms). Narrow
priors that miss the sensor make the fit fail (a 40 mm light spot against a 3-8 mm prior failed
on every run); wide ones cost little, the edges' uncertainty grows where the data cannot tell.
A calibration the pulses contradict (the fit fails, or puts the beam or the time constant more
than three of the calibration's uncertainties off it) is refitted with the wide priors, and the
run says so (``light_barrier_prior_off``).
The fit starts from two values of ``tau`` (the least squares have shallow side minima where a
sample sits at the foot of an edge) and keeps the better.

Standard uncertainties come from the fit's Jacobian, ``σ² (JᵀJ)⁻¹`` with ``σ`` the noise of
the samples before the first pulse. How close the edges come to the true passing times on
simulated runs is measured when the documentation is built (its methods page of the speed
step); ``benchmarks/accuracy_realistic.py`` compares them with the midpoint crossing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from brake_campaign.process.speed.events import Pulse

#: samples before a pulse's first sample and after its last that the fit uses
_BEFORE, _AFTER = 4, 6
#: the fit's residuals for all pulses at once (False: the loop over the pulses, which the tests
#: hold them to, bit for bit)
_AT_ONCE = True


def ramp_response(t: np.ndarray, t_start: float, duration_s: float, tau_s: float) -> np.ndarray:
    """First-order low-pass response (time constant ``tau_s`` [s]) to a 0 -> 1 ramp [1].

    The ramp starts at ``t_start`` [s] and lasts ``duration_s`` [s]; the filter rests at 0
    before. The response to a unit-slope ramp is ``u − tau (1 − exp(−u/tau))`` for
    ``u = t − t_start >= 0``; the ramp is the difference of two such over its duration.
    """
    t = np.asarray(t, dtype=np.float64)
    if tau_s <= 0:
        return np.clip((t - t_start) / duration_s, 0.0, 1.0) if duration_s > 0 else \
            (t >= t_start).astype(np.float64)
    if duration_s <= 0:
        return -np.expm1(-np.maximum(t - t_start, 0.0) / tau_s)

    def unit(u: np.ndarray) -> np.ndarray:
        u = np.maximum(u, 0.0)
        return u + tau_s * np.expm1(-u / tau_s)

    return (unit(t - t_start) - unit(t - t_start - duration_s)) / duration_s


@dataclass(frozen=True)
class FrontEndFit:
    """Result of :func:`fit_edges`: rising passing times and their standard uncertainties
    [s] per pulse, the front end's time constant and its uncertainty [s], and why the fit
    was not used (empty when it was)."""

    edge_times_s: tuple[float, ...]
    edge_uncertainties_s: tuple[float, ...]
    tau_s: float
    tau_u_s: float
    problem: str = ""
    #: the fitted rise of the light (beam width over speed) and its uncertainty [s]
    ramp_s: float = math.nan
    ramp_u_s: float = math.nan


def _crossing(t: np.ndarray, x: np.ndarray, i_from: int, i_to: int, level: float,
              rising: bool) -> float:
    """First crossing of ``level`` between samples ``i_from`` and ``i_to`` (linear)."""
    seg = x[i_from:i_to]
    idx = np.flatnonzero(seg[:-1] < level) if rising else np.flatnonzero(seg[:-1] >= level)
    for i in idx:
        a, b = seg[i], seg[i + 1]
        if (rising and b >= level) or (not rising and b < level):
            j = i_from + int(i)
            return float(t[j] + (level - a) / (b - a) * (t[j + 1] - t[j]))
    return float(t[i_from])


def fit_edges(time_s: np.ndarray, light_barrier_v: np.ndarray, pulses: list[Pulse], *,
              ramp_s: float, tau_prior_s: float, tau_prior_u_s: float, ramp_u_s: float = 0.0,
              noise_v: float | None = None) -> FrontEndFit:
    """Passing times of the pulses' rising edges through the front end (module docstring).

    Parameters
    ----------
    time_s, light_barrier_v : ndarray
        Samples [s], [V] (finite around the pulses).
    pulses : list of Pulse
        The run's pulses (:func:`brake_campaign.process.speed.events.find_pulses`).
    ramp_s, ramp_u_s : float
        Beam width over the speed, the light's rise time, and its standard uncertainty (the
        prior; 0 holds it fixed) [s].
    tau_prior_s, tau_prior_u_s : float
        The front end's time constant and its standard uncertainty, the prior [s].
    noise_v : float, optional
        Noise of the samples [V]; default from the samples before the first pulse.
    """
    t = np.asarray(time_s, dtype=np.float64)
    x = np.asarray(light_barrier_v, dtype=np.float64)
    n = x.size
    if not pulses:
        return FrontEndFit((), (), math.nan, math.nan, "no pulse")
    segs = []
    for p in pulses:
        lo, hi = max(p.rise_index - _BEFORE, 0), min(p.fall_index + _AFTER, n)
        seg_x = x[lo:hi]
        if hi - lo < 6 or not np.isfinite(seg_x).all():
            return FrontEndFit((), (), math.nan, math.nan,
                               f"pulse at {p.edge_time_s:.4f} s too near the record's end or "
                               "with missing samples")
        mid = 0.5 * (p.low_v + p.high_v)
        segs.append((slice(lo, hi), p.edge_time_s, t[lo:hi] - p.edge_time_s, p,
                     _crossing(t, x, lo, p.rise_index + 1, mid, True) - p.edge_time_s,
                     _crossing(t, x, p.rise_index, hi, mid, False) - p.edge_time_s))
    if noise_v is None:
        first = pulses[0].rise_index
        before = x[max(first - 200, 0):max(first - _BEFORE, 0)]
        before = before[np.isfinite(before)]
        noise_v = (1.4826 * float(np.median(np.abs(np.diff(before)))) / math.sqrt(2)
                   if before.size > 10 else 0.02)
    sigma = max(noise_v, 1e-4)
    ms = 1e-3   # times are fitted in milliseconds relative to each pulse, for conditioning

    free_ramp = ramp_u_s > 0
    k0 = 2 if free_ramp else 1     # q = [tau, (ramp), low_1, amp_1, on_1, off_1, low_2, ...]

    # the pulses' samples side by side, twice (for the rising and the falling edges), for
    # residuals computed for all pulses at once
    pulse_of = np.concatenate([np.full(sl.stop - sl.start, j)
                               for j, (sl, *_) in enumerate(segs)])
    edge_of = np.concatenate((pulse_of, pulse_of + len(segs)))
    tt_twice = np.tile(np.concatenate([seg[2] for seg in segs]), 2)
    x_all = np.concatenate([x[seg[0]] for seg in segs])
    n_all = x_all.size

    def residuals(q: np.ndarray) -> np.ndarray:
        tau = q[0] * ms
        ramp = q[1] * ms if free_ramp else ramp_s
        if _AT_ONCE and tau > 0 and ramp > 0:
            return residuals_at_once(q, tau, ramp)
        out = []
        for j, (sl, _, tt, _, _, _) in enumerate(segs):
            low, amp, t_on, t_off = q[k0 + 4 * j:k0 + 4 + 4 * j]
            model = low + amp * (ramp_response(tt, t_on * ms - ramp / 2, ramp, tau)
                                 - ramp_response(tt, t_off * ms - ramp / 2, ramp, tau))
            out.append(model - x[sl])
        out.append(np.array([sigma * (tau - tau_prior_s) / tau_prior_u_s]))
        if free_ramp:
            out.append(np.array([sigma * (ramp - ramp_s) / ramp_u_s]))
        return np.concatenate(out)

    def residuals_at_once(q: np.ndarray, tau: float, ramp: float) -> np.ndarray:
        """The residuals as the loop over the pulses gives them, bit for bit: the same
        operations on each sample (:func:`ramp_response` for ``tau``, ``ramp`` > 0), on all
        pulses' samples and both edges at once (a fit evaluates them some 90 times)."""
        low, amp, t_on, t_off = q[k0:].reshape(-1, 4).T
        u = tt_twice - (np.concatenate((t_on, t_off)) * ms - ramp / 2)[edge_of]
        rise = np.maximum(u, 0.0)
        rise = rise + tau * np.expm1(-rise / tau)
        fall = np.maximum(u - ramp, 0.0)
        fall = fall + tau * np.expm1(-fall / tau)
        response = (rise - fall) / ramp
        model = low[pulse_of] + amp[pulse_of] * (response[:n_all] - response[n_all:])
        out = [model - x_all, np.array([sigma * (tau - tau_prior_s) / tau_prior_u_s])]
        if free_ramp:
            out.append(np.array([sigma * (ramp - ramp_s) / ramp_u_s]))
        return np.concatenate(out)

    best = None
    for tau0 in (0.6 * tau_prior_s, 1.4 * tau_prior_s):
        q0, lower, upper = [tau0 / ms], [0.005], [max(10 * tau_prior_s / ms, 1.0)]
        if free_ramp:
            q0, lower, upper = q0 + [ramp_s / ms], lower + [0.0], upper + [
                (ramp_s + 4 * ramp_u_s) / ms]
        for _, _, _, p, rise_mid, fall_mid in segs:
            delay = tau0 * math.log(2) / ms
            width = (fall_mid - rise_mid) / ms
            q0 += [p.low_v, p.high_v - p.low_v, rise_mid / ms - delay, fall_mid / ms - delay]
            lower += [p.low_v - 1.0, 0.2 * (p.high_v - p.low_v), rise_mid / ms - 2.0,
                      rise_mid / ms + 0.2 * width]
            upper += [p.low_v + 1.0, 3.0 * (p.high_v - p.low_v), rise_mid / ms + 1.0,
                      fall_mid / ms + 1.0]
        start = np.clip(q0, np.array(lower) + 1e-9, np.array(upper) - 1e-9)
        try:
            sol = least_squares(residuals, start, bounds=(lower, upper))
        except (ValueError, np.linalg.LinAlgError) as err:
            return FrontEndFit((), (), math.nan, math.nan, f"fit failed: {err}")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    jac = best.jac
    try:
        cov = sigma**2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return FrontEndFit((), (), math.nan, math.nan, "fit singular")
    dof = max(best.fun.size - best.x.size, 1)
    chi2 = 2 * best.cost / sigma**2 / dof
    if not chi2 < 25:
        return FrontEndFit((), (), math.nan, math.nan,
                           f"front-end model does not fit the pulses (chi2/dof {chi2:.1f})")
    q, var = best.x, np.diag(cov)
    times = tuple(segs[j][1] + q[k0 + 2 + 4 * j] * ms for j in range(len(segs)))
    us = tuple(math.sqrt(max(var[k0 + 2 + 4 * j], 0.0)) * ms for j in range(len(segs)))
    ramp = (float(q[1] * ms), float(math.sqrt(max(var[1], 0.0)) * ms)) if free_ramp else (
        ramp_s, 0.0)
    return FrontEndFit(times, us, float(q[0] * ms), float(math.sqrt(max(var[0], 0.0)) * ms),
                       ramp_s=ramp[0], ramp_u_s=ramp[1])
