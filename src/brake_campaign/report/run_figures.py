"""The per-run figure: one stacked chart of a run's braking, packed for lazy drawing.

Eight panels share the time axis: calibrated and raw speed with the detected events (both
reflector edges), deceleration, slip per wheel, ABS state per wheel, wheel load per wheel (the
series sensors' estimate, and at FL the rim and its contact patch), braking force per wheel,
friction used μ per wheel, damper currents. Below them, μ over slip per wheel in the ABS phase
with the μ-slip curve fitted to the run (seed 2.3: how close the ABS kept each wheel to the
peak). The wheel-force traces carry a third of the points of the others, the μ-slip clouds a
hundred evenly spaced samples, to keep the page small. A run's figure is not drawn when the
page opens:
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

from brake_campaign.process.forces.mu_slip import burckhardt
from brake_campaign.report.downsample import RUN_TRACE_POINTS, downsample, pack16, step_points
from brake_campaign.report.figures import COLORWAY, MUTED_COLOR, subplots, text

WHEELS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
WHEEL_COLORS = dict(zip(WHEELS, COLORWAY[:4], strict=True))
MUTED = MUTED_COLOR
MPS_TO_KMH = 3.6

# panel key -> (y-axis title, height share); all on the time axis
PANELS: tuple[tuple[str, str, float], ...] = (
    ("speed", "Speed [km/h]", 1.3),
    ("decel", "Deceleration [m/s^2]", 1.0),
    ("slip", "Braking slip [%]", 1.0),
    ("abs", "ABS state p_ABS per wheel [1]", 1.0),
    ("load", "Wheel load [kN]", 1.0),
    ("force", "Braking force [kN]", 1.0),
    ("mu", "Friction used mu [1]", 1.0),
    ("damper", "Damper current [A]", 1.0),
)
ROW = {key: i for i, (key, _, _) in enumerate(PANELS, start=1)}
#: the μ-slip panel below the time panels: its own axes (slip [%], μ [1]) and height share
MU_SLIP_ROW = len(PANELS) + 1
MU_SLIP_HEIGHT = 2.2
#: the share of the points the wheel-force traces get; samples of each wheel's μ-slip
#: cloud, and points of each fitted curve (drawn as a spline)
WHEEL_FORCE_SHARE = 0.3
MU_SLIP_POINTS = 100
CURVE_POINTS = 20
#: the ABS phase the cloud is taken from: braking, μ above this [1], speed above this
#: fraction of its maximum [1]
MU_SLIP_MIN_MU = 0.05
MU_SLIP_MIN_SPEED_FRACTION = 0.2

# processed channel -> regular expression on the derived table's column names ({w}: wheel)
DERIVED_PATTERNS: dict[str, str] = {
    "speed_calibrated": r"^(speed|v)_?(x_)?(cal|calibrated|corrected)\w*_mps$",
    "deceleration": r"^(deceleration|decel|a_x_(cal|calibrated|braking))\w*_mps2$",
    "slip": r"^(slip|lambda)\w*_{w}(_\w*)?$",
    "p_abs": r"^(p_abs|abs_state)\w*_{w}(_\w*)?$",
    "fz_contact": r"^fz_(contact|cp|patch|contact_patch)\w*_fl\w*_n$",
    "fz_wheel": r"^fz_{w}_n$",
    "fb": r"^(fb|f_b|braking_force)_{w}_n$",
    "mu": r"^mu_{w}$",
    "slip_fit": r"^slip_(corrected|cal|calibrated)_{w}$",
}

# the names brake_campaign.process.process_run gives them, tried before the patterns
DERIVED_NAMES: dict[str, str] = {
    "speed_calibrated": "speed_calibrated_mps",
    "deceleration": "deceleration_mps2",
    "slip": "slip_{w}",
    "p_abs": "p_abs_{w}",
    "fz_contact": "fz_contact_fl_n",
    "fz_wheel": "fz_{w}_n",
    "fb": "fb_{w}_n",
    "mu": "mu_{w}",
    "slip_fit": "slip_corrected_{w}",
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
        """Number of traces of the figure."""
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
    heights = [h for _, _, h in PANELS] + [MU_SLIP_HEIGHT]
    layout = subplots(MU_SLIP_ROW, 1, vertical_spacing=0.02,
                      row_heights=[h / sum(heights) for h in heights])["layout"]
    last = len(PANELS)
    for i, (_, title, _) in enumerate(PANELS, start=1):
        layout[f"yaxis{'' if i == 1 else i}"]["title"] = {"text": title, "font": {"size": 11}}
        if i > 1:       # the time panels share the first one's axis
            layout[f"xaxis{i}"]["matches"] = "x"
        if i < last:
            layout[f"xaxis{'' if i == 1 else i}"]["showticklabels"] = False
    layout[f"xaxis{last}"]["title"] = {"text": "Time since the recording start [s]"}
    layout[f"xaxis{MU_SLIP_ROW}"]["title"] = {"text": "Braking slip (latency and scale "
                                                     "corrected) [%]"}
    layout[f"yaxis{MU_SLIP_ROW}"]["title"] = {"text": "Friction used mu [1]",
                                              "font": {"size": 11}}
    # room between the time axis' labels and the μ-slip panel
    dom = layout[f"yaxis{MU_SLIP_ROW}"]["domain"]
    layout[f"yaxis{MU_SLIP_ROW}"]["domain"] = [dom[0], dom[1] - 0.03]
    offsets = [3.0 * (len(WHEELS) - 1 - k) for k in range(len(WHEELS))]
    layout[f"yaxis{ROW['abs']}"].update(tickvals=offsets, ticktext=[w.upper() for w in WHEELS],
                                        range=[-1.6, offsets[0] + 1.6])
    layout.update(height=2050, margin={"l": 70, "r": 20, "t": 30, "b": 50},
                  legend={"orientation": "v", "x": 1.01, "xanchor": "left", "y": 1.0,
                          "yanchor": "top", "font": {"size": 10}},
                  hovermode="x unified")
    return layout


def time_panels_bottom() -> float:
    """Where the lowest time panel starts, as a fraction of the figure's height [1]."""
    return float(_base_layout()[f"yaxis{len(PANELS)}"]["domain"][0])


