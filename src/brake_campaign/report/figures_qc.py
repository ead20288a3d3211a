"""Quality-control and model-diagnostic figures: pure functions, DataFrames in, figures (plain
dicts, :data:`brake_campaign.report.figures.Figure`) out."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd
from scipy import stats as sps

from brake_campaign.report.figures import (
    FLAG_COLOR,
    MUTED_COLOR,
    Figure,
    _hover_ids,
    _new,
    add_hline,
    add_trace,
    axis_ids,
    axis_title,
    figure,
    subplots,
    text,
    update_axis,
)


def _by_strategy(fig: Figure, runs: pd.DataFrame, x: np.ndarray, y: np.ndarray,
                 colors: Mapping[str, str], *, row: int = 1, legend: bool = True,
                 fmt: str = ".4g") -> None:
    strategy = runs["strategy"].astype(str).to_numpy() if "strategy" in runs else None
    groups = colors.items() if strategy is not None else [("runs", MUTED_COLOR)]
    for s, color in groups:
        m = strategy == s if strategy is not None else np.ones(len(runs), dtype=bool)
        if not m.any():
            continue
        add_trace(fig, {
            "type": "scatter", "x": x[m], "y": y[m], "mode": "markers", "name": text(s),
            "legendgroup": text(s), "showlegend": legend,
            "marker": {"color": color, "size": 7}, "customdata": _hover_ids(runs[m]),
            "hovertemplate": "run %{customdata}: %{y:" + fmt + "}<extra></extra>"}, row=row)


def calibration_figure(runs: pd.DataFrame, *, colors: Mapping[str, str],
                       bound_fraction: float = 0.03) -> Figure:
    """Calibration factor k of every run in driving order, with the ±bound band.

    ``runs``: ``calibration_factor`` [1], ``strategy``, ``run_id``; sorted in driving order.
    """
    fig = subplots(1, 1)
    seq = np.arange(len(runs), dtype=float)
    k = runs["calibration_factor"].to_numpy(dtype=float)
    _by_strategy(fig, runs, seq, k, colors, fmt=".5f")
    fig["layout"].setdefault("shapes", []).append(
        {"type": "rect", "x0": 0, "x1": 1, "xref": "x domain", "y0": 1 - bound_fraction,
         "y1": 1 + bound_fraction, "yref": "y", "fillcolor": "#2ca02c", "opacity": 0.08,
         "line": {"width": 0}})
    for y in (1 - bound_fraction, 1 + bound_fraction):
        add_hline(fig, y, {"color": FLAG_COLOR, "dash": "dash"})
    add_hline(fig, 1.0, {"color": "#444", "dash": "dot"})
    update_axis(fig, "x", title="Run in driving order [1]")
    update_axis(fig, "y", title="Calibration factor k (5 m reflector gap) [1]")
    return _new(fig)


def alignment_figure(runs: pd.DataFrame, *, colors: Mapping[str, str]) -> Figure:
    """Rim clock alignment per run: sync-fit residual [ms] and drift [ppm] where present."""
    panels = [(c, lbl, scale) for c, lbl, scale in (
        ("rim_alignment_residual_s", axis_title("Sync-fit RMS residual", "ms"), 1e3),
        ("rim_clock_drift_ppm", axis_title("Rim clock drift", "ppm"), 1.0),
        ("rim_clock_offset_s", axis_title("Rim clock offset", "s"), 1.0),
    ) if c in runs.columns]
    fig = subplots(len(panels), 1, shared_xaxes=True, vertical_spacing=0.08)
    seq = np.arange(len(runs), dtype=float)
    for i, (col, label, scale) in enumerate(panels, start=1):
        _by_strategy(fig, runs, seq, runs[col].to_numpy(dtype=float) * scale, colors,
                     row=i, legend=i == 1)
        update_axis(fig, axis_ids(i, 1)[1], title=label)
    update_axis(fig, axis_ids(len(panels), 1)[0], title="Run in driving order [1]")
    return _new(fig, height=140 + 190 * len(panels))


def residuals_figure(residuals: pd.DataFrame, *, unit: str,
                     colors: Mapping[str, str]) -> Figure:
    """Residual against fitted value; outliers and influential runs ringed in red.

    ``residuals``: the :attr:`Comparison.residuals` table (``fitted, residual, strategy,
    run_id, outlier, influential, flag``).
    """
    fig = subplots(1, 1)
    fitted = residuals["fitted"].to_numpy(dtype=float)
    resid = residuals["residual"].to_numpy(dtype=float)
    _by_strategy(fig, residuals, fitted, resid, colors, fmt=".3f")
    flagged = _flagged(residuals)
    if flagged.any():
        add_trace(fig, {
            "type": "scatter", "x": fitted[flagged], "y": resid[flagged], "mode": "markers",
            "name": "flagged run",
            "marker": {"size": 14, "color": "rgba(0,0,0,0)", "line": {"color": FLAG_COLOR,
                                                                      "width": 2}},
            "customdata": [text(f) for f in residuals.loc[flagged, "flag"]],
            "hovertemplate": "%{customdata}<extra></extra>"})
    add_hline(fig, 0.0, {"color": "#444", "dash": "dot"})
    update_axis(fig, "x", title=axis_title("Fitted value", unit))
    update_axis(fig, "y", title=axis_title("Residual", unit))
    return _new(fig)


def qq_figure(residuals: pd.DataFrame) -> Figure:
    """Normal QQ plot of the studentised residuals (raw residuals / sd where absent)."""
    if "studentized_residual" in residuals and residuals["studentized_residual"].notna().any():
        r = residuals["studentized_residual"].to_numpy(dtype=float)
        label = "Studentised residual"
    else:
        raw = residuals["residual"].to_numpy(dtype=float)
        r = raw / np.nanstd(raw, ddof=1)
        label = "Standardised residual"
    ok = np.isfinite(r)
    order = np.argsort(r[ok])
    sample = r[ok][order]
    n = sample.size
    theo = sps.norm.ppf((np.arange(1, n + 1) - 0.5) / n) if n else np.array([])
    ids = np.asarray(_hover_ids(residuals), dtype=object)[ok][order]
    fig = figure({"type": "scatter", "x": theo, "y": sample, "mode": "markers", "name": "runs",
                  "marker": {"size": 7}, "customdata": ids,
                  "hovertemplate": "run %{customdata}: %{y:.2f}<extra></extra>"})
    if n:
        lim = float(max(np.abs(theo).max(), np.abs(sample).max()))
        add_trace(fig, {"type": "scatter", "x": [-lim, lim], "y": [-lim, lim], "mode": "lines",
                        "line": {"color": "#444", "dash": "dot"}, "name": "normal"})
    update_axis(fig, "x", title="Theoretical normal quantile [1]")
    update_axis(fig, "y", title=f"{label} [1]")
    return _new(fig)


def influence_figure(residuals: pd.DataFrame) -> Figure:
    """Cook's distance per run with the 4/n screening line; flagged runs in red."""
    d = residuals["cooks_distance"].to_numpy(dtype=float)
    n = len(d)
    flagged = _flagged(residuals)
    colors = [FLAG_COLOR if f else MUTED_COLOR for f in flagged]
    fig = figure({"type": "bar", "x": _hover_ids(residuals), "y": d, "marker": {"color": colors},
                  "hovertemplate": "run %{x}: %{y:.3f}<extra></extra>", "name": "runs"})
    if n:
        add_hline(fig, 4.0 / n, {"color": FLAG_COLOR, "dash": "dash"})
    update_axis(fig, "x", title="Run", type="category")
    update_axis(fig, "y", title="Cook's distance [1]")
    return _new(fig)


def _flagged(residuals: pd.DataFrame) -> np.ndarray:
    out = np.zeros(len(residuals), dtype=bool)
    for col in ("outlier", "influential"):
        if col in residuals:
            out |= residuals[col].fillna(False).astype(bool).to_numpy()
    return out
