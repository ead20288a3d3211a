"""Figures of the levers section: why a strategy changed the distance.

Pure functions, tidy DataFrames in, figures (plain dicts) out, like
:mod:`brake_campaign.report.figures`: the per-run lever metrics by strategy (a box and every
run as a point), the per-wheel metrics grouped by wheel and strategy, and the adjusted
contrasts of every lever in per cent of the baseline in one forest plot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from brake_campaign.report.figures import (
    COLORWAY,
    Figure,
    Quantity,
    _hover_ids,
    _new,
    add_trace,
    add_vline,
    axis_ids,
    axis_title,
    figure,
    subplots,
    text,
    update_axis,
)


def strip_grid_figure(runs: pd.DataFrame, quantities: Sequence[Quantity], *,
                      strategies: Sequence[str], colors: Mapping[str, str],
                      columns: int = 3) -> Figure:
    """One panel per quantity: per strategy a box and every run as a point.

    ``runs`` holds ``strategy``, ``run_id`` and the quantities' columns (NaN drawn as gaps).
    """
    n = max(len(quantities), 1)
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    fig = subplots(rows, cols, horizontal_spacing=0.08, vertical_spacing=0.28 / rows,
                   titles=[text(q.label) for q in quantities])
    for k, q in enumerate(quantities):
        r, c = k // cols + 1, k % cols + 1
        for s in strategies:
            part = runs[runs["strategy"] == s]
            add_trace(fig, {
                "type": "box", "x": [text(s)] * len(part),
                "y": pd.to_numeric(part[q.column], errors="coerce").to_numpy(dtype=float),
                "name": text(s), "legendgroup": text(s), "showlegend": k == 0,
                "boxpoints": "all", "jitter": 0.4, "pointpos": 0,
                "marker": {"color": colors.get(s), "size": 5}, "line": {"color": colors.get(s)},
                "fillcolor": "rgba(0,0,0,0)", "customdata": _hover_ids(part),
                "hovertemplate": "run %{customdata}<br>%{y:.4g} " + text(q.unit)
                + "<extra></extra>"}, row=r, col=c, cols=cols)
        update_axis(fig, axis_ids(r, c, cols)[1], title=f"[{text(q.unit) or '1'}]")
    _title_font(fig)
    _legend_on_top(fig)
    return _new(fig, height=90 + 250 * rows)


def wheel_metric_figure(runs: pd.DataFrame, metrics: Sequence[tuple[str, str, str]], *,
                        wheels: Sequence[str], strategies: Sequence[str],
                        colors: Mapping[str, str]) -> Figure:
    """One panel per metric: at each wheel, a box per strategy (grouped).

    ``metrics`` are (column pattern with ``{w}``, label, unit), e.g.
    ``("mu_utilisation_{w}", "Friction utilisation", "1")``.
    """
    n = max(len(metrics), 1)
    fig = subplots(1, n, horizontal_spacing=0.07,
                   titles=[text(label) for _, label, _ in metrics])
    for k, (pattern, _, unit) in enumerate(metrics, start=1):
        for s in strategies:
            part = runs[runs["strategy"] == s]
            xs: list[str] = []
            ys: list[float] = []
            ids: list[str] = []
            for w in wheels:
                col = pattern.replace("{w}", w)
                values = (pd.to_numeric(part[col], errors="coerce").to_numpy(dtype=float)
                          if col in part.columns else np.full(len(part), np.nan))
                xs += [w.upper()] * len(part)
                ys += values.tolist()
                ids += _hover_ids(part)
            add_trace(fig, {
                "type": "box", "x": xs, "y": ys, "name": text(s), "legendgroup": text(s),
                "showlegend": k == 1, "offsetgroup": text(s), "boxpoints": "all",
                "jitter": 0.3, "pointpos": 0, "marker": {"color": colors.get(s), "size": 4},
                "line": {"color": colors.get(s)}, "fillcolor": "rgba(0,0,0,0)",
                "customdata": ids,
                "hovertemplate": "run %{customdata} %{x}<br>%{y:.4g} " + text(unit)
                + "<extra>" + text(s) + "</extra>"}, row=1, col=k, cols=n)
        xa, ya = axis_ids(1, k, n)
        update_axis(fig, ya, title=f"[{unit or '1'}]")
        update_axis(fig, xa, title="Wheel")
    fig["layout"]["boxmode"] = "group"
    _title_font(fig)
    _legend_on_top(fig)
    return _new(fig, height=410)


def _title_font(fig: Figure) -> None:
    """The subplot titles a little smaller than plotly's."""
    for note in fig["layout"].get("annotations", ()):
        note.setdefault("font", {})["size"] = 11


def _legend_on_top(fig: Figure) -> None:
    """The legend above the subplot titles: at the top of the figure, with room below it."""
    fig["layout"]["legend"] = {"yref": "container", "y": 0.99, "yanchor": "top"}
    fig["layout"]["margin"] = {"t": 70}


def lever_forest_figure(contrasts: pd.DataFrame, *, labels: Mapping[str, str],
                        colors: Mapping[str, str], baseline: str) -> Figure:
    """Adjusted contrasts of every lever against the baseline [% of its adjusted mean].

    ``contrasts``: rows of :attr:`Comparison.contrasts` of several responses (``response,
    strategy, estimate_pct, ci_low_pct, ci_high_pct``); ``labels`` names each response.
    """
    fig = figure()
    order = list(dict.fromkeys(contrasts["response"]))
    names = [text(labels.get(r, r)) for r in order]
    strategies = list(dict.fromkeys(contrasts["strategy"]))
    for i, s in enumerate(strategies):
        part = contrasts[contrasts["strategy"] == s].set_index("response").reindex(order)
        est = part["estimate_pct"].to_numpy(dtype=float)
        lo = part["ci_low_pct"].to_numpy(dtype=float)
        hi = part["ci_high_pct"].to_numpy(dtype=float)
        add_trace(fig, {
            "type": "scatter", "x": est, "y": names, "mode": "markers", "name": text(s),
            "marker": {"size": 10, "symbol": "diamond",
                       "color": colors.get(s, COLORWAY[(i + 1) % len(COLORWAY)])},
            "error_x": {"type": "data", "symmetric": False, "array": hi - est,
                        "arrayminus": est - lo, "thickness": 2},
            "hovertemplate": "%{y}: %{x:.2f} %<extra>" + text(s) + "</extra>"})
    add_vline(fig, 0.0, {"color": "#444", "dash": "dot"})
    fig["layout"]["scattermode"] = "group"
    update_axis(fig, "x", title=axis_title(f"Adjusted difference in % of {text(baseline)}",
                                           "%"))
    update_axis(fig, "y", autorange="reversed")
    return _new(fig, height=160 + 34 * max(len(order), 3))
