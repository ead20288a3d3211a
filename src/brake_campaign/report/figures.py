"""Figures of the campaign report: pure functions, tidy DataFrames in, plotly figures out.

A figure is plotly's JSON schema as plain dicts (:data:`Figure`: ``{"data": [trace, ...],
"layout": {...}}``, every trace with its ``type``), written straight into the page: building
``plotly.graph_objects`` validated every property on assignment, an eighth of the report
step's CPU on a 40-run campaign (``benchmarks/bench_report_cpu.py``). The subplot grids are
computed as plotly's ``make_subplots`` computes them (:func:`subplots`; the tests compare the
two); the tests validate every figure with ``plotly.graph_objects.Figure``.

Every axis names its quantity and unit (``Braking distance [m]``). Strings that came from an
input file (strategy names, run ids, test days) are HTML-escaped before plotly sees them:
plotly renders a subset of HTML in labels and hover text and decodes entities, so an escaped
``<script>`` shows as the characters it is made of.

The QC and diagnostics figures are in :mod:`brake_campaign.report.figures_qc`; the per-run signal
figures in :mod:`brake_campaign.report.run_figures`.
"""

from __future__ import annotations

import copy
import html
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from markupsafe import Markup

from brake_campaign.report.labels import unit_text

#: a plotly figure as plain dicts: ``{"data": [trace, ...], "layout": {...}}``
Figure = dict[str, Any]

# a small template: the default one adds ~10 kB of JSON to every figure
TEMPLATE: dict[str, Any] = {"layout": {
    "font": {"family": "system-ui, -apple-system, Segoe UI, sans-serif", "size": 12,
             "color": "#222"},
    "paper_bgcolor": "white", "plot_bgcolor": "white",
    "colorway": ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
                 "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"],
    "xaxis": {"showgrid": True, "gridcolor": "#e6e6e6", "zeroline": False, "showline": True,
              "linecolor": "#888", "ticks": "outside", "automargin": True,
              "title": {"standoff": 8}},
    "yaxis": {"showgrid": True, "gridcolor": "#e6e6e6", "zeroline": False, "showline": True,
              "linecolor": "#888", "ticks": "outside", "automargin": True,
              "title": {"standoff": 8}},
    "margin": {"l": 60, "r": 20, "t": 36, "b": 50},
    "legend": {"orientation": "h", "x": 0.0, "xanchor": "left", "y": 1.0, "yanchor": "bottom"},
    "hoverlabel": {"namelength": -1},
}}
COLORWAY: tuple[str, ...] = tuple(TEMPLATE["layout"]["colorway"])
FLAG_COLOR = "#d62728"
MUTED_COLOR = "#9a9a9a"


def figure(*traces: dict[str, Any]) -> Figure:
    """A figure of one plot (no subplot grid) holding ``traces``."""
    return {"data": list(traces), "layout": {}}


