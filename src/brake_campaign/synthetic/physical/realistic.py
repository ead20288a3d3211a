"""Sensors as they are: what the instruments add beyond the estimators' assumptions.

:mod:`brake_campaign.synthetic.physical.sensors` models the instruments the way the processing
assumes them (a logistic light-barrier edge crossing its midpoint at the true passing time, a
Correvit that is a scale factor plus white noise, exactly 5.000 m between the reflectors, CAN
frames stamped when they were sampled). This module is the simulator's default: it makes the
simulated world harder than those assumptions, in the ways real instruments are (the numbers are
ours, within the data-sheet orders of magnitude, and deliberately wider than the processing's
priors; drawn per campaign, per test day or per run from :class:`SensorRanges`, which a TOML
file can set, and every draw goes into the truth table):

* **Light barrier**: the reflector's edge crosses a beam of finite width ``b``, so the light
  seen rises as a ramp over ``b / v`` (beam 2-40 mm: 0.07-1.4 ms at 100 km/h), half way when
  the beam's centre is on the edge (the true passing time); the photodiode's analog front end
  is a first-order low-pass (time constant 0.05-0.6 ms), which delays and rounds the edge; the
  sun adds a slowly varying offset (up to 0.3 V, periods of 2-20 s). The response of the front
  end to the piecewise-linear light is computed in closed form at the sample times
  (:func:`ramp_response`).
* **Correvit**: the speed reaches the Autobox ``latency`` late (1-3 ms, fixed per vehicle
  set-up, i.e. per campaign); its noise is a first-order (AR(1)) process of correlation time
  8-12 ms and 0.03 m/s standard deviation; its scale depends on its height above the road,
  ``scale · (1 − c · Δh)`` with ``c`` from −0.1 to +0.1 per metre (zero, both signs and up to
  0.1 % per cm: no data sheet we found states it, see :class:`SensorRanges`) and ``Δh`` the
  rear bumper's height change above the road, from the body's heave and pitch and the road's
  profile under the bumper (:func:`bumper_height_change_m`); the scale belongs to the mounted
  sensor: one per test day (sd 0.3 % between mountings) with 0.01 % from run to run; dropouts
  as the ideal model has them.
* **Reflectors**: the gap is 5.000 m ± 5 mm (uniform) per test day, the tape placement of that
  day; the braking machine starts 20-40 ms (per day) after the trigger reflector's edge, with
  3 ms scatter from run to run (so the trigger is not the brake onset).
* **CAN**: every frame's timestamp is late by the bus and logger latency, 0-10 ms fixed per
  campaign, plus a jitter of up to 1 ms (uniform) per frame.
* **Measuring rim**: its analog front end (amplifier and anti-alias filter) delays every channel
  by 0.2-0.8 ms per campaign, ``Sync`` and the forces alike, so that an alignment through the
  Sync edges cancels it; the rim's mechanics
  (:class:`~brake_campaign.synthetic.physical.rim_dynamics.TwoMassRimDynamics`) carry no delay of
  their own, and the 4-post rig, which aligns its records through the same Sync input, measures
  the mechanics only.

Pure functions of arrays and a :class:`numpy.random.Generator`, no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal as sps

from brake_campaign.synthetic.physical.sensors import (
    CorrevitModel,
    Dropout,
    apply_dropouts,
    draw_dropouts,
)

# ---------------------------------------------------------------------------------------------
# the drawn set-up


@dataclass(frozen=True)
class SensorRanges:
    """Ranges of the per-campaign, per-day and per-run sensor draws (module docstring).

    A pair ``(lo, hi)`` is drawn uniformly (``lo == hi`` fixes the value); a single number is
    used as it is. A lab simulates its own sensors with a TOML file of these keys
    (:func:`brake_campaign.synthetic.physical.sensor_file.load_sensor_ranges`,
    ``brake-campaign simulate --sensors FILE``).

    Attributes
    ----------
    lb_tau_s : (float, float)
        Time constant of the light barrier's analog front end, per campaign [s]. Wider than the
        processing's prior (``light_barrier_tau_s`` 0.2 ± 0.06 ms): the simulated world does
        not follow the estimator's assumption.
    lb_beam_width_m : (float, float)
        Width of the light barrier's beam (light spot) on the reflector, per campaign [m];
        2-40 mm, far wider than the processing's prior of 5.5 ± 1.45 mm (a 40 mm spot happens).
    lb_sunlight_max_v : float
        Largest sunlight offset of a run [V].
    lb_sunlight_period_s : (float, float)
        Periods of the sunlight offset's three sines [s].
    correvit_latency_s : (float, float)
        The Correvit's latency behind the Autobox, per campaign [s].
    correvit_noise_sd_mps : float
        Standard deviation of the Correvit's coloured noise [m/s].
    correvit_noise_tau_s : (float, float)
        Correlation time of that noise, per campaign [s].
    correvit_height_per_m : (float, float)
        The Correvit's height sensitivity ``c``, per campaign [1/m]: its scale is
        ``1 − c Δh``. No data sheet we could find states one (its optics may make it nil), so
        the default spans zero and both signs up to the order of magnitude named before,
        ±0.1 % per cm; a lab with a data sheet or a calibration narrows it.
    correvit_mount_sd : float
        Relative standard deviation of the Correvit's scale between mountings (test days) [1].
    correvit_run_sd : float
        Relative standard deviation of its scale from run to run [1].
    reflector_gap_tolerance_m : float
        Half width of the uniform error of the day's taped reflector gap [m].
    trigger_delay_day_s : (float, float)
        The braking machine's start after the trigger edge, per test day [s].
    trigger_delay_run_sd_s : float
        Its scatter from run to run [s].
    can_latency_s : (float, float)
        CAN logger latency, per campaign [s].
    can_jitter_s : float
        Largest CAN timestamp jitter (uniform from 0) [s].
    rim_frontend_delay_s : (float, float)
        Delay of the measuring rim's analog front end, per campaign [s].
    """

    lb_tau_s: tuple[float, float] = (0.05e-3, 0.6e-3)
    lb_beam_width_m: tuple[float, float] = (0.002, 0.040)
    lb_sunlight_max_v: float = 0.3
    lb_sunlight_period_s: tuple[float, float] = (2.0, 20.0)
    correvit_latency_s: tuple[float, float] = (1.0e-3, 3.0e-3)
    correvit_noise_sd_mps: float = 0.03
    correvit_noise_tau_s: tuple[float, float] = (0.008, 0.012)
    correvit_height_per_m: tuple[float, float] = (-0.10, 0.10)
    correvit_mount_sd: float = 0.003
    correvit_run_sd: float = 1.0e-4
    reflector_gap_tolerance_m: float = 0.005
    trigger_delay_day_s: tuple[float, float] = (0.020, 0.040)
    trigger_delay_run_sd_s: float = 0.003
    can_latency_s: tuple[float, float] = (0.0, 0.010)
    can_jitter_s: float = 1.0e-3
    rim_frontend_delay_s: tuple[float, float] = (0.2e-3, 0.8e-3)


@dataclass(frozen=True)
class CampaignSensors:
    """What is fixed for a campaign (one vehicle set-up, one mounted rim)."""

    lb_tau_s: float
    lb_beam_width_m: float
    correvit_latency_s: float
    correvit_noise_sd_mps: float
    correvit_noise_tau_s: float
    correvit_height_per_m: float
    can_latency_s: float
    can_jitter_s: float
    rim_frontend_delay_s: float

    def truth(self) -> dict[str, float]:
        """Truth-table columns (``sensor_`` + name)."""
        return {f"sensor_{k}": float(v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class DaySensors:
    """What is fixed for a test day: the Correvit's mounting, the tape, the braking machine."""

    correvit_scale_day: float
    reflector_gap_true_m: float
    trigger_delay_day_s: float


