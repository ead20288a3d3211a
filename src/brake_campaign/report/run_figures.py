"""The per-run figure: one stacked chart of a run's braking, packed for lazy drawing.

Six panels share the time axis: calibrated and raw speed with the detected events (both reflector
edges), deceleration, slip per wheel, ABS state per wheel, wheel load at the rim and at the contact
patch (front left), damper currents. A run's figure is not drawn when the page opens:
:func:`run_figure_spec` returns a JSON-able spec whose traces are packed 16-bit series
(:class:`brake_campaign.report.downsample.Packed16`), and ``reports/static/report.js`` unpacks and
draws it the first time its ``<details>`` is opened. A channel the warehouse does not have leaves
its panel with a "not available" note.

Processed channels are found in the run's ``derived`` table by name patterns
(:data:`DERIVED_PATTERNS`), so that the processing can name them as its module decides
(``slip_fl``, ``slip_fl_1``, ``p_abs_fl`` ...); raw channels come from ``signals`` by their
canonical names.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
import pandas as pd
from plotly.subplots import make_subplots

from brake_campaign.report.downsample import RUN_TRACE_POINTS, downsample, pack16, step_points
from brake_campaign.report.figures import COLORWAY, text

WHEELS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
WHEEL_COLORS = dict(zip(WHEELS, COLORWAY[:4], strict=True))
MPS_TO_KMH = 3.6

# panel key -> (y-axis title, height share)
PANELS: tuple[tuple[str, str, float], ...] = (
    ("speed", "Speed [km/h]", 1.3),
    ("decel", "Deceleration [m/s^2]", 1.0),
    ("slip", "Braking slip [%]", 1.0),
    ("abs", "ABS state p_ABS per wheel [1]", 1.0),
    ("load", "Wheel load FL [kN]", 1.0),
    ("damper", "Damper current [A]", 1.0),
)

# processed channel -> regular expression on the derived table's column names ({w}: wheel)
DERIVED_PATTERNS: dict[str, str] = {
    "speed_calibrated": r"^(speed|v)_?(x_)?(cal|calibrated|corrected)\w*_mps$",
    "deceleration": r"^(deceleration|decel|a_x_(cal|calibrated|braking))\w*_mps2$",
    "slip": r"^(slip|lambda)\w*_{w}(_\w*)?$",
    "p_abs": r"^(p_abs|abs_state)\w*_{w}(_\w*)?$",
    "fz_contact": r"^fz_(contact|cp|patch|contact_patch)\w*_fl\w*_n$",
}

# the names brake_campaign.process.process_run gives them, tried before the patterns
DERIVED_NAMES: dict[str, str] = {
    "speed_calibrated": "speed_calibrated_mps",
    "deceleration": "deceleration_mps2",
    "slip": "slip_{w}",
    "p_abs": "p_abs_{w}",
    "fz_contact": "fz_contact_fl_n",
}

# events drawn as labelled lines (and that widen the window); the others as light lines
KEY_EVENT = re.compile(r"reflector|edge|standstill", re.IGNORECASE)
BRAKE_MARGIN_BEFORE_S = 1.5
BRAKE_MARGIN_AFTER_S = 1.0
STANDSTILL_MPS = 0.3
_EVENT_TIME_COLUMNS = ("time_s", "t_s", "edge_time_s", "event_time_s")
_EVENT_NAME_COLUMNS = ("event", "kind", "name", "type", "label")


@dataclass
class RunFigure:
    """A packed per-run figure and what it could not show.

    Attributes
    ----------
    spec : dict
        ``{"layout": ..., "traces": [...]}``; each trace's ``x`` and ``y`` are
        :class:`~brake_campaign.report.downsample.Packed16` series (JSON-able through
        :meth:`~brake_campaign.report.downsample.Packed16.to_json`).
        ``layout`` holds only what is the run's own (event lines, notes); the layout all runs
        share is :func:`run_layout`, embedded once per page.
    missing : list of str
        One "not available" sentence per channel the warehouse lacks.
    window_s : tuple of float
        The time window shown [s].
    """

    spec: dict[str, Any]
    missing: list[str] = field(default_factory=list)
    window_s: tuple[float, float] = (np.nan, np.nan)

    @property
    def n_traces(self) -> int:
        return len(self.spec["traces"])


def find_derived(columns: list[str], key: str, wheel: str | None = None) -> str | None:
    """The derived column that carries ``key`` (see :data:`DERIVED_PATTERNS`), or None."""
    exact = DERIVED_NAMES[key].replace("{w}", wheel or "")
    if exact in columns:
        return exact
    pattern = DERIVED_PATTERNS[key].replace("{w}", wheel or "")
    rx = re.compile(pattern, re.IGNORECASE)
    hits = sorted(c for c in columns if rx.match(c))
    return hits[0] if hits else None


@cache
def _base_layout() -> dict[str, Any]:
    heights = [h for _, _, h in PANELS]
    fig = make_subplots(rows=len(PANELS), cols=1, shared_xaxes=True, vertical_spacing=0.025,
                        row_heights=[h / sum(heights) for h in heights])
    layout = fig.to_plotly_json()["layout"]
    layout.pop("template", None)
    for i, (_, title, _) in enumerate(PANELS, start=1):
        layout[f"yaxis{'' if i == 1 else i}"]["title"] = {"text": title, "font": {"size": 11}}
    last = f"xaxis{len(PANELS)}"
    layout[last]["title"] = {"text": "Time since the recording start [s]"}
    offsets = [3.0 * (len(WHEELS) - 1 - k) for k in range(len(WHEELS))]
    layout["yaxis4"].update(tickvals=offsets, ticktext=[w.upper() for w in WHEELS],
                            range=[-1.6, offsets[0] + 1.6])
    layout.update(height=1250, margin={"l": 70, "r": 20, "t": 30, "b": 50},
                  legend={"orientation": "v", "x": 1.01, "xanchor": "left", "y": 1.0,
                          "yanchor": "top", "font": {"size": 10}},
                  hovermode="x unified")
    return layout


def run_layout() -> dict[str, Any]:
    """The layout every per-run figure shares: six panels on one time axis."""
    return copy.deepcopy(_base_layout())


def _axis(row: int) -> tuple[str, str]:
    return ("x" if row == 1 else f"x{row}"), ("y" if row == 1 else f"y{row}")


def braking_window(time_s: np.ndarray, speed_mps: np.ndarray | None,
                   event_times_s: list[float]) -> tuple[float, float]:
    """The part of the recording worth showing: the braking with a margin [s].

    From ``BRAKE_MARGIN_BEFORE_S`` before the speed leaves 97 % of its maximum (or the first
    event, if earlier) to ``BRAKE_MARGIN_AFTER_S`` after standstill; the whole recording where
    no speed is known.
    """
    t0, t1 = float(time_s[0]), float(time_s[-1])
    if speed_mps is None or not np.isfinite(speed_mps).any():
        return t0, t1
    v = np.nan_to_num(np.asarray(speed_mps, dtype=float), nan=0.0)
    i_max = int(np.argmax(v))
    below = np.flatnonzero(v[i_max:] < 0.97 * v[i_max])
    start = float(time_s[i_max + below[0]]) if below.size else t0
    stopped = np.flatnonzero(v[i_max:] < STANDSTILL_MPS)
    stop = float(time_s[i_max + stopped[0]]) if stopped.size else t1
    events = [t for t in event_times_s if np.isfinite(t) and t0 <= t <= t1]
    if events:
        start = min(start, min(events))
    return max(t0, start - BRAKE_MARGIN_BEFORE_S), min(t1, stop + BRAKE_MARGIN_AFTER_S)


def run_events(events: pd.DataFrame | None) -> list[tuple[str, float]]:
    """(name, time [s]) of a run's events, from whichever columns the events table has."""
    if events is None or events.empty:
        return []
    tcol = next((c for c in _EVENT_TIME_COLUMNS if c in events.columns), None)
    if tcol is None:
        return []
    ncol = next((c for c in _EVENT_NAME_COLUMNS if c in events.columns), None)
    names = events[ncol].astype(str) if ncol else pd.Series("event", index=events.index)
    times = pd.to_numeric(events[tcol], errors="coerce")
    return [(n, float(t)) for n, t in zip(names, times, strict=True) if np.isfinite(t)]