def subplots(rows: int = 1, cols: int = 1, *, titles: Sequence[str] = (),
             shared_xaxes: bool = False, shared_yaxes: bool = False,
             horizontal_spacing: float | None = None, vertical_spacing: float | None = None,
             row_heights: Sequence[float] | None = None) -> Figure:
    """An empty figure on a grid of subplots, laid out as plotly's ``make_subplots`` lays it.

    The same arithmetic, written here because ``make_subplots`` builds the layout through
    ``plotly.graph_objects``; the tests compare the two on many grids. Subplots are numbered
    row by row from the top left (:func:`axis_ids`); shared x axes match the bottom row's,
    shared y axes the first column's, and hide their tick labels; each title is centred above
    its subplot.

    Parameters
    ----------
    rows, cols : int
    titles : sequence of str
        One per subplot, in the order of the numbering ("" for none).
    shared_xaxes, shared_yaxes : bool
    horizontal_spacing, vertical_spacing : float, optional
        Between subplots, as a fraction of the figure's width or height [1] (plotly's
        defaults: 0.2 / cols, 0.3 / rows, 0.5 / rows with titles).
    row_heights : sequence of float, optional
        Relative heights of the rows, from the top [1].
    """
    hs = 0.2 / cols if horizontal_spacing is None else horizontal_spacing
    vs = (0.5 if titles else 0.3) / rows if vertical_spacing is None else vertical_spacing
    widths = [(1.0 - hs * (cols - 1)) / cols] * cols
    if row_heights is None:
        heights = [(1.0 - vs * (rows - 1)) / rows] * rows
    else:  # from the bottom, as plotly sums them
        total = float(sum(row_heights))
        heights = [(1.0 - vs * (rows - 1)) * (h / total) for h in reversed(row_heights)]
    layout: dict[str, Any] = {}
    notes = []
    for r in range(rows):
        up = rows - 1 - r  # rows below this one
        y0 = sum(heights[:up]) + up * vs
        y_domain = [_clip(y0), _clip(y0 + heights[up])]
        for c in range(cols):
            x0 = sum(widths[:c]) + c * hs
            x_domain = [x0, x0 + widths[c]]
            xa, ya = axis_ids(r + 1, c + 1, cols)
            layout[f"xaxis{xa[1:]}"] = {"anchor": ya, "domain": x_domain}
            layout[f"yaxis{ya[1:]}"] = {"anchor": xa, "domain": y_domain}
            k = r * cols + c
            if k < len(titles) and titles[k]:
                notes.append({"y": y_domain[1], "xref": "paper", "x": sum(x_domain) / 2.0,
                              "yref": "paper", "text": titles[k], "showarrow": False,
                              "font": {"size": 16}, "xanchor": "center", "yanchor": "bottom"})
            if shared_xaxes and r < rows - 1:
                layout[f"xaxis{xa[1:]}"].update(matches=axis_ids(rows, c + 1, cols)[0],
                                                showticklabels=False)
            if shared_yaxes and c > 0:
                layout[f"yaxis{ya[1:]}"].update(matches=axis_ids(r + 1, 1, cols)[1],
                                                showticklabels=False)
    if notes:
        layout["annotations"] = notes
    return {"data": [], "layout": layout}


def _clip(y: float) -> float:
    """A domain bound a rounding error outside [0, 1] put back on its edge, as plotly does."""
    return 0.0 if -0.01 < y < 0.0 else 1.0 if 1.0 < y < 1.01 else y


def axis_ids(row: int, col: int, cols: int = 1) -> tuple[str, str]:
    """The x and y axis ids (``"x"``, ``"y2"`` ...) of a subplot of a grid of ``cols``
    columns, numbered row by row from the top left as ``make_subplots`` does."""
    n = (row - 1) * cols + col
    return ("x", "y") if n == 1 else (f"x{n}", f"y{n}")


def add_trace(fig: Figure, trace: dict[str, Any], row: int | None = None, col: int = 1,
              cols: int = 1) -> None:
    """Append ``trace``, on the subplot (``row``, ``col``) of a grid of ``cols`` columns where
    given."""
    if row is not None:
        trace["xaxis"], trace["yaxis"] = axis_ids(row, col, cols)
    fig["data"].append(trace)


def update_axis(fig: Figure, axis: str, **props: Any) -> None:
    """Set properties of one axis (``"x"``, ``"y2"`` ...); ``title`` is the title's text."""
    name = f"{axis[0]}axis{axis[1:]}"
    target = fig["layout"].setdefault(name, {})
    for key, value in props.items():
        if key == "title":
            target.setdefault("title", {})["text"] = value
        else:
            target[key] = value


def add_vline(fig: Figure, x: float, line: dict[str, Any], axes: tuple[str, str] = ("x", "y")
              ) -> None:
    """A vertical line at ``x`` across the plot of ``axes``."""
    fig["layout"].setdefault("shapes", []).append(
        {"type": "line", "x0": x, "x1": x, "xref": axes[0], "y0": 0, "y1": 1,
         "yref": f"{axes[1]} domain", "line": line})


def add_hline(fig: Figure, y: float, line: dict[str, Any]) -> None:
    """A horizontal line at ``y`` across the plot."""
    fig["layout"].setdefault("shapes", []).append(
        {"type": "line", "x0": 0, "x1": 1, "xref": "x domain", "y0": y, "y1": y, "yref": "y",
         "line": line})


@dataclass(frozen=True)
class Quantity:
    """A column with the words and unit shown on an axis."""

    column: str
    label: str
    unit: str

    @property
    def title(self) -> str:
        """The axis title, ``label [unit]``."""
        return axis_title(self.label, self.unit)


