"""The braking steps of the chain: reflector edges (through the light barrier's front end), the
5 m calibration (with the Correvit's height change, and its height correction where the vehicle's
calibration gives a sensitivity), the kinematics from the trigger to standstill, the brake
pressure, the distance from the brake onset and the run's estimate of the Correvit's latency
and height sensitivity (pooled by the campaign, :mod:`brake_campaign.process.pooling`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from brake_campaign.campaign.vehicle import VehicleConfig
from brake_campaign.process import qc
from brake_campaign.process._signal import derivative, linear_fit, lowpass, window
from brake_campaign.process.base import (
    NAN,
    Event,
    Metrics,
    Part,
    RunInputs,
    event_row,
    finite_or_nan,
)
from brake_campaign.process.columns import WHEELS
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.speed.body_height import correvit_height_m, height_corrected_speed
from brake_campaign.process.speed.calibration import DropoutSpan, bridge_dropouts, calibrate
from brake_campaign.process.speed.edge_frontend import fit_edges
from brake_campaign.process.speed.events import Pulse, check_pulse_count, find_pulses
from brake_campaign.process.speed.kinematics import (
    BrakingKinematics,
    braking_kinematics,
    corrected_distance,
    corrected_distance_with_delay,
    corrected_velocity_integral,
    onset_distance,
)
from brake_campaign.process.speed.latency import LatencyEstimate, ar1_coefficient, estimate_latency
from brake_campaign.process.speed.pressure import PressureFeatures, pressure_features

# ---------------------------------------------------------------- light barrier


@dataclass(frozen=True)
class Edges(Part):
    """The reflector pulses; ``edge_1_s``, ``edge_2_s`` NaN unless exactly two were found."""

    pulses: tuple[Pulse, ...] = ()
    edge_1_s: float = NAN
    edge_2_s: float = NAN


def light_barrier_step(inp: RunInputs, *, reflector_gap_m: float,
                       vehicle: VehicleConfig | None = None) -> Edges:
    """The reflector pulses and their edges; the front end's priors are the vehicle's bench
    calibration where ``vehicle.toml`` has one, else the options' wide ones."""
    o = inp.options
    lb = inp.signals.get("light_barrier_v")
    if lb is None:
        return Edges(flags=(qc.flag("light_barrier_missing",
                                    "light_barrier_v absent or all NaN"),))
    pulses = find_pulses(inp.t, lb, o)
    flags = tuple(check_pulse_count(pulses))
    if len(pulses) != 2:
        return Edges(flags=flags, pulses=tuple(pulses))
    metrics: Metrics = {}
    if o.light_barrier_frontend == "first_order":
        lb_cal = vehicle.light_barrier_calibration if vehicle is not None else None
        wide = (o.light_barrier_beam_width_m, o.light_barrier_beam_width_u_m,
                o.light_barrier_tau_s, o.light_barrier_tau_u_s)
        priors = wide if lb_cal is None else (lb_cal.beam_width_m, lb_cal.beam_width_u_m,
                                              lb_cal.tau_s, lb_cal.tau_u_s)
        fitted, fit_metrics, fit_flags = _front_end_edges(inp.t, lb, pulses, priors,
                                                          reflector_gap_m)
        source = (lb_cal.source() if lb_cal is not None
                  else "the processing's wide priors (assumed; no data sheet)")
        off = _prior_off(fit_metrics, priors) if lb_cal is not None else ""
        if lb_cal is not None and (fit_flags or off):
            fitted, fit_metrics, fit_flags = _front_end_edges(inp.t, lb, pulses, wide,
                                                              reflector_gap_m)
            why = off or "the fit with it failed"
            flags += (qc.flag("light_barrier_prior_off",
                              f"the pulses contradict the light barrier's calibration ({why});"
                              " refitted with the wide priors"),)
            source = "the processing's wide priors: the pulses contradict " + source
        pulses = fitted
        metrics.update(fit_metrics)
        flags += fit_flags
        metrics["light_barrier_prior_source"] = source
    p1, p2 = pulses
    metrics.update({"reflector_edge_1_s": p1.edge_time_s, "reflector_edge_2_s": p2.edge_time_s,
                    "reflector_edge_1_u_s": p1.edge_uncertainty_s,
                    "reflector_edge_2_u_s": p2.edge_uncertainty_s})
    events = (event_row("reflector_edge_1", p1.edge_time_s, p1.edge_uncertainty_s)
              + event_row("reflector_edge_2", p2.edge_time_s, p2.edge_uncertainty_s))
    return Edges(metrics=metrics, flags=flags, events=events, pulses=tuple(pulses),
                 edge_1_s=p1.edge_time_s, edge_2_s=p2.edge_time_s)