class _Builder:
    def __init__(self, time_s: np.ndarray, window: slice, n_points: int) -> None:
        self.t = time_s[window]
        # the sample interval: time is packed as exact grid indices where it is regular
        self.dt_s = float(np.median(np.diff(self.t))) if self.t.size > 1 else None
        self.window = window
        self.n_points = n_points
        self.traces: list[dict[str, Any]] = []
        self.missing: list[str] = []
        self.empty_rows: set[int] = set()

    def add(self, row: int, values: np.ndarray, *, name: str, color: str, scale: float = 1.0,
            offset: float = 0.0, step: bool = False, dash: str | None = None,
            width: float = 1.3) -> None:
        y = np.asarray(values, dtype=np.float64)[self.window] * scale + offset
        # a held signal (CAN values on the 2 kHz grid, a constant current) is drawn exactly
        # from its change points when it has fewer of them than the points allowed
        step = step or change_count(y) + 2 <= self.n_points
        x, y = step_points(self.t, y) if step else downsample(self.t, y, self.n_points)
        xa, ya = _axis(row)
        line: dict[str, Any] = {"color": color, "width": width}
        if dash:
            line["dash"] = dash
        if step:
            line["shape"] = "hv"
        self.traces.append({"type": "scatter", "mode": "lines", "name": name, "xaxis": xa,
                            "yaxis": ya, "line": line, "x": pack16(x, step=self.dt_s),
                            "y": pack16(y), "hoverinfo": "skip" if offset else "x+y+name"})

    def absent(self, row: int, sentence: str) -> None:
        self.missing.append(sentence)
        self.empty_rows.add(row)


