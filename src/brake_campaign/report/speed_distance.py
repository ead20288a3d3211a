"""Every run's speed over the distance from the trigger, coloured by strategy, with the means.

The distance is the integral of the run's calibrated speed from the braking reflector's edge
(``reflector_edge_2_s``, the trigger the braking distance is measured from); the speed is
sampled on a common grid of :data:`GRID_STEP_M` so that the strategies' mean curves are the
mean speed at each distance (a run that has stopped counts with speed zero). The figure
shows where in the braking a strategy gains or loses: the area under a curve is not the
distance, but the curve's end is.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from brake_campaign.report.figures import Figure, _new, add_trace, figure, text, update_axis

#: grid of the curves along the distance [m]: 80 points over a 40 m braking
GRID_STEP_M = 0.5
#: a run has stopped below this speed [m/s] (as the per-run figure's window)
STANDSTILL_MPS = 0.3
MPS_TO_KMH = 3.6


@dataclass(frozen=True)
class SpeedCurve:
    """A run's speed [km/h] at ``distance_m`` = 0, step, 2 step ... from the trigger."""

    run_id: str
    strategy: str
    speed_kmh: np.ndarray

    @property
    def distance_m(self) -> np.ndarray:
        """The grid's distances from the trigger [m]."""
        return np.arange(self.speed_kmh.size) * GRID_STEP_M


def speed_curve(run_id: str, strategy: str, time_s: np.ndarray, speed_mps: np.ndarray,
                trigger_s: float) -> SpeedCurve | None:
    """The run's speed over the distance from the trigger, or None where it cannot be made.

    Parameters
    ----------
    time_s : ndarray
        The run's time axis [s].
    speed_mps : ndarray
        Its calibrated speed [m/s] (NaN where unknown: bridged linearly).
    trigger_s : float
        The trigger's time [s] on that axis.
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(speed_mps, dtype=float)
    ok = np.isfinite(v) & np.isfinite(t)
    if not np.isfinite(trigger_s) or ok.sum() < 2 or not t[ok][0] <= trigger_s <= t[ok][-1]:
        return None
    t, v = t[ok], v[ok]
    after = t >= trigger_s
    t_run = np.r_[trigger_s, t[after]]
    v_run = np.clip(np.r_[np.interp(trigger_s, t, v), v[after]], 0.0, None)
    stopped = np.flatnonzero(v_run < STANDSTILL_MPS)
    end = int(stopped[0]) + 1 if stopped.size else v_run.size
    t_run, v_run = t_run[:end], v_run[:end]
    x = np.r_[0.0, np.cumsum(0.5 * (v_run[1:] + v_run[:-1]) * np.diff(t_run))]
    grid = np.arange(0.0, x[-1] + GRID_STEP_M, GRID_STEP_M)
    speed = np.interp(grid, x, v_run, right=0.0) * MPS_TO_KMH
    return SpeedCurve(run_id, strategy, np.round(speed, 2))


def strategy_mean(curves: Sequence[SpeedCurve]) -> np.ndarray:
    """The mean speed [km/h] at each grid distance over ``curves`` (zero once stopped)."""
    n = max(c.speed_kmh.size for c in curves)
    stack = np.zeros((len(curves), n))
    for i, c in enumerate(curves):
        stack[i, :c.speed_kmh.size] = c.speed_kmh
    return stack.mean(axis=0)


def speed_distance_figure(curves: Sequence[SpeedCurve], *, colors: Mapping[str, str],
                          compared: set[str] | None = None) -> Figure:
    """Thin lines: every run; thick: each strategy's mean over its compared runs."""
    fig = figure()
    seen: set[str] = set()
    for c in curves:
        add_trace(fig, {
            "type": "scatter", "x": c.distance_m, "y": c.speed_kmh, "mode": "lines",
            "name": text(c.strategy), "legendgroup": text(c.strategy), "showlegend": False,
            "line": {"color": colors.get(c.strategy, "#888"), "width": 1,
                     "dash": "solid" if compared is None or c.run_id in compared else "dot"},
            "opacity": 0.45, "hovertemplate": f"run {text(c.run_id)}: %{{y:.1f}} km/h at "
                                              "%{x:.1f} m<extra>" + text(c.strategy)
                                              + "</extra>"})
        seen.add(c.strategy)
    for s in [s for s in colors if s in seen]:
        mine = [c for c in curves if c.strategy == s
                and (compared is None or c.run_id in compared)]
        if not mine:
            continue
        mean = strategy_mean(mine)
        add_trace(fig, {
            "type": "scatter", "x": np.arange(mean.size) * GRID_STEP_M, "y": np.round(mean, 2),
            "mode": "lines", "name": f"{text(s)} (mean of {len(mine)})", "legendgroup": text(s),
            "line": {"color": colors.get(s, "#888"), "width": 3.5},
            "hovertemplate": "mean: %{y:.1f} km/h at %{x:.1f} m<extra>" + text(s) + "</extra>"})
    update_axis(fig, "x", title="Distance from the trigger [m]", rangemode="tozero")
    update_axis(fig, "y", title="Speed [km/h]", rangemode="tozero")
    return _new(fig, height=380)


def compared_ids(frame: pd.DataFrame | None) -> set[str] | None:
    """The run ids of a comparison's frame (None without one: every run counts)."""
    if frame is None or "run_id" not in frame.columns:
        return None
    return set(frame["run_id"].astype(str))