def run_layout() -> dict[str, Any]:
    """The layout every per-run figure shares: eight panels on one time axis, the μ-slip
    panel below."""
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
            width: float = 1.3, points: int | None = None, legendgroup: str | None = None
            ) -> None:
        y = np.asarray(values, dtype=np.float64)[self.window] * scale + offset
        n_points = points or self.n_points
        # a held signal (CAN values on the 2 kHz grid, a constant current) is drawn exactly
        # from its change points when it has fewer of them than the points allowed
        step = step or change_count(y) + 2 <= n_points
        x, y = step_points(self.t, y) if step else downsample(self.t, y, n_points)
        xa, ya = _axis(row)
        line: dict[str, Any] = {"color": color, "width": width}
        if dash:
            line["dash"] = dash
        if step:
            line["shape"] = "hv"
        trace = {"type": "scatter", "mode": "lines", "name": name, "xaxis": xa, "yaxis": ya,
                 "line": line, "x": pack16(x, step=self.dt_s), "y": pack16(y),
                 "hoverinfo": "skip" if offset else "x+y+name"}
        if legendgroup:
            trace["legendgroup"] = legendgroup
        self.traces.append(trace)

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
                    n_points: int = RUN_TRACE_POINTS,
                    curves: dict[str, tuple[float, float, float]] | None = None
                    ) -> RunFigure | None:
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
        Points per dense trace after MinMaxLTTB (the wheel forces get half).
    curves : dict, optional
        Per wheel (``fl`` ...) the Burckhardt coefficients (c1, c2, c3) fitted to the run
        (runs table ``mu_slip_c1_fl`` ...), drawn over the μ-slip cloud.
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
    _wheel_force_panels(b, derived, dcols)
    _mu_slip_panel(b, derived, dcols, curves or {})
    shown = [(n, round(t, 5)) for n, t in ev if t_lo <= t <= t_hi]
    bottom = round(time_panels_bottom(), 4)
    layout: dict[str, Any] = {"shapes": [
        {"type": "line", "xref": "x", "yref": "paper", "x0": t, "x1": t, "y0": bottom, "y1": 1,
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
        b.add(ROW["decel"], decel, name="deceleration", color=COLORWAY[0])
    else:
        b.absent(ROW["decel"], "deceleration not available")
    for row, key, what, scale in ((ROW["slip"], "slip", "slip", 100.0),
                                  (ROW["abs"], "p_abs", "ABS state", 1.0)):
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
    row = ROW["load"]
    if rim is not None:
        b.add(row, rim, name="Fz at the rim FL", color=MUTED, scale=1e-3, width=1.0)
    if contact is not None:
        b.add(row, contact, name="Fz at the contact patch FL (rim)", color="#222",
              scale=1e-3, dash="dot", width=1.0)
    if rim is None and contact is None:
        b.missing.append("wheel load at the rim not available")
    elif contact is None:
        b.missing.append("contact-patch wheel load not available")
    found = 0
    for w in WHEELS:
        current = _column(signals, f"i_damper_{w}_a")
        if current is not None:
            found += 1
            b.add(ROW["damper"], current, name=f"I_D {w.upper()}", color=WHEEL_COLORS[w])
    if not found:
        b.absent(ROW["damper"], "damper currents not available")


def _wheel_force_panels(b: _Builder, derived: pd.DataFrame | None, dcols: list[str]) -> None:
    """Wheel load, braking force and μ per wheel (series sensors), at
    :data:`WHEEL_FORCE_SHARE` of the points."""
    half = max(int(WHEEL_FORCE_SHARE * b.n_points), 4)
    for key, what, scale in (("fz_wheel", "Fz", 1e-3), ("fb", "F_B", 1e-3), ("mu", "mu", 1.0)):
        row = ROW["load" if key == "fz_wheel" else "force" if key == "fb" else "mu"]
        absent = []
        for w in WHEELS:
            values = _column(derived, find_derived(dcols, key, w))
            if values is None or not np.isfinite(values[b.window]).any():
                absent.append(w.upper())
                continue
            b.add(row, values, name=f"{what} {w.upper()}", color=WHEEL_COLORS[w], scale=scale,
                  points=half, legendgroup=w)
        if len(absent) == len(WHEELS):
            if key == "fz_wheel" and any(t["yaxis"] == _axis(row)[1] for t in b.traces):
                b.missing.append("wheel load per wheel not available")
            else:
                b.absent(row, f"{'wheel load' if key == 'fz_wheel' else what} per wheel "
                              "not available")
        elif absent:
            b.missing.append(f"{what} of {', '.join(absent)} not available")


def mu_slip_cloud(slip: np.ndarray, mu: np.ndarray, speed_mps: np.ndarray | None = None,
                  n_points: int = MU_SLIP_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Evenly spaced (slip, μ) samples [1] of the braking: μ above :data:`MU_SLIP_MIN_MU`
    and, where the speed [m/s] is given, above :data:`MU_SLIP_MIN_SPEED_FRACTION` of its
    maximum (the ABS phase, not the last metres where the wheels lock)."""
    ok = np.isfinite(slip) & np.isfinite(mu) & (mu > MU_SLIP_MIN_MU) & (slip >= 0.0) \
        & (slip <= 1.0)
    if speed_mps is not None and np.isfinite(speed_mps).any():
        ok &= np.nan_to_num(speed_mps) >= MU_SLIP_MIN_SPEED_FRACTION * np.nanmax(speed_mps)
    idx = np.flatnonzero(ok)
    if idx.size > n_points:
        idx = idx[np.linspace(0, idx.size - 1, n_points).astype(np.int64)]
    return slip[idx], mu[idx]


def _mu_slip_panel(b: _Builder, derived: pd.DataFrame | None, dcols: list[str],
                   curves: dict[str, tuple[float, float, float]]) -> None:
    xa, ya = _axis(MU_SLIP_ROW)
    drawn = 0
    top = 0.0
    speed = _column(derived, find_derived(dcols, "speed_calibrated"))
    speed = speed[b.window] if speed is not None else None
    for w in WHEELS:
        slip = _column(derived, find_derived(dcols, "slip_fit", w))
        mu = _column(derived, find_derived(dcols, "mu", w))
        if slip is None or mu is None:
            continue
        x, y = mu_slip_cloud(slip[b.window], mu[b.window], speed)
        if not x.size:
            continue
        drawn += 1
        top = max(top, float(x.max()))
        b.traces.append({"type": "scatter", "mode": "markers", "name": f"mu(slip) {w.upper()}",
                         "xaxis": xa, "yaxis": ya, "legendgroup": w, "showlegend": False,
                         "marker": {"size": 3, "color": WHEEL_COLORS[w], "opacity": 0.45},
                         "x": pack16(100.0 * x), "y": pack16(y), "hoverinfo": "x+y+name"})
    for w in WHEELS:
        c = curves.get(w)
        if c is None or not all(np.isfinite(c)) or not drawn:
            continue
        s = np.linspace(0.0, max(top, 0.3), CURVE_POINTS)
        b.traces.append({"type": "scatter", "mode": "lines", "name": f"fitted curve {w.upper()}",
                         "xaxis": xa, "yaxis": ya, "legendgroup": w, "showlegend": False,
                         "line": {"color": WHEEL_COLORS[w], "width": 2, "shape": "spline"},
                         "x": pack16(100.0 * s), "y": pack16(burckhardt(s, *c)),
                         "hoverinfo": "x+y+name"})
    if not drawn:
        b.absent(MU_SLIP_ROW, "mu over slip not available (no braking force or slip per wheel)")
