"""The two levers of the braking distance ([Thesis]_, 2.4).

A controller can shorten the distance only by raising the time-average of the braking force or
by moving braking force from later to earlier times. From the trigger (t = 0, speed v0) to
standstill (t = T) the deceleration integrates to v0, so by parts::

    s = ∫ v dt = ∫ t a dt = v0 t_c,     t_c = ∫ t a dt / ∫ a dt

the time centroid of the deceleration. With the mean deceleration ā = v0 / T and φ = t_c / T,
``s = φ v0² / ā``: φ below 0.5 means braking force came early (0.5 for a constant deceleration
from the trigger), ā says whether the time-average rose.

Counted from the trigger, t_c, φ and ā hold the braking machine's delay and the pressure's
build-up (φ 0.50-0.515 where a constant deceleration would give 0.5), which no damper strategy
moves. The levers the runs table reports (``deceleration_centroid_s``,
``deceleration_centroid_ratio``, ``mean_deceleration_onset_mps2``) count from the brake onset,
the pressure rise of ISO 21994 (``braking_distance_onset_m``, ``speed_at_onset_mps``,
``stopping_time_onset_s``): φ is exactly 0.5 for a constant deceleration from the onset. The
trigger's forms stay as ``deceleration_centroid_trigger_s`` and
``deceleration_centroid_ratio_trigger``. A campaign's pooled calibration and latency change the
distances and times after each run was processed: :func:`lever_columns` computes the levers
again from the pooled columns, so that ``s = φ v² / ā`` holds on every run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Levers:
    """t_c [s], φ [1], ā [m/s²]."""

    centroid_s: float = math.nan
    centroid_ratio: float = math.nan
    mean_deceleration_mps2: float = math.nan


def deceleration_levers(distance_m: float, initial_speed_mps: float, stopping_time_s: float
                        ) -> Levers:
    """t_c = s / v0, φ = t_c / T, ā = v0 / T from distance [m], v0 [m/s] and T [s]."""
    s, v0, total = distance_m, initial_speed_mps, stopping_time_s
    if not (math.isfinite(s) and math.isfinite(v0) and math.isfinite(total)) or v0 <= 0 \
            or total <= 0:
        return Levers()
    t_c = s / v0
    return Levers(t_c, t_c / total, v0 / total)


#: the lever columns of the runs table -> (distance, speed, stopping time) columns they come from
LEVER_SOURCES: dict[str, tuple[str, str, str]] = {
    "onset": ("braking_distance_onset_m", "speed_at_onset_mps", "stopping_time_onset_s"),
    "trigger": ("braking_distance_m", "initial_speed_mps", "stopping_time_s"),
}


def lever_metrics(distance_m: float, speed_mps: float, stopping_time_s: float, *,
                  origin: str) -> dict[str, float]:
    """The runs-table lever columns of one run from ``origin`` ``"onset"`` or ``"trigger"``."""
    lev = deceleration_levers(distance_m, speed_mps, stopping_time_s)
    if origin == "onset":
        return {"deceleration_centroid_s": lev.centroid_s,
                "deceleration_centroid_ratio": lev.centroid_ratio,
                "mean_deceleration_onset_mps2": lev.mean_deceleration_mps2}
    return {"deceleration_centroid_trigger_s": lev.centroid_s,
            "deceleration_centroid_ratio_trigger": lev.centroid_ratio}


def lever_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """The lever columns of a runs table computed from its distance, speed and time columns
    (:data:`LEVER_SOURCES`); NaN where one is missing. A table without them is left alone."""
    out = runs.copy()
    for origin, cols in LEVER_SOURCES.items():
        if not all(c in out.columns for c in cols):
            continue
        s, v, t = (np.array(pd.to_numeric(out[c], errors="coerce"), dtype=np.float64)
                   for c in cols)
        rows = [lever_metrics(float(a), float(b), float(c), origin=origin)
                for a, b, c in zip(s, v, t, strict=True)]
        for name in (rows[0] if rows else {}):
            out[name] = [r[name] for r in rows]
    return out