def _front_end_edges(t: np.ndarray, lb: np.ndarray, pulses: list[Pulse],
                     priors: tuple[float, float, float, float], reflector_gap_m: float
                     ) -> tuple[list[Pulse], Metrics, tuple[str, ...]]:
    """The pulses with their edges through the analog front end (:mod:`..edge_frontend`),
    ``priors`` the beam width [m] and the time constant [s] with their standard uncertainties;
    the midpoint crossings, with a QC warning, where the fit cannot be used."""
    interval = pulses[1].edge_time_s - pulses[0].edge_time_s
    speed = reflector_gap_m / interval if interval > 0 else math.nan
    if not speed > 0:
        return pulses, {}, ()
    beam, beam_u, tau, tau_u = priors
    fit = fit_edges(t, lb, pulses, ramp_s=beam / speed, ramp_u_s=beam_u / speed,
                    tau_prior_s=tau, tau_prior_u_s=tau_u)
    if fit.problem:
        return pulses, {}, (qc.flag("edge_fit_failed", f"{fit.problem}; the midpoint crossings "
                                    "are used, late by the front end's delay"),)
    out = [dataclasses.replace(p, edge_time_s=te, edge_uncertainty_s=ue)
           for p, te, ue in zip(pulses, fit.edge_times_s, fit.edge_uncertainties_s, strict=True)]
    return out, {"light_barrier_tau_s": fit.tau_s, "light_barrier_tau_u_s": fit.tau_u_s,
                 "light_barrier_beam_width_m": fit.ramp_s * speed,
                 "light_barrier_beam_width_u_m": fit.ramp_u_s * speed}, ()


#: a fitted beam width or time constant this many of the prior's uncertainties off it
#: contradicts the prior
PRIOR_OFF_U = 3.0


def _prior_off(fit_metrics: Metrics, priors: tuple[float, float, float, float]) -> str:
    """Why the fitted front end contradicts its priors, or ``""``."""
    beam, beam_u, tau, tau_u = priors
    b, t = fit_metrics.get("light_barrier_beam_width_m"), fit_metrics.get("light_barrier_tau_s")
    why = []
    if isinstance(b, float) and math.isfinite(b) and abs(b - beam) > PRIOR_OFF_U * beam_u:
        why.append(f"beam {b * 1e3:.1f} mm against {beam * 1e3:.1f} ± {beam_u * 1e3:.1f} mm")
    if isinstance(t, float) and math.isfinite(t) and abs(t - tau) > PRIOR_OFF_U * tau_u:
        why.append(f"time constant {t * 1e3:.2f} ms against {tau * 1e3:.2f} ± "
                   f"{tau_u * 1e3:.2f} ms")
    return "; ".join(why)


# ---------------------------------------------------------------- calibration