#: characters of an input string that HTML cannot show (NUL, the C0 controls but tab and the
#: line breaks, DEL): written as their escape, ``\x00``, as the error messages write them
_UNPRINTABLE = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")


def printable(value: Any) -> Any:
    r"""A string with its unprintable characters escaped (``"dr\x00iver"``); anything else,
    and markup the report made itself (``Markup``), as it is."""
    if isinstance(value, str) and not isinstance(value, Markup):
        return _UNPRINTABLE.sub(lambda m: f"\\x{ord(m.group()):02x}", value)
    return value


def axis_title(label: str, unit: str) -> str:
    """``"Label [unit]"`` with the unit as a reader writes it (m/s², °C); dimensionless
    quantities get ``[1]``."""
    return f"{label} [{unit_text(unit) or '1'}]"


def text(value: object) -> str:
    r"""An input-file string made safe for plotly labels (HTML-escaped, unprintable characters
    escaped as ``\x00``)."""
    return html.escape(printable("" if value is None else str(value)), quote=False)


def strategy_colors(strategies: Sequence[str]) -> dict[str, str]:
    """One fixed colour per strategy, in the given order, the same in every figure."""
    return {s: COLORWAY[i % len(COLORWAY)] for i, s in enumerate(strategies)}


def _new(fig: Figure, *, height: int = 360) -> Figure:
    """Apply the report's template; the report's heading above the figure is its title."""
    fig["layout"].update(template=copy.deepcopy(TEMPLATE), height=height)
    return fig


def _hover_ids(frame: pd.DataFrame) -> list[str]:
    if "run_id" not in frame.columns:
        return [text(i) for i in frame.index]
    return [text(r) for r in frame["run_id"]]


def distribution_figure(runs: pd.DataFrame, q: Quantity, *, strategies: Sequence[str],
                        colors: Mapping[str, str]) -> Figure:
    """Box and every run as a point, per strategy, of one response.

    Parameters
    ----------
    runs : DataFrame
        Compared runs: ``strategy``, ``run_id`` and ``q.column``.
    q : Quantity
        The response, e.g. corrected braking distance [m].
    """
    fig = figure()
    for s in strategies:
        part = runs[runs["strategy"] == s]
        add_trace(fig, {
            "type": "box", "x": [text(s)] * len(part), "y": part[q.column].to_numpy(dtype=float),
            "name": text(s), "boxpoints": "all", "jitter": 0.4, "pointpos": 0,
            "marker": {"color": colors.get(s), "size": 6}, "line": {"color": colors.get(s)},
            "fillcolor": "rgba(0,0,0,0)", "customdata": _hover_ids(part), "boxmean": True,
            "hovertemplate": "run %{customdata}<br>%{y:.3f} " + text(q.unit) + "<extra></extra>",
        })
    fig["layout"]["showlegend"] = False
    update_axis(fig, "x", title="Damper strategy")
    update_axis(fig, "y", title=q.title)
    return _new(fig)