def draw_campaign_sensors(rng: np.random.Generator, ranges: SensorRanges | None = None
                          ) -> CampaignSensors:
    """Draw what is fixed for a campaign from ``ranges``."""
    r = ranges or SensorRanges()
    return CampaignSensors(
        lb_tau_s=float(rng.uniform(*r.lb_tau_s)),
        lb_beam_width_m=float(rng.uniform(*r.lb_beam_width_m)),
        correvit_latency_s=float(rng.uniform(*r.correvit_latency_s)),
        correvit_noise_sd_mps=r.correvit_noise_sd_mps,
        correvit_noise_tau_s=float(rng.uniform(*r.correvit_noise_tau_s)),
        correvit_height_per_m=float(rng.uniform(*r.correvit_height_per_m)),
        can_latency_s=float(rng.uniform(*r.can_latency_s)),
        can_jitter_s=r.can_jitter_s,
        rim_frontend_delay_s=float(rng.uniform(*r.rim_frontend_delay_s)))


def draw_day_sensors(n_days: int, correvit_base: float, nominal_gap_m: float,
                     rng: np.random.Generator, ranges: SensorRanges | None = None
                     ) -> list[DaySensors]:
    """Draw what is fixed for each of ``n_days`` test days around the campaign's Correvit scale and
    the nominal gap [m]."""
    r = ranges or SensorRanges()
    out = []
    for _ in range(n_days):
        out.append(DaySensors(
            correvit_scale_day=float(correvit_base * (1.0 + r.correvit_mount_sd
                                                      * rng.standard_normal())),
            reflector_gap_true_m=float(nominal_gap_m + rng.uniform(-1.0, 1.0)
                                       * r.reflector_gap_tolerance_m),
            trigger_delay_day_s=float(rng.uniform(*r.trigger_delay_day_s))))
    return out