@dataclass(frozen=True)
class Calibration(Part):
    """The 5 m calibration: factor, calibrated and smoothed speed [m/s], deceleration; the
    height correction's change of the Correvit's height [m] and the body's pitch [rad] (empty
    where not corrected), and the factor's relative uncertainty without the gap's [1]."""

    factor: float = NAN
    speed_mps: np.ndarray = field(default_factory=lambda: np.empty(0))
    smoothed_mps: np.ndarray = field(default_factory=lambda: np.empty(0))
    deceleration_mps2: np.ndarray = field(default_factory=lambda: np.empty(0))
    dropouts: tuple[DropoutSpan, ...] = ()
    height_change_m: np.ndarray = field(default_factory=lambda: np.empty(0))
    pitch_rad: np.ndarray = field(default_factory=lambda: np.empty(0))
    #: the Correvit's speed noise [m/s] and its AR(1) coefficient, before the trigger
    noise_mps: float = NAN
    noise_ar1: float = NAN
    #: the Correvit's mean height over the gap from the travels' zero [m] (0: not known)
    height_gap_m: float = 0.0
    #: the height sensitivity the speed was corrected with [1/m] (the vehicle's calibration;
    #: 0 where the campaign estimates it, or where not corrected)
    height_per_m: float = 0.0

    @property
    def calibrated(self) -> bool:
        """Whether the 5 m factor was found."""
        return math.isfinite(self.factor)

    @property
    def finite_speed(self) -> bool:
        """Whether the calibrated speed is finite throughout."""
        return bool(np.isfinite(self.speed_mps).all())


def applied_height_sensitivity(options: ProcessOptions, vehicle: VehicleConfig) -> float:
    """The height sensitivity a run's speed is corrected with before the campaign's estimate
    [1/m]: the vehicle's calibration where it has one and the correction is on, else 0."""
    cal = vehicle.correvit_height_calibration
    on = options.correvit_height_correction and not options.correvit_height_assumed_nil
    return cal.height_per_m if on and cal is not None else 0.0


def calibration_step(inp: RunInputs, edges: Edges, *, reflector_gap_m: float,
                     vehicle: VehicleConfig) -> Calibration:
    """The Correvit's height correction and 5 m calibration
    (:mod:`~brake_campaign.process.speed.calibration`)."""
    o, n = inp.options, inp.n
    vc = inp.signals.get("speed_correvit_mps")
    flags: tuple[str, ...] = ()
    metrics: Metrics = {}
    events: tuple[Event, ...] = ()
    dropouts: tuple[DropoutSpan, ...] = ()
    k = NAN
    speed = inp.nan()
    dh, pitch, h_gap = np.empty(0), np.empty(0), 0.0
    c_applied = 0.0
    valid = inp.signals.get("correvit_valid")
    never_valid = vc is not None and valid is not None and not bool(np.any(valid > 0.5))
    if vc is None or never_valid:
        # a Correvit that says its speed is invalid throughout has no speed either (it was a
        # warning, while an all-NaN one failed)
        flags = (qc.flag("correvit_missing", "speed_correvit_mps absent or all NaN" if
                         vc is None else "correvit_valid is 0 throughout: no valid speed"),)
        vc = None
        bridged = np.zeros(n, dtype=bool)
    else:
        height_flags: list[str] = []
        height = _height_change(inp, vc, edges, height_flags, vehicle)
        flags = tuple(height_flags)
        if height is not None:
            dh, pitch, h_gap = height
            c_applied = applied_height_sensitivity(o, vehicle)
            if c_applied:
                vc = height_corrected_speed(vc, dh, c_applied)
        cal = calibrate(inp.t, vc, inp.signals.get("correvit_valid"), edges.edge_1_s,
                        edges.edge_2_s, reflector_gap_m=reflector_gap_m,
                        accel_mps2=inp.signals.get("a_x_body_mps2"), options=o)
        flags += tuple(cal.flags)
        k, speed, bridged = cal.factor, cal.speed_calibrated_mps, cal.bridged
        durations = [d.duration_s for d in cal.dropouts]
        metrics = {"calibration_factor": finite_or_nan(k),
                   "correvit_distance_gap_m": finite_or_nan(cal.correvit_distance_m),
                   "correvit_dropouts": len(cal.dropouts),
                   "correvit_invalid_s": float(sum(durations)),
                   "correvit_longest_dropout_s": max(durations) if durations else 0.0}
        events = tuple(e for d in cal.dropouts
                       for e in event_row("correvit_dropout", d.start_s, d.duration_s))
        dropouts = tuple(cal.dropouts)
    finite = bool(np.isfinite(speed).all())
    smoothed = lowpass(speed, inp.fs, o.speed_smoothing_hz) if finite else speed
    decel = -derivative(smoothed, inp.t) if finite else inp.nan()
    derived = {"speed_calibrated_mps": speed if math.isfinite(k) else inp.nan(),
               "correvit_bridged": bridged, "deceleration_mps2": decel}
    if dh.size:
        derived["correvit_height_change_m"] = dh
    noise, ar1 = NAN, NAN
    if math.isfinite(k) and finite and math.isfinite(edges.edge_2_s):
        t_to = edges.edge_2_s
        t_from = t_to - max(o.initial_speed_slope_window_s, o.initial_speed_window_s)
        ar1 = ar1_coefficient(inp.t, speed, t_from, t_to)
        seg = window(inp.t, t_from, t_to)
        _, _, noise = linear_fit(inp.t[seg], speed[seg], t_to)
        metrics.update(correvit_noise_mps=finite_or_nan(noise),
                       correvit_noise_ar1=finite_or_nan(ar1))
    if math.isfinite(k):
        metrics.update(correvit_height_gap_m=h_gap if dh.size else NAN,
                       correvit_height_per_m_applied=c_applied,
                       calibration_factor_static=k * (1.0 - c_applied * h_gap))
    return Calibration(metrics=metrics, flags=flags, events=events, derived=derived, factor=k,
                       speed_mps=speed, smoothed_mps=smoothed, deceleration_mps2=decel,
                       dropouts=dropouts, height_change_m=dh, pitch_rad=pitch,
                       noise_mps=noise, noise_ar1=ar1, height_gap_m=h_gap,
                       height_per_m=c_applied)


