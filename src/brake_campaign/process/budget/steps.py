"""The last braking step of the chain: the uncertainty budgets of the responses and the reason
a run was aborted, from what the steps before found.

The budgets are those of the run processed alone (its own calibration factor; a latency or a
height sensitivity not corrected counts with the run's own estimate as an uncertainty, one that
could not be estimated with its prior range: the latency search's, the data sheet's bound for
the height). Where the campaign pools the factor per test day, the latency and the height
sensitivity (the defaults), :mod:`brake_campaign.process.pooling` corrects the responses and
completes the budgets from the columns written here: every group
``<response>_u_<group>_<unit>``, the sensitivity to the relative factor
``<response>_calibration_sensitivity_<unit>``, the edge group with the factor pooled,
``<response>_u_edge_pooled_<unit>``, and the response's change per unit height sensitivity and
per second of latency, ``<response>_height_sensitivity_<unit>`` and
``<response>_latency_sensitivity_<unit>``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_campaign.campaign.vehicle import VehicleConfig
from brake_campaign.process import qc
from brake_campaign.process._signal import window
from brake_campaign.process.base import NAN, Metrics, Part, RunInputs
from brake_campaign.process.budget.abort import abort_reason
from brake_campaign.process.budget.uncertainty import (
    GROUPS,
    RESPONSES,
    BudgetInputs,
    calibration_factor_u_rel,
    response_budgets,
    shared_own,
)
from brake_campaign.process.constants import vehicle_columns
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.speed.calibration import DropoutSpan
from brake_campaign.process.speed.steps import (
    Calibration,
    CorrevitLatency,
    Edges,
    Kinematics,
    Pressure,
)
from brake_campaign.process.wheels.steps import Abs


def _overlaps(dropouts: tuple[DropoutSpan, ...], t0: float, t1: float) -> list[tuple[float, float]]:
    """(start, duration) [s] of the parts of ``dropouts`` inside ``[t0, t1]``."""
    return [(max(d.start_s, t0), min(d.end_s, t1) - max(d.start_s, t0)) for d in dropouts
            if d.start_s < t1 and d.end_s > t0]


def height_effects(t: np.ndarray, dt: float, speed: np.ndarray, dh: np.ndarray,
                   t_from: float, t_to: float, mfdd_window: tuple[float, float],
                   mfdd: float) -> tuple[float, float, float]:
    """The changes of s, VI and MFDD per unit height sensitivity [m², m³/s, m/s²]: a
    correction of the speed by ``1 / (1 − c Δh)`` adds ``c`` times these (first order; the
    second order is ``c Δh`` of the first, below 1 %)."""
    c = 1.0
    if dh.size != t.size or not (math.isfinite(t_from) and math.isfinite(t_to)):
        return 0.0, 0.0, 0.0
    sl = window(t, t_from, t_to)
    v, rel = speed[sl], c * dh[sl]
    e_s = float(np.sum(v * rel)) * dt
    e_vi = float(np.sum(2 * v * v * rel)) * dt
    e_mfdd = 0.0
    if all(math.isfinite(x) for x in mfdd_window) and math.isfinite(mfdd):
        seg = (c * dh)[window(t, *mfdd_window)]
        e_mfdd = mfdd * float(seg.mean()) if seg.size else 0.0
    return e_s, e_vi, e_mfdd


@dataclass(frozen=True)
class Sources:
    """Where the run's latency and height sensitivity come from, and their uncertainties as the
    run's budget takes them: the latency's [s], the sensitivity's [1/m], their correlation [1]
    and the height model's own relative error [1]."""

    latency: str
    height: str
    latency_u_s: float
    height_u_per_m: float
    correlation: float
    model_u: float
    flags: tuple[str, ...] = ()


def latency_prior_u_s(options: ProcessOptions) -> float:
    """The latency's prior range as a standard uncertainty [s]: uniform over the search
    ``±correvit_latency_max_s``, what a latency that cannot be estimated contributes."""
    return options.correvit_latency_max_s / math.sqrt(3.0)