# ---------------------------------------------------------------------------------------------
# light barrier


def ramp_response(t: np.ndarray, t_start: float, duration_s: float, tau_s: float) -> np.ndarray:
    """First-order low-pass (time constant ``tau_s``) response to a 0 -> 1 ramp [1].

    The ramp starts at ``t_start`` [s] and lasts ``duration_s`` [s]; the filter is at rest
    (0) before it. Closed form: the response to a unit-slope ramp is
    ``u − tau (1 − exp(−u / tau))`` for ``u = t − t_start >= 0``; the ramp is the difference
    of two such, scaled by ``1 / duration``.
    """
    t = np.asarray(t, dtype=np.float64)

    def unit_ramp(u: np.ndarray) -> np.ndarray:
        u = np.maximum(u, 0.0)
        if tau_s <= 0:
            return u
        return u - tau_s * (-np.expm1(-u / tau_s))

    if duration_s <= 0:       # a step
        u = np.maximum(t - t_start, 0.0)
        return -np.expm1(-u / tau_s) * (t >= t_start) if tau_s > 0 else (t >= t_start) * 1.0
    return (unit_ramp(t - t_start) - unit_ramp(t - t_start - duration_s)) / duration_s


def sunlight_offset_v(time_s: np.ndarray, rng: np.random.Generator, *, max_v: float,
                      period_s: tuple[float, float]) -> tuple[np.ndarray, float]:
    """A slowly varying sunlight offset [V] and its amplitude [V]: three sines, random phases.

    The amplitude is drawn in ``[0, max_v]`` (an overcast run reads almost none); the sum is
    scaled so that its peak-to-peak over the record spans the amplitude.
    """
    t = np.asarray(time_s, dtype=np.float64)
    amp = float(rng.uniform(0.0, max_v))
    periods = rng.uniform(*period_s, 3)
    phases = rng.uniform(0.0, 2 * np.pi, 3)
    x = sum(np.sin(2 * np.pi * t / p + ph) for p, ph in zip(periods, phases, strict=True))
    span = float(np.ptp(x)) if t.size > 1 else 1.0
    return amp * (x - x.min()) / (span if span > 0 else 1.0), amp