def _height_change(inp: RunInputs, vc: np.ndarray, edges: Edges, flags: list[str],
                   vehicle: VehicleConfig) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The Correvit's height change [m] and the body's pitch [rad] from the gap's
    (:mod:`..body_height`) and its height over the gap from the travels' zero [m], or None
    where the travels or the edges are missing (with a QC warning where a suspension travel
    is). Computed whether or not the speed is corrected for the height: the pitch corrects
    the accelerometer the latency is estimated against."""
    o = inp.options
    travel = {w: inp.signals.get(f"s_susp_{w}_m") for w in WHEELS}
    missing = [w.upper() for w, x in travel.items() if x is None or not np.isfinite(x).all()]
    if missing or not (math.isfinite(edges.edge_1_s) and math.isfinite(edges.edge_2_s)):
        if missing:
            flags.append(qc.flag("correvit_height_uncorrected",
                                 "suspension travel absent or incomplete at "
                                 + ", ".join(missing) + ": neither the Correvit's height nor "
                                 "the body's pitch is known (no height correction, the "
                                 "accelerometer not corrected for the pitch)"))
        return None
    bridged, _, _ = bridge_dropouts(inp.t, vc, inp.signals.get("correvit_valid"))
    if not np.isfinite(bridged).all():
        return None
    decel = -derivative(lowpass(bridged, inp.fs, o.speed_smoothing_hz), inp.t)
    h, pitch = correvit_height_m(
        {w: x for w, x in travel.items() if x is not None}, decel,
        behind_rear_axle_m=vehicle.correvit_behind_rear_axle_m, mass_kg=vehicle.mass_kg,
        cg_height_m=vehicle.cg_height_m, wheelbase_m=vehicle.wheelbase_m,
        tire_stiffness_npm=vehicle.tire_vertical_stiffness_npm)
    gap = window(inp.t, edges.edge_1_s, edges.edge_2_s)
    if gap.stop - gap.start < 1:
        return None
    h_gap = float(np.mean(h[gap]))
    return h - h_gap, pitch - float(np.mean(pitch[gap])), h_gap


# ---------------------------------------------------------------- braking kinematics


@dataclass(frozen=True)
class Kinematics(Part):
    """The braking from the trigger (the second reflector) to standstill."""

    kinematics: BrakingKinematics = field(default_factory=lambda: BrakingKinematics(NAN))
    #: the deceleration's onset (trigger plus delay) [s]; the trigger where the delay is unknown
    braking_from_s: float = NAN
    #: standstill [s], else the end of the recording
    end_s: float = NAN

    @property
    def trigger_s(self) -> float:
        """The trigger, the second reflector's edge [s]."""
        return self.kinematics.t_trigger_s

    @property
    def mfdd_window_s(self) -> tuple[float, float]:
        """Start and end of the MFDD window [s]."""
        return self.kinematics.t_mfdd_start_s, self.kinematics.t_mfdd_end_s