def change_count(y: np.ndarray) -> int:
    """How often a series changes value from one sample to the next (NaN equal to NaN)."""
    if y.size < 2:
        return 0
    same = (y[1:] == y[:-1]) | (np.isnan(y[1:]) & np.isnan(y[:-1]))
    return int(y.size - 1 - np.count_nonzero(same))


def _column(frame: pd.DataFrame | None, name: str | None) -> np.ndarray | None:
    if frame is None or name is None or name not in frame.columns:
        return None
    return frame[name].to_numpy(dtype=np.float64)


def run_figure_spec(signals: pd.DataFrame | None, derived: pd.DataFrame | None,
                    events: pd.DataFrame | None = None, *,
                    n_points: int = RUN_TRACE_POINTS) -> RunFigure | None:
    """The packed figure of one run, or None when the run has no signals at all.

    Parameters
    ----------
    signals : DataFrame or None
        The run's canonical channels indexed by ``time_s`` [s] (:meth:`Warehouse.signals`).
    derived : DataFrame or None
        The run's processed channels on the same grid (:meth:`Warehouse.derived`).
    events : DataFrame or None
        The run's rows of the events table.
    n_points : int
        Points per dense trace after MinMaxLTTB.
    """
    base = signals if signals is not None and len(signals) else derived
    if base is None or not len(base):
        return None
    time_s = base.index.to_numpy(dtype=np.float64)
    if derived is not None and len(derived) != len(time_s):
        derived = derived.reindex(base.index)
    dcols = list(derived.columns) if derived is not None else []
    raw = _column(signals, "speed_correvit_mps")
    cal = _column(derived, find_derived(dcols, "speed_calibrated"))
    ev = [(n, t) for n, t in run_events(events) if time_s[0] <= t <= time_s[-1]]
    key = [(n, t) for n, t in ev if KEY_EVENT.search(n)]
    t_lo, t_hi = braking_window(time_s, cal if cal is not None else raw, [t for _, t in key])
    window = slice(int(np.searchsorted(time_s, t_lo)),
                   int(np.searchsorted(time_s, t_hi, side="right")))
    b = _Builder(time_s, window, n_points)
    _speed_panel(b, raw, cal)
    _derived_panels(b, derived, dcols)
    _load_and_damper(b, signals, derived, dcols)
    shown = [(n, round(t, 5)) for n, t in ev if t_lo <= t <= t_hi]
    layout: dict[str, Any] = {"shapes": [
        {"type": "line", "xref": "x", "yref": "paper", "x0": t, "x1": t, "y0": 0, "y1": 1,
         "line": {"color": "#444", "dash": "dot", "width": 1} if KEY_EVENT.search(n)
         else {"color": "#ccc", "width": 1}} for n, t in shown]}
    notes = [{"text": text(n), "x": t, "xref": "x", "y": 1.0, "yref": "paper",
              "showarrow": False, "textangle": -90, "xanchor": "right", "yanchor": "top",
              "font": {"size": 9, "color": "#444"}} for n, t in shown if KEY_EVENT.search(n)]
    if shown:
        _event_markers(b, shown)
    for row in sorted(b.empty_rows):
        xa, ya = _axis(row)
        notes.append({"text": "not available", "xref": f"{xa} domain", "yref": f"{ya} domain",
                      "x": 0.5, "y": 0.5, "showarrow": False,
                      "font": {"color": "#999", "size": 12}})
    layout["annotations"] = notes
    if not key:
        b.missing.append("events (reflector edges) not available")
    return RunFigure(spec={"layout": layout, "traces": b.traces}, missing=b.missing,
                     window_s=(t_lo, t_hi))


