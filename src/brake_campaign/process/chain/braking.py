"""The braking steps of the chain: reflector edges, the 5 m calibration, the kinematics from
the trigger to standstill, and the brake pressure."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from brake_campaign.process import qc
from brake_campaign.process._signal import derivative, lowpass
from brake_campaign.process.calibration import Dropout, calibrate
from brake_campaign.process.chain.base import (
    NAN,
    Event,
    Metrics,
    Part,
    RunInputs,
    event_row,
    finite_or_nan,
)
from brake_campaign.process.events import Pulse, check_pulse_count, find_pulses
from brake_campaign.process.metrics import (
    BrakingKinematics,
    braking_kinematics,
    corrected_distance,
    corrected_distance_with_delay,
)
from brake_campaign.process.pressure import PressureFeatures, pressure_features

# ---------------------------------------------------------------- light barrier


@dataclass(frozen=True)
class Edges(Part):
    """The reflector pulses; ``edge_1_s``, ``edge_2_s`` NaN unless exactly two were found."""

    pulses: tuple[Pulse, ...] = ()
    edge_1_s: float = NAN
    edge_2_s: float = NAN


def light_barrier_step(inp: RunInputs) -> Edges:
    lb = inp.signals.get("light_barrier_v")
    if lb is None:
        return Edges(flags=(qc.flag("light_barrier_missing",
                                    "light_barrier_v absent or all NaN"),))
    pulses = find_pulses(inp.t, lb, inp.options)
    flags = tuple(check_pulse_count(pulses))
    if len(pulses) != 2:
        return Edges(flags=flags, pulses=tuple(pulses))
    p1, p2 = pulses
    metrics = {"reflector_edge_1_s": p1.edge_time_s, "reflector_edge_2_s": p2.edge_time_s,
               "reflector_edge_1_u_s": p1.edge_uncertainty_s,
               "reflector_edge_2_u_s": p2.edge_uncertainty_s}
    events = (event_row("reflector_edge_1", p1.edge_time_s, p1.edge_uncertainty_s)
              + event_row("reflector_edge_2", p2.edge_time_s, p2.edge_uncertainty_s))
    return Edges(metrics=metrics, flags=flags, events=events, pulses=tuple(pulses),
                 edge_1_s=p1.edge_time_s, edge_2_s=p2.edge_time_s)


# ---------------------------------------------------------------- calibration


@dataclass(frozen=True)
class Calibration(Part):
    """The 5 m calibration: factor, calibrated and smoothed speed [m/s], deceleration."""

    factor: float = NAN
    speed_mps: np.ndarray = field(default_factory=lambda: np.empty(0))
    smoothed_mps: np.ndarray = field(default_factory=lambda: np.empty(0))
    deceleration_mps2: np.ndarray = field(default_factory=lambda: np.empty(0))
    dropouts: tuple[Dropout, ...] = ()

    @property
    def calibrated(self) -> bool:
        return math.isfinite(self.factor)

    @property
    def finite_speed(self) -> bool:
        return bool(np.isfinite(self.speed_mps).all())


def calibration_step(inp: RunInputs, edges: Edges, *, reflector_gap_m: float) -> Calibration:
    o, n = inp.options, inp.n
    vc = inp.signals.get("speed_correvit_mps")
    flags: tuple[str, ...] = ()
    metrics: Metrics = {}
    events: tuple[Event, ...] = ()
    dropouts: tuple[Dropout, ...] = ()
    k = NAN
    speed = inp.nan()
    if vc is None:
        flags = (qc.flag("correvit_missing", "speed_correvit_mps absent or all NaN"),)
        bridged = np.zeros(n, dtype=bool)
    else:
        cal = calibrate(inp.t, vc, inp.signals.get("correvit_valid"), edges.edge_1_s,
                        edges.edge_2_s, reflector_gap_m=reflector_gap_m,
                        accel_mps2=inp.signals.get("a_x_body_mps2"), options=o)
        flags = tuple(cal.flags)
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
    return Calibration(metrics=metrics, flags=flags, events=events, derived=derived, factor=k,
                       speed_mps=speed, smoothed_mps=smoothed, deceleration_mps2=decel,
                       dropouts=dropouts)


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
        return self.kinematics.t_trigger_s

    @property
    def mfdd_window_s(self) -> tuple[float, float]:
        return self.kinematics.t_mfdd_start_s, self.kinematics.t_mfdd_end_s


def kinematics_step(inp: RunInputs, edges: Edges, cal: Calibration, *,
                    nominal_speed_mps: float) -> Kinematics:
    o, t = inp.options, inp.t
    usable = cal.calibrated and cal.finite_speed
    t_trig = edges.edge_2_s if cal.calibrated else NAN
    kin = (braking_kinematics(t, cal.speed_mps, t_trig, o, cal.smoothed_mps) if usable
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
    features: PressureFeatures = field(default_factory=PressureFeatures)


def pressure_step(inp: RunInputs, kin: Kinematics) -> Pressure:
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