def run_sources(o: ProcessOptions, vehicle: VehicleConfig, cal: Calibration,
                latency: CorrevitLatency) -> Sources:
    """The run's latency and height sensitivity as its own budget takes them (module doc)."""
    est = latency.estimate
    lat_cal = vehicle.correvit_latency_calibration
    flags: list[str] = []
    if o.correvit_latency == "none":
        lat_src, d_l, u_l = "assumed nil (correvit_latency = none)", 0.0, 0.0
    elif lat_cal is not None:
        lat_src, d_l, u_l = lat_cal.source(), lat_cal.latency_s, lat_cal.latency_u_s
    elif math.isfinite(est.latency_s):
        lat_src, d_l, u_l = ("the run's own estimate, not applied", est.latency_s,
                             est.latency_u_s)
    else:
        lat_src, d_l, u_l = ("not estimated: the search's prior range",
                             0.0, latency_prior_u_s(o))
    h_cal, sheet = vehicle.correvit_height_calibration, vehicle.correvit_datasheet
    if o.correvit_height_assumed_nil:
        return Sources(lat_src, "assumed nil (ideal sensor: correvit_height_assumed_nil)",
                       math.hypot(d_l, u_l), 0.0, 0.0, 0.0)
    if not cal.height_change_m.size:
        flags.append(qc.flag("correvit_height_unbounded", "no height change of the Correvit "
                             "is known (suspension travels missing): its height effect is "
                             "unknown"))
        return Sources(lat_src, "no height change known: not corrected, not bounded",
                       math.hypot(d_l, u_l), math.nan, 0.0, 0.0, tuple(flags))
    corr = 0.0
    if h_cal is not None and o.correvit_height_correction:
        h_src, u_c, model = h_cal.source(), h_cal.height_per_m_u, o.correvit_height_model_u
    elif est.joint and o.correvit_height_correction:
        d_c = est.height_per_m
        h_src, u_c, model = "the run's own estimate, not applied", math.hypot(
            d_c, est.height_u_per_m), 0.0
        # the estimates' errors and their values, not applied, both count
        cov = est.correlation * est.latency_u_s * est.height_u_per_m + d_l * d_c
        corr = cov / (math.hypot(d_l, u_l) * u_c) if u_c > 0 and (d_l or u_l) else 0.0
    elif o.correvit_height_correction and o.correvit_latency == "campaign":
        # this run's fit failed: the campaign estimates the sensitivity from the others
        h_src, u_c, model = ("not estimated in this run (the campaign's estimate applies)",
                             sheet.height_bound_per_m() / math.sqrt(3.0) if sheet is not None
                             else math.nan, 0.0)
    elif sheet is not None:
        bound = sheet.height_bound_per_m()
        h_src = (f"not corrected: {sheet.source()} bounds it by {bound * 100:.3g} % per m "
                 "(uniform)")
        u_c, model = bound / math.sqrt(3.0), 0.0
    else:
        h_src, u_c, model = ("not corrected and not bounded: no [correvit_datasheet] in "
                             "vehicle.toml"), math.nan, 0.0
        flags.append(qc.flag("correvit_height_unbounded",
                             "the Correvit's height sensitivity is neither calibrated, "
                             "estimated nor bounded by a data sheet (vehicle.toml "
                             "[correvit_datasheet]): the height group of the budgets is "
                             "unknown"))
    return Sources(lat_src, h_src, math.hypot(d_l, u_l), u_c, corr, model, tuple(flags))


def instrument_inputs(o: ProcessOptions, vehicle: VehicleConfig) -> Metrics:
    """The runs-table columns that carry the vehicle's calibrations and the priors to the
    campaign's pooling (NaN where there is none)."""
    h_cal, l_cal = vehicle.correvit_height_calibration, vehicle.correvit_latency_calibration
    sheet = vehicle.correvit_datasheet
    return {
        "correvit_height_correction": int(o.correvit_height_correction
                                          and not o.correvit_height_assumed_nil),
        "correvit_height_cal_u_per_m": h_cal.height_per_m_u if h_cal is not None else NAN,
        "correvit_height_bound_per_m": 0.0 if o.correvit_height_assumed_nil
        else sheet.height_bound_per_m() if sheet is not None else NAN,
        "correvit_height_model_u": o.correvit_height_model_u,
        "correvit_latency_cal_s": l_cal.latency_s if l_cal is not None else NAN,
        "correvit_latency_cal_u_s": l_cal.latency_u_s if l_cal is not None else NAN,
        "correvit_latency_prior_u_s": latency_prior_u_s(o),
        "correvit_latency_model_u_s": o.correvit_latency_model_u_s,
        "correvit_height_model_u_per_m": o.correvit_height_model_u_per_m,
        "correvit_model_error_corr": o.correvit_model_error_corr,
    }