def initial_speed_light_barrier(t: np.ndarray, speed_mps: np.ndarray, edges: Edges, *,
                                reflector_gap_m: float, slope_window_s: float) -> float:
    """v0 from the light barrier [m/s]: the gap over the edges' interval, the mean speed
    over the gap, plus the calibrated speed's slope over ``slope_window_s`` before the trigger
    times half the interval (the speed at the gap's end)."""
    interval = edges.edge_2_s - edges.edge_1_s
    if not interval > 0:
        return NAN
    seg = window(t, edges.edge_2_s - slope_window_s, edges.edge_2_s)
    _, slope, _ = linear_fit(t[seg], speed_mps[seg], edges.edge_2_s)
    return reflector_gap_m / interval + (slope if math.isfinite(slope) else 0.0) * interval / 2


def kinematics_step(inp: RunInputs, edges: Edges, cal: Calibration, *,
                    nominal_speed_mps: float, reflector_gap_m: float) -> Kinematics:
    """v0, distance, MFDD, VI and their corrections from the trigger to standstill
    (:mod:`~brake_campaign.process.speed.kinematics`)."""
    o, t = inp.options, inp.t
    usable = cal.calibrated and cal.finite_speed
    t_trig = edges.edge_2_s if cal.calibrated else NAN
    v0_lb = (initial_speed_light_barrier(t, cal.speed_mps, edges,
                                         reflector_gap_m=reflector_gap_m,
                                         slope_window_s=o.initial_speed_slope_window_s)
             if usable and o.initial_speed_method == "light_barrier" else None)
    kin = (braking_kinematics(t, cal.speed_mps, t_trig, o, cal.smoothed_mps,
                              initial_speed_mps=v0_lb) if usable
           else BrakingKinematics(t_trig))
    v0, s, t_d = kin.initial_speed_mps, kin.braking_distance_m, kin.delay_to_deceleration_s
    braking_from = kin.t_trigger_s + t_d if math.isfinite(t_d) else kin.t_trigger_s
    if usable:
        speed = cal.speed_mps
        dist = np.cumsum(np.concatenate(([0.0], np.diff(t) * 0.5 * (speed[1:] + speed[:-1]))))
        distance = dist - np.interp(t_trig, t, dist)
    else:
        distance = inp.nan()
    metrics: Metrics = {
        "initial_speed_mps": finite_or_nan(v0), "braking_distance_m": finite_or_nan(s),
        "stopping_time_s": finite_or_nan(kin.stopping_time_s),
        "mfdd_mps2": finite_or_nan(kin.mfdd_mps2),
        "mean_deceleration_mps2": finite_or_nan(kin.mean_deceleration_mps2),
        "delay_to_deceleration_s": finite_or_nan(t_d),
        "velocity_integral_m2ps": finite_or_nan(kin.velocity_integral_m2ps),
        "initial_speed_kmh": finite_or_nan(v0) * 3.6}
    if math.isfinite(s) and v0 > 0:
        metrics["braking_distance_corrected_m"] = corrected_distance(s, v0, nominal_speed_mps)
        if math.isfinite(t_d):
            metrics["braking_distance_corrected_delay_m"] = corrected_distance_with_delay(
                s, v0, nominal_speed_mps, t_d)
            metrics["velocity_integral_corrected_m2ps"] = corrected_velocity_integral(
                kin.velocity_integral_m2ps, v0, nominal_speed_mps, t_d)
    t_stop = kin.t_standstill_s
    v0_known = finite_or_nan(v0)
    events = (event_row("deceleration_onset", braking_from if math.isfinite(t_d) else NAN, t_d)
              + event_row("mfdd_start", kin.t_mfdd_start_s, o.mfdd_start_fraction * v0_known)
              + event_row("mfdd_end", kin.t_mfdd_end_s, o.mfdd_end_fraction * v0_known)
              + event_row("standstill", t_stop, s))
    return Kinematics(metrics=metrics, flags=tuple(kin.flags), events=events,
                      derived={"distance_m": distance}, kinematics=kin,
                      braking_from_s=braking_from,
                      end_s=t_stop if math.isfinite(t_stop) else float(t[-1]))