def _event_markers(b: _Builder, events: list[tuple[str, float]]) -> None:
    """Every event as a marker at the bottom of the speed panel, named on hover."""
    x = np.array([t for _, t in events])
    b.traces.append({"type": "scatter", "mode": "markers", "name": "events", "xaxis": "x",
                     "yaxis": "y", "x": pack16(x), "y": pack16(np.zeros(x.size)),
                     "text": [text(n) for n, _ in events],
                     "marker": {"symbol": "triangle-up", "size": 8, "color": "#444"},
                     "hovertemplate": "%{text} at %{x:.4f} s<extra></extra>"})


def _speed_panel(b: _Builder, raw: np.ndarray | None, cal: np.ndarray | None) -> None:
    if cal is not None:
        b.add(1, cal, name="calibrated speed", color=COLORWAY[0], scale=MPS_TO_KMH, width=1.8)
    else:
        b.missing.append("calibrated speed not available (no derived channel)")
    if raw is not None:
        b.add(1, raw, name="Correvit speed (raw)", color=COLORWAY[3], scale=MPS_TO_KMH,
              dash="dash")
    else:
        b.missing.append("raw Correvit speed not available")
    if raw is None and cal is None:
        b.empty_rows.add(1)


def _derived_panels(b: _Builder, derived: pd.DataFrame | None, dcols: list[str]) -> None:
    decel = _column(derived, find_derived(dcols, "deceleration"))
    if decel is not None:
        b.add(2, decel, name="deceleration", color=COLORWAY[0])
    else:
        b.absent(2, "deceleration not available")
    for row, key, what, scale in ((3, "slip", "slip", 100.0), (4, "p_abs", "ABS state", 1.0)):
        absent = []
        for k, w in enumerate(WHEELS):
            values = _column(derived, find_derived(dcols, key, w))
            if values is None:
                absent.append(w.upper())
                continue
            if key == "p_abs":
                b.add(row, values, name=f"p_ABS {w.upper()}", color=WHEEL_COLORS[w],
                      offset=3.0 * (len(WHEELS) - 1 - k), step=True)
            else:
                b.add(row, values, name=f"slip {w.upper()}", color=WHEEL_COLORS[w],
                      scale=scale)
        if len(absent) == len(WHEELS):
            b.absent(row, f"{what} per wheel not available")
        elif absent:
            b.missing.append(f"{what} of {', '.join(absent)} not available")


def _load_and_damper(b: _Builder, signals: pd.DataFrame | None, derived: pd.DataFrame | None,
                     dcols: list[str]) -> None:
    rim = _column(signals, "fz_rim_fl_n")
    contact = _column(derived, find_derived(dcols, "fz_contact"))
    if rim is not None:
        b.add(5, rim, name="Fz at the rim FL", color=COLORWAY[3], scale=1e-3)
    if contact is not None:
        b.add(5, contact, name="Fz at the contact patch FL", color=COLORWAY[0], scale=1e-3)
    if rim is None and contact is None:
        b.absent(5, "wheel load not available")
    elif contact is None:
        b.missing.append("contact-patch wheel load not available")
    found = 0
    for w in WHEELS:
        current = _column(signals, f"i_damper_{w}_a")
        if current is not None:
            found += 1
            b.add(6, current, name=f"I_D {w.upper()}", color=WHEEL_COLORS[w])
    if not found:
        b.absent(6, "damper currents not available")