def uncertainty_step(inp: RunInputs, edges: Edges, cal: Calibration, kin: Kinematics,
                     pressure: Pressure, abs_: Abs, latency: CorrevitLatency, *,
                     reflector_gap_m: float, nominal_speed_mps: float,
                     vehicle: VehicleConfig) -> Part:
    """The compared responses' uncertainty budgets
    (:mod:`~brake_campaign.process.budget.uncertainty`), their shared and own parts, the
    sources of the Correvit's constants and the abort reason."""
    o, t = inp.options, inp.t
    k = kin.kinematics
    metrics: Metrics = {}
    flags: tuple[str, ...] = ()
    s, t_trig, t_stop = k.braking_distance_m, kin.trigger_s, k.t_standstill_s
    if math.isfinite(s):
        p1, p2 = edges.pulses
        src = run_sources(o, vehicle, cal, latency)
        flags = src.flags
        mfdd_window = kin.mfdd_window_s
        drops = tuple((dur, float(np.interp(start + dur / 2, t, cal.speed_mps)))
                      for start, dur in _overlaps(cal.dropouts, t_trig, t_stop))
        b = BudgetInputs(
            initial_speed_mps=k.initial_speed_mps, nominal_speed_mps=nominal_speed_mps,
            braking_distance_m=s, velocity_integral_m2ps=k.velocity_integral_m2ps,
            delay_s=k.delay_to_deceleration_s, mfdd_mps2=k.mfdd_mps2,
            reflector_gap_m=reflector_gap_m, reflector_gap_u_m=o.reflector_gap_uncertainty_m,
            edge1_u_s=p1.edge_uncertainty_s, edge2_u_s=p2.edge_uncertainty_s,
            gap_duration_s=edges.edge_2_s - edges.edge_1_s,
            braking_duration_s=k.stopping_time_s, sample_interval_s=inp.dt,
            speed_noise_mps=cal.noise_mps, speed_noise_ar1=cal.noise_ar1,
            mfdd_speeds_mps=(o.mfdd_start_fraction * k.initial_speed_mps,
                             o.mfdd_end_fraction * k.initial_speed_mps),
            crossing_half_window_s=o.crossing_fit_half_window_s,
            latency_u_s=src.latency_u_s,
            height_effect=height_effects(t, inp.dt, cal.speed_mps, cal.height_change_m,
                                         t_trig, t_stop, mfdd_window, k.mfdd_mps2),
            height_per_m=cal.height_per_m, height_u_per_m=src.height_u_per_m,
            latency_height_corr=src.correlation, height_model_u=src.model_u,
            standstill_speed_mps=k.standstill_threshold_speed_mps,
            standstill_speed_u_mps=k.standstill_speed_u_mps,
            standstill_deceleration_mps2=k.standstill_deceleration_mps2,
            dropouts=drops,
            deceleration_spread_mps2=float(np.std(
                cal.deceleration_mps2[window(t, kin.braking_from_s, t_stop)])),
            light_barrier_v0=o.initial_speed_method == "light_barrier",
            initial_speed_window_s=o.initial_speed_window_s)
        metrics["calibration_factor_u_rel"] = calibration_factor_u_rel(b)
        metrics["correvit_latency_source"] = src.latency
        metrics["correvit_height_source"] = src.height
        metrics["correvit_height_u_per_m"] = src.height_u_per_m
        budgets = response_budgets(b)
        for name, budget in budgets.items():
            unit = RESPONSES[name]
            total = budget.total_u if math.isfinite(src.height_u_per_m) else math.nan
            metrics[f"{name}_uncertainty_{unit}"] = total
            metrics[f"{name}_height_correction_{unit}"] = budget.height_correction
            for group in GROUPS:
                metrics[f"{name}_u_{group}_{unit}"] = budget.groups[group]
            if not math.isfinite(src.height_u_per_m):
                metrics[f"{name}_u_height_{unit}"] = math.nan
            shared, own = shared_own(budget.groups, pooled_factor=False)
            metrics[f"{name}_u_shared_{unit}"] = (shared if math.isfinite(src.height_u_per_m)
                                                  else math.nan)
            metrics[f"{name}_u_own_{unit}"] = own
            metrics[f"{name}_calibration_sensitivity_{unit}"] = budget.calibration_sensitivity
            metrics[f"{name}_u_edge_pooled_{unit}"] = budget.edge_pooled
            metrics[f"{name}_height_sensitivity_{unit}"] = budget.height_sensitivity
            metrics[f"{name}_latency_sensitivity_{unit}"] = budget.latency_sensitivity
        g = budgets["braking_distance"].groups
        metrics["braking_distance_u_sampling_m"] = math.hypot(g["noise"], g["standstill"])
    metrics.update(instrument_inputs(o, vehicle))
    metrics.update(vehicle_columns(vehicle, o))
    metrics["abort_reason"] = abort_reason(
        trigger_found=math.isfinite(t_trig) and math.isfinite(k.initial_speed_mps),
        standstill_found=math.isfinite(t_stop), t_standstill_s=t_stop,
        t_release_s=pressure.features.t_release_s, max_speed_rise_mps=k.max_speed_rise_mps,
        acceleration_tolerance_mps=o.acceleration_tolerance_mps,
        abs_release_phases=list(abs_.release_phases))
    return Part(metrics=metrics, flags=flags)