# ---------------------------------------------------------------- brake pressure


@dataclass(frozen=True)
class Pressure(Part):
    """The brake-pressure features of the run."""

    features: PressureFeatures = field(default_factory=PressureFeatures)


def pressure_step(inp: RunInputs, kin: Kinematics) -> Pressure:
    """The master-cylinder pressure's rise, gradient and release
    (:mod:`~brake_campaign.process.speed.pressure`)."""
    p_bmc = inp.signals.get("p_bmc_bar")
    if p_bmc is None:
        return Pressure(flags=(qc.flag("pressure_missing", "p_bmc_bar absent or all NaN: no "
                                       "delay to pressure, no pressure gradient, no release "
                                       "check"),))
    t_trig = kin.trigger_s
    if not math.isfinite(t_trig):
        return Pressure()
    pf = pressure_features(inp.t, p_bmc, t_trig, kin.end_s, inp.options)
    metrics = {"delay_to_pressure_s": finite_or_nan(pf.t_rise_s - t_trig),
               "pressure_gradient_start_barps": finite_or_nan(pf.gradient_start_barps),
               "brake_pressure_level_bar": finite_or_nan(pf.level_bar)}
    events = event_row("pressure_rise", pf.t_rise_s, pf.level_bar)
    if math.isfinite(pf.t_release_s):
        events += event_row("brake_release", pf.t_release_s,
                         float(np.interp(pf.t_release_s, inp.t, p_bmc)))
    return Pressure(metrics=metrics, events=events, features=pf)


# ---------------------------------------------------------------- distance from the onset


def onset_step(inp: RunInputs, cal: Calibration, kin: Kinematics, pressure: Pressure, *,
               nominal_speed_mps: float) -> Part:
    """ISO 21994's braking distance from the brake onset, the pressure rise."""
    k = kin.kinematics
    t_on = pressure.features.t_rise_s
    if not (cal.calibrated and cal.finite_speed and math.isfinite(t_on)):
        return Part()
    s_on, v_on = onset_distance(inp.t, cal.speed_mps, kin.trigger_s, t_on,
                                k.braking_distance_m, k.initial_speed_mps,
                                inp.signals.get("a_x_body_mps2"))
    metrics: Metrics = {"braking_distance_onset_m": finite_or_nan(s_on),
                        "speed_at_onset_mps": finite_or_nan(v_on)}
    if math.isfinite(s_on) and v_on > 0:
        metrics["braking_distance_onset_corrected_m"] = corrected_distance(
            s_on, v_on, nominal_speed_mps)
    return Part(metrics=metrics)


# ---------------------------------------------------------------- Correvit latency


@dataclass(frozen=True)
class CorrevitLatency(Part):
    """The run's estimate of the Correvit's latency and, where the speed's height change is
    known and the correction is on, of its height sensitivity beyond the one applied."""

    estimate: LatencyEstimate = field(
        default_factory=lambda: LatencyEstimate(NAN, NAN, NAN, "not estimated"))