def forest_figure(contrasts: pd.DataFrame, q: Quantity, *, baseline: str) -> Figure:
    """Adjusted contrasts against the baseline with 95 % intervals, in the unit and in %.

    ``contrasts`` has the columns of :attr:`Comparison.contrasts` (``strategy, estimate,
    ci_low, ci_high, estimate_pct, ci_low_pct, ci_high_pct``; ``naive_*`` where present).
    """
    fig = subplots(1, 2, shared_yaxes=True, horizontal_spacing=0.06)
    names = [text(s) for s in contrasts["strategy"]]
    for col, suffix, unit in ((1, "", q.unit), (2, "_pct", "%")):
        est = contrasts[f"estimate{suffix}"].to_numpy(dtype=float)
        lo = contrasts[f"ci_low{suffix}"].to_numpy(dtype=float)
        hi = contrasts[f"ci_high{suffix}"].to_numpy(dtype=float)
        add_trace(fig, {
            "type": "scatter", "x": est, "y": names, "mode": "markers",
            "name": "adjusted (95 % CI)",
            "marker": {"size": 11, "color": COLORWAY[0], "symbol": "diamond"},
            "error_x": {"type": "data", "symmetric": False, "array": hi - est,
                        "arrayminus": est - lo, "thickness": 2},
            "showlegend": col == 1,
            "hovertemplate": "%{y}: %{x:.3f} " + unit + "<extra>adjusted</extra>",
        }, row=1, col=col, cols=2)
        if suffix == "" and "naive_estimate" in contrasts.columns:
            nv = contrasts["naive_estimate"].to_numpy(dtype=float)
            nlo = contrasts.get("naive_ci_low", pd.Series(np.nan, index=contrasts.index))
            nhi = contrasts.get("naive_ci_high", pd.Series(np.nan, index=contrasts.index))
            add_trace(fig, {
                "type": "scatter", "x": nv, "y": names, "mode": "markers",
                "name": "naive difference of means",
                "marker": {"size": 9, "color": MUTED_COLOR, "symbol": "circle-open"},
                "error_x": {"type": "data", "symmetric": False,
                            "array": nhi.to_numpy(dtype=float) - nv,
                            "arrayminus": nv - nlo.to_numpy(dtype=float), "color": MUTED_COLOR},
                "hovertemplate": "%{y}: %{x:.3f} " + unit + "<extra>naive</extra>",
            }, row=1, col=1, cols=2)
        axes = axis_ids(1, col, cols=2)
        add_vline(fig, 0.0, {"color": "#444", "dash": "dot"}, axes)
        what = "Difference to" if col == 1 else "Difference in % of"
        update_axis(fig, axes[0], title=axis_title(f"{what} {text(baseline)}", unit))
    update_axis(fig, "y", title="Strategy", autorange="reversed")
    height = 180 + 45 * max(len(contrasts), 1)
    return _new(fig, height=height)


def covariate_figure(runs: pd.DataFrame, response: Quantity, covariates: Sequence[Quantity],
                     *, colors: Mapping[str, str],
                     slopes: Mapping[str, float] | None = None) -> Figure:
    """Response against each numeric nuisance parameter, per strategy, with a fitted line.

    The line is the model's adjusted slope (``slopes``, per covariate column) drawn through
    the mean point where given, else a least-squares line of the plotted runs.
    """
    n = max(len(covariates), 1)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig = subplots(rows, cols, shared_yaxes=True, vertical_spacing=0.16 / rows * 2,
                   horizontal_spacing=0.05)
    slopes = slopes or {}
    y_all = runs[response.column].to_numpy(dtype=float)
    for k, c in enumerate(covariates):
        r, col = k // cols + 1, k % cols + 1
        for s, color in colors.items():
            part = runs[runs["strategy"] == s]
            add_trace(fig, {
                "type": "scatter", "x": part[c.column].to_numpy(dtype=float),
                "y": part[response.column].to_numpy(dtype=float),
                "mode": "markers", "name": text(s), "legendgroup": text(s),
                "showlegend": k == 0, "marker": {"color": color, "size": 6},
                "customdata": _hover_ids(part),
                "hovertemplate": "run %{customdata}<br>%{x:.3g}, %{y:.3f}<extra>" + text(s)
                + "</extra>"}, row=r, col=col, cols=cols)
        x_all = runs[c.column].to_numpy(dtype=float)
        ok = np.isfinite(x_all) & np.isfinite(y_all)
        if ok.sum() >= 2 and np.ptp(x_all[ok]) > 0:
            xs = np.array([x_all[ok].min(), x_all[ok].max()])
            if c.column in slopes and np.isfinite(slopes[c.column]):
                b = float(slopes[c.column])
                ys = y_all[ok].mean() + b * (xs - x_all[ok].mean())
                name, dash = "model slope (adjusted)", "solid"
            else:
                b, a = np.polyfit(x_all[ok], y_all[ok], 1)
                ys = a + b * xs
                name, dash = "least-squares line", "dash"
            unit = f"{response.unit}/({c.unit})" if c.unit else response.unit
            add_trace(fig, {
                "type": "scatter", "x": xs, "y": ys, "mode": "lines",
                "line": {"color": "#333", "dash": dash}, "name": name, "legendgroup": "fit",
                "showlegend": k == 0, "hovertemplate": f"slope {b:.4g} {unit}<extra></extra>"},
                row=r, col=col, cols=cols)
        xa, ya = axis_ids(r, col, cols)
        update_axis(fig, xa, title=c.title)
        if col == 1:
            update_axis(fig, ya, title=response.title)
    return _new(fig, height=100 + 290 * rows)


