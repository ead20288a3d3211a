"""The driver step of the chain: steering-wheel angle, clutch and gear from the vehicle bus.

The spec DBC's optional messages ``ESP_SteeringAngle`` and ``PT_ClutchGear`` carry them; a
vehicle without them leaves these columns empty, with no QC flag (the ingest notes the absent
messages). See :mod:`brake_campaign.process.driver` for the definitions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from brake_campaign.process import qc
from brake_campaign.process._signal import window
from brake_campaign.process.chain.base import (
    Event,
    Metrics,
    Part,
    RunInputs,
    event_row,
    finite_or_nan,
)
from brake_campaign.process.chain.braking import Kinematics, Pressure
from brake_campaign.process.driver import (
    first_rising_edge_s,
    gear_label,
    same_gear,
    steering_stats,
)


def driver_step(inp: RunInputs, kin: Kinematics, pressure: Pressure, *,
                runsheet_row: Mapping[str, Any]) -> Part:
    """Steering over the braking, the clutch's uncoupling time and the gear checked against the
    run sheet (QC flag ``gear_mismatch``)."""
    t = inp.t
    t_trig, t_end = kin.trigger_s, kin.end_s
    metrics: Metrics = {}
    flags: list[str] = []
    angle = inp.signals.get("steering_wheel_angle_rad")
    if angle is not None and math.isfinite(t_trig):
        st = steering_stats(t, angle, t_trig, t_end)
        metrics.update(steering_angle_mean_deg=st.mean_deg, steering_angle_rms_deg=st.rms_deg,
                       steering_angle_max_dev_deg=st.max_deviation_deg)
    events: tuple[Event, ...] = ()
    clutch = inp.signals.get("clutch_pressed")
    t_onset = pressure.features.t_rise_s
    if clutch is not None and math.isfinite(t_onset):
        t_edge, _ = first_rising_edge_s(t, clutch, t_onset - inp.options.clutch_window_before_s,
                                        t_end)
        metrics["clutch_time_s"] = finite_or_nan(t_edge - t_onset)
        events = event_row("clutch_uncoupled", t_edge, t_edge - t_onset)
    codes = inp.signals.get("gear_engaged")
    if codes is not None and math.isfinite(t_trig):
        gear = gear_label(codes[window(t, t_trig, t_end)])
        metrics["gear_can"] = gear
        sheet = runsheet_row.get("gear")
        if gear and sheet is not None and str(sheet).strip() and not same_gear(gear, sheet):
            flags.append(qc.flag("gear_mismatch", f"gear from CAN {gear!r} differs from the "
                                                  f"run sheet's {str(sheet).strip()!r}"))
    return Part(metrics=metrics, flags=tuple(flags), events=events)