def latency_step(inp: RunInputs, cal: Calibration, kin: Kinematics, pressure: Pressure
                 ) -> CorrevitLatency:
    """The run's estimate of the Correvit's latency (and height sensitivity) against
    ``a_x_body`` (:mod:`..latency`); the accelerometer is corrected for the body's pitch
    whenever the suspension travels give it, whether or not the speed is corrected for the
    height. The sensitivity is fitted even with the correction off: the campaign then holds it
    at 0 within the data sheet's bound, and the latency given that (what a sensitivity the fit
    ignored would have moved it by is in the budget)."""
    o = inp.options
    if o.correvit_latency == "none":
        return CorrevitLatency()
    a_x = inp.signals.get("a_x_body_mps2")
    vc = inp.signals.get("speed_correvit_mps")
    t_on = pressure.features.t_rise_s
    if not math.isfinite(t_on):
        t_on = kin.braking_from_s
    t_stop = kin.kinematics.t_standstill_s
    if a_x is None or vc is None or not cal.calibrated or not math.isfinite(t_stop):
        est = LatencyEstimate(NAN, NAN, NAN, "no accelerometer, Correvit or standstill")
    else:
        # the accelerometer is the reference: dropouts bridged linearly, not with it
        v, bridged, _ = bridge_dropouts(inp.t, vc, inp.signals.get("correvit_valid"))
        known = cal.height_change_m.size > 0
        if known and cal.height_per_m:
            v = height_corrected_speed(v, cal.height_change_m, cal.height_per_m)
        est = estimate_latency(
            inp.t, cal.factor * v, a_x,
            t_from_s=t_on - o.correvit_latency_before_onset_s,
            t_to_s=t_stop - o.correvit_latency_before_standstill_s, ar1=cal.noise_ar1,
            max_lag_s=o.correvit_latency_max_s,
            pitch_rad=cal.pitch_rad if known else None,
            height_change_m=cal.height_change_m if known
            and not o.correvit_height_assumed_nil else None,
            smoothing_hz=o.speed_smoothing_hz, valid=~bridged)
    flags = (() if not est.problem else
             (qc.flag("latency_not_estimated", f"Correvit latency not estimated: {est.problem}"
                      "; its prior range is carried as an uncertainty"),))
    c_run = cal.height_per_m + est.height_per_m if est.joint else NAN
    return CorrevitLatency(metrics={"correvit_latency_run_s": finite_or_nan(est.latency_s),
                                    "correvit_latency_run_u_s": finite_or_nan(est.latency_u_s),
                                    "correvit_latency_run_at_bound": int(est.at_bound),
                                    "correvit_height_run_per_m": finite_or_nan(c_run),
                                    "correvit_height_run_u_per_m":
                                        finite_or_nan(est.height_u_per_m),
                                    "correvit_latency_height_corr_run":
                                        finite_or_nan(est.correlation)},
                           flags=flags, estimate=est)


def force_calibration(inp: RunInputs, cal: Calibration, latency: CorrevitLatency, *,
                      vehicle: VehicleConfig) -> Calibration:
    """The calibrated speed [m/s] and deceleration [m/s²] the wheel-force steps use: corrected
    for the Correvit's height with the run's own joint estimate of the sensitivity where the
    campaign estimates it (``cal`` as it is where the vehicle's calibration corrected it, where
    the correction is off or assumed nil, or where the run gave no estimate).

    The campaign's pooled sensitivity corrects the runs table's responses after every run is
    processed (:mod:`brake_campaign.process.pooling`), too late for the forces: without a
    correction here the deceleration read the body's pitch, ``1 − c Δh`` with Δh 7-8 cm
    during the braking, and Σ F_B = m a came out 0.7-1.0 % low on simulated runs (c 0.084 per
    m). One run's estimate scatters by about 0.005 per metre, 0.04 % of the deceleration.
    """
    o, est = inp.options, latency.estimate
    on = o.correvit_height_correction and not o.correvit_height_assumed_nil
    if (not on or vehicle.correvit_height_calibration is not None or not est.joint
            or not cal.height_change_m.size or not cal.finite_speed):
        return cal
    c_run = cal.height_per_m + est.height_per_m
    dh = cal.height_change_m
    # undo the applied sensitivity, then correct with the run's (the module's one model)
    speed = height_corrected_speed(cal.speed_mps * (1.0 - cal.height_per_m * dh), dh, c_run)
    smoothed = lowpass(speed, inp.fs, o.speed_smoothing_hz)
    return dataclasses.replace(cal, speed_mps=speed, smoothed_mps=smoothed,
                               deceleration_mps2=-derivative(smoothed, inp.t),
                               height_per_m=c_run)