def drift_figure(runs: pd.DataFrame, quantities: Sequence[Quantity], *,
                 colors: Mapping[str, str]) -> Figure:
    """Each quantity against the run sequence (campaign order), coloured by strategy.

    ``runs`` must be sorted in driving order; days are separated by dotted lines where a
    ``test_day`` column is present.
    """
    n = max(len(quantities), 1)
    fig = subplots(n, 1, shared_xaxes=True, vertical_spacing=0.12 / max(n, 1) + 0.04,
                   titles=[text(q.label) for q in quantities])
    seq = np.arange(len(runs))
    for k, q in enumerate(quantities, start=1):
        for s, color in colors.items():
            m = (runs["strategy"] == s).to_numpy()
            add_trace(fig, {
                "type": "scatter", "x": seq[m], "y": runs.loc[m, q.column].to_numpy(dtype=float),
                "mode": "markers", "name": text(s), "legendgroup": text(s),
                "showlegend": k == 1, "marker": {"color": color, "size": 6},
                "customdata": _hover_ids(runs[m]),
                "hovertemplate": "run %{customdata}: %{y:.3f}<extra>" + text(s) + "</extra>",
            }, row=k)
        update_axis(fig, axis_ids(k, 1)[1], title=f"[{text(unit_text(q.unit)) or '1'}]")
    if "test_day" in runs.columns:
        day = runs["test_day"].astype(str).to_numpy()
        drawn = [k for k in range(1, n + 1) if any(t["yaxis"] == axis_ids(k, 1)[1]
                                                   for t in fig["data"])]
        for i in np.flatnonzero(day[1:] != day[:-1]) + 1:
            for k in drawn:  # across every panel that has runs
                add_vline(fig, i - 0.5, {"color": "#555", "dash": "dot"}, axis_ids(k, 1))
    update_axis(fig, axis_ids(n, 1)[0],
                title="Run in driving order (0 = first run of the campaign) [1]")
    for note in fig["layout"].get("annotations", ()):
        note.setdefault("font", {})["size"] = 12
        note.update(xanchor="left", x=0.0)
    return _new(fig, height=160 + 210 * n)


def balance_figure(balance: pd.DataFrame, *, colors: Mapping[str, str]) -> Figure:
    """Standardised mean difference of each nuisance parameter, per strategy.

    ``balance``: tidy, columns ``parameter`` (label), ``strategy``, ``smd`` [1]. Lines at
    ±0.1 (well balanced) and ±0.25 (imbalance worth adjusting for).
    """
    fig = figure()
    for s in balance["strategy"].drop_duplicates():
        part = balance[balance["strategy"] == s]
        add_trace(fig, {
            "type": "scatter", "x": part["smd"].to_numpy(dtype=float),
            "y": [text(p) for p in part["parameter"]], "mode": "markers", "name": text(s),
            "marker": {"size": 10, "color": colors.get(s)},
            "hovertemplate": "%{y}: SMD %{x:.2f}<extra>" + text(s) + "</extra>"})
    for x, dash in ((-0.25, "dash"), (-0.1, "dot"), (0.1, "dot"), (0.25, "dash")):
        add_vline(fig, x, {"color": "#888", "dash": dash})
    add_vline(fig, 0, {"color": "#444"})
    update_axis(fig, "x", title="Standardised mean difference to the baseline [1]")
    update_axis(fig, "y", autorange="reversed")
    n = balance["parameter"].nunique()
    return _new(fig, height=140 + 32 * max(n, 3))


def variance_figure(shares: pd.DataFrame) -> Figure:
    """Share of the run-to-run variance each parameter explains.

    ``shares``: columns ``parameter`` (label) and ``share_pct`` [%].
    """
    part = shares.sort_values("share_pct")
    fig = figure({
        "type": "bar", "x": part["share_pct"].to_numpy(dtype=float),
        "y": [text(p) for p in part["parameter"]], "orientation": "h",
        "marker": {"color": COLORWAY[0]}, "hovertemplate": "%{y}: %{x:.1f} %<extra></extra>"})
    update_axis(fig, "x", title="Share of the variance explained [%]")
    return _new(fig, height=140 + 30 * max(len(part), 3))
