"""The last braking step of the chain: the braking distance's uncertainty budget and the
reason a run was aborted, from what the steps before found."""

from __future__ import annotations

import math

import numpy as np

from brake_campaign.process._signal import window
from brake_campaign.process.abort import abort_reason
from brake_campaign.process.calibration import Dropout
from brake_campaign.process.chain.base import Metrics, Part, RunInputs
from brake_campaign.process.chain.braking import Calibration, Edges, Kinematics, Pressure
from brake_campaign.process.chain.wheels import Abs
from brake_campaign.process.uncertainty import braking_distance_uncertainty


def _overlaps_s(dropouts: tuple[Dropout, ...], t0: float, t1: float) -> list[float]:
    """Durations [s] of the parts of ``dropouts`` inside ``[t0, t1]``."""
    return [min(d.end_s, t1) - max(d.start_s, t0) for d in dropouts
            if d.start_s < t1 and d.end_s > t0]


def uncertainty_step(inp: RunInputs, edges: Edges, cal: Calibration, kin: Kinematics,
                     pressure: Pressure, abs_: Abs, *, reflector_gap_m: float) -> Part:
    o, t = inp.options, inp.t
    k = kin.kinematics
    metrics: Metrics = {}
    s, t_trig, t_stop = k.braking_distance_m, kin.trigger_s, k.t_standstill_s
    if math.isfinite(s):
        p1, p2 = edges.pulses
        u = braking_distance_uncertainty(
            distance_m=s, initial_speed_mps=k.initial_speed_mps,
            reflector_gap_m=reflector_gap_m, reflector_gap_u_m=o.reflector_gap_uncertainty_m,
            edge1_u_s=p1.edge_uncertainty_s, edge2_u_s=p2.edge_uncertainty_s,
            speed_noise_mps=k.speed_noise_mps, sample_interval_s=inp.dt,
            gap_duration_s=edges.edge_2_s - edges.edge_1_s,
            braking_duration_s=k.stopping_time_s,
            standstill_speed_mps=k.standstill_threshold_speed_mps,
            standstill_speed_u_mps=k.standstill_speed_u_mps,
            standstill_deceleration_mps2=k.standstill_deceleration_mps2,
            dropout_durations_s=_overlaps_s(cal.dropouts, t_trig, t_stop),
            deceleration_spread_mps2=float(np.std(
                cal.deceleration_mps2[window(t, kin.braking_from_s, t_stop)])))
        metrics.update(braking_distance_uncertainty_m=u.total_m,
                       braking_distance_u_calibration_m=u.calibration_m,
                       braking_distance_u_edge_m=u.edge_m,
                       braking_distance_u_sampling_m=u.sampling_m)
    metrics["abort_reason"] = abort_reason(
        trigger_found=math.isfinite(t_trig) and math.isfinite(k.initial_speed_mps),
        standstill_found=math.isfinite(t_stop), t_standstill_s=t_stop,
        t_release_s=pressure.features.t_release_s, max_speed_rise_mps=k.max_speed_rise_mps,
        acceleration_tolerance_mps=o.acceleration_tolerance_mps,
        abs_release_phases=list(abs_.release_phases))
    return Part(metrics=metrics)

