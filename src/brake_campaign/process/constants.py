"""Every instrument constant a campaign's results rest on, with its value, its uncertainty and
where it came from.

The runs table carries each constant's value and source in columns (the campaign's latency and
height sensitivity with ``correvit_latency_source`` and ``correvit_height_source``, the light
barrier's priors with ``light_barrier_prior_source``, the vehicle's geometry with
``vehicle_constants_source``); :func:`constants_table` gathers them into one table per campaign,
which the report shows (``docs/instruments.md`` lists them all with their sources and the lab
procedures that measure them). A source is one of: a ``vehicle.toml`` calibration (its date and
procedure), a cited data sheet, "estimated from the campaign", a documented assumption of the
processing (its option), or the seed's Table 3.1 and the simulator where the vehicle's file is
silent.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from brake_campaign.campaign.vehicle import VehicleConfig, vehicle_registry
from brake_campaign.process.base import Metrics
from brake_campaign.process.options import ProcessOptions

COLUMNS = ["constant", "value", "uncertainty", "unit", "source"]
#: the vehicle's keys the Correvit's height model uses
VEHICLE_KEYS: tuple[str, ...] = ("correvit_behind_rear_axle_m", "tire_vertical_stiffness_npm",
                                 "cg_height_m")


def vehicle_source(vehicle: VehicleConfig, key: str) -> str:
    """``"vehicle.toml"`` where the campaign's file sets ``key``, else the registry's source."""
    if key in vehicle.model_fields_set:
        return "vehicle.toml"
    return f"default ({vehicle_registry()[key]['source']})"


def vehicle_columns(vehicle: VehicleConfig, options: ProcessOptions) -> Metrics:
    """The runs-table columns of the constants the run used beyond the Correvit's own."""
    return {
        "vehicle_constants_source": "; ".join(f"{k}: {vehicle_source(vehicle, k)}"
                                              for k in VEHICLE_KEYS),
        **{k: float(getattr(vehicle, k)) for k in VEHICLE_KEYS},
        "reflector_gap_u_m": options.reflector_gap_uncertainty_m,
    }


def _first(runs: pd.DataFrame, column: str) -> float:
    if column not in runs.columns:
        return math.nan
    v = pd.to_numeric(runs[column], errors="coerce").dropna()
    return float(v.iloc[0]) if len(v) else math.nan


def _median(runs: pd.DataFrame, column: str) -> float:
    if column not in runs.columns:
        return math.nan
    v = pd.to_numeric(runs[column], errors="coerce").dropna()
    return float(v.median()) if len(v) else math.nan


def _text(runs: pd.DataFrame, column: str) -> str:
    if column not in runs.columns:
        return ""
    texts = [t for t in runs[column] if isinstance(t, str) and t]
    return max(set(texts), key=texts.count) if texts else ""


def constants_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per instrument constant of the campaign (:data:`COLUMNS`); values are the
    campaign's (its pooled ones) or the runs' median where they are per run."""
    vehicle_src = dict(part.split(": ", 1) for part in _text(runs, "vehicle_constants_source")
                       .split("; ") if ": " in part)
    rows = [
        ("Correvit height sensitivity c", _first(runs, "correvit_height_per_m"),
         _first(runs, "correvit_height_u_per_m"), "1/m", _text(runs, "correvit_height_source")),
        ("Correvit latency", _first(runs, "correvit_latency_s"),
         _first(runs, "correvit_latency_u_s"), "s", _text(runs, "correvit_latency_source")),
        ("Correvit position behind the rear axle", _first(runs, "correvit_behind_rear_axle_m"),
         math.nan, "m", vehicle_src.get("correvit_behind_rear_axle_m", "")),
        ("Tire vertical stiffness (height model)", _first(runs, "tire_vertical_stiffness_npm"),
         math.nan, "N/m", vehicle_src.get("tire_vertical_stiffness_npm", "")),
        ("Reflector gap's tape placement", math.nan, _first(runs, "reflector_gap_u_m"), "m",
         "assumed: ±5 mm uniform (process option reflector_gap_uncertainty_m)"),
        ("Light barrier front end's time constant (fitted)", _median(runs,
                                                                     "light_barrier_tau_s"),
         _median(runs, "light_barrier_tau_u_s"), "s",
         "fitted per run; prior: " + (_text(runs, "light_barrier_prior_source") or "none")),
        ("Calibration factor of the Correvit", _median(runs, "calibration_factor_used"),
         _median(runs, "calibration_factor_day_u_rel"), "1",
         "the 5 m calibration of every run (seed 3.2.2), pooled per test day where "
         "consistent"),
    ]
    out = pd.DataFrame(rows, columns=COLUMNS)
    return out[np.isfinite(out["value"]) | np.isfinite(out["uncertainty"])
               | (out["source"] != "")].reset_index(drop=True)
