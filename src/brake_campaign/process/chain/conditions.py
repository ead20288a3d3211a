"""The conditions step of the chain: the Table 2.1 nuisance parameters of the run."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_campaign.process import qc
from brake_campaign.process._signal import window
from brake_campaign.process.chain.base import Metrics, Part, RunInputs
from brake_campaign.process.chain.braking import Kinematics
from brake_campaign.process.nuisance import (
    NuisanceValue,
    assemble_nuisance,
    check_held_constant,
    weather_values,
)

# ---------------------------------------------------------------- nuisance parameters


@dataclass(frozen=True)
class Nuisance(Part):
    #: the Table 2.1 parameters with their classification, by column
    values: Mapping[str, NuisanceValue] = field(default_factory=dict)


def nuisance_step(inp: RunInputs, kin: Kinematics, metrics: Mapping[str, Any], *,
                  runsheet_row: Mapping[str, Any], weather: Mapping[str, Any] | None,
                  held_constant: Mapping[str, Any], track_heading_deg: float) -> Nuisance:
    """The Table 2.1 parameters; ``metrics`` are the runs-table values of the steps before."""
    o, t = inp.options, inp.t
    flags: list[str] = []
    own: Metrics = {}
    t_disc = inp.signals.get("t_disc_fl_degc")
    if t_disc is None:
        flags.append(qc.flag("disc_temp_missing", "t_disc_fl_degc absent or all NaN"))
    else:
        t_trig = kin.trigger_s
        ref = t_trig if math.isfinite(t_trig) else float(t[0]) + o.disc_temp_window_s
        seg = t_disc[window(t, ref - o.disc_temp_window_s, ref)]
        if np.isfinite(seg).any():
            own["disc_temp_start_degc"] = float(np.nanmedian(seg))
    if weather is None:
        flags.append(qc.flag("weather_missing", "no weather values at the run start"))
    wx = weather_values(weather, track_heading_deg)
    nuisance = assemble_nuisance(runsheet_row=runsheet_row, weather=wx,
                                 signal_values={**metrics, **own})
    flags += check_held_constant(nuisance, held_constant, run_id=inp.run_id)
    own.update(wx)
    for column, nv in nuisance.items():
        if column not in metrics and column not in own:
            own[column] = nv.value
    return Nuisance(metrics=own, flags=tuple(flags), values=nuisance)