def light_barrier_v(time_s: np.ndarray, passes: Sequence[tuple[float, float]],
                    speeds_mps: Sequence[float], rng: np.random.Generator, *, low_v: float,
                    high_v: float, tau_s: float, beam_width_m: float, noise_sd_v: float,
                    sunlight_max_v: float, sunlight_period_s: tuple[float, float]
                    ) -> tuple[np.ndarray, float]:
    """Light-barrier voltage [V] through a finite beam, the analog front end and sunlight.

    ``passes`` holds ``(t_on, t_off)`` per reflector [s] (the beam's centre on the reflector's
    leading and trailing edge), ``speeds_mps`` the speed at each [m/s]. Returns the voltage and
    the sunlight amplitude [V].
    """
    t = np.asarray(time_s, dtype=np.float64)
    seen = np.zeros(t.size)
    for (t_on, t_off), v in zip(passes, speeds_mps, strict=True):
        w = beam_width_m / max(float(v), 0.1)
        near = slice(int(np.searchsorted(t, t_on - w)),
                     int(np.searchsorted(t, t_off + w + 40 * tau_s)))
        tt = t[near]
        seen[near] += (ramp_response(tt, t_on - w / 2, w, tau_s)
                       - ramp_response(tt, t_off - w / 2, w, tau_s))
    sun, amp = sunlight_offset_v(t, rng, max_v=sunlight_max_v, period_s=sunlight_period_s)
    v = low_v + (high_v - low_v) * seen + sun + noise_sd_v * rng.standard_normal(t.size)
    return v, amp


# ---------------------------------------------------------------------------------------------
# Correvit


def bumper_height_change_m(z_body_m: np.ndarray, pitch_rad: np.ndarray, arm_m: float,
                           road_z_m: np.ndarray | float = 0.0) -> np.ndarray:
    """Height above the road [m] of a body point ``arm_m`` [m] behind the CG, from static:
    heave + arm · pitch − the road's height under it.

    ``pitch_rad`` nose down positive lifts the rear.
    """
    return (np.asarray(z_body_m, dtype=np.float64) + arm_m * np.asarray(pitch_rad, np.float64)
            - np.asarray(road_z_m, dtype=np.float64))


def coloured_noise(n: int, sample_rate_hz: float, sd: float, tau_s: float,
                   rng: np.random.Generator) -> np.ndarray:
    """First-order (AR(1)) noise of standard deviation ``sd`` and correlation time ``tau_s``."""
    rho = math.exp(-1.0 / (sample_rate_hz * tau_s))
    e = sd * math.sqrt(1.0 - rho * rho) * rng.standard_normal(n)
    x0 = sd * rng.standard_normal()
    y, _ = sps.lfilter([1.0], [1.0, -rho], e, zi=[rho * x0])
    return y


def correvit(time_s: np.ndarray, speed_true_mps: np.ndarray, height_change_m: np.ndarray,
             rng: np.random.Generator, *, scale: float, latency_s: float, height_per_m: float,
             noise_sd_mps: float, noise_tau_s: float, sample_rate_hz: float,
             model: CorrevitModel | None = None
             ) -> tuple[np.ndarray, np.ndarray, list[Dropout]]:
    """Correvit speed [m/s], valid bit and dropouts: late, height-dependent, coloured noise.

    The sample at Autobox time ``t`` reads ``scale (1 − c Δh(t − L)) v(t − L)`` plus the noise;
    before the record start the true speed is held.
    """
    model = model or CorrevitModel()
    t = np.asarray(time_s, dtype=np.float64)
    seen_at = t - latency_s
    v = np.interp(seen_at, t, np.asarray(speed_true_mps, dtype=np.float64))
    dh = np.interp(seen_at, t, np.asarray(height_change_m, dtype=np.float64))
    out = scale * (1.0 - height_per_m * dh) * v
    out = out + coloured_noise(t.size, sample_rate_hz, noise_sd_mps, noise_tau_s, rng)
    dropouts = draw_dropouts(t.size, sample_rate_hz, model, rng)
    return out, apply_dropouts(out, dropouts), dropouts


# ---------------------------------------------------------------------------------------------
# CAN


def late_can_timestamps(timestamps_s: np.ndarray, rng: np.random.Generator, *, latency_s: float,
                        jitter_s: float) -> np.ndarray:
    """Logger timestamps [s] of frames sent at ``timestamps_s``: latency plus uniform jitter."""
    ts = np.asarray(timestamps_s, dtype=np.float64)
    return ts + latency_s + jitter_s * rng.uniform(size=ts.size)
