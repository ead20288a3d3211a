"""Report figures: every axis with a unit, input strings escaped, the numbers that are shown.

The figures are plain dicts (plotly's JSON schema); :func:`_valid` reads each through
``plotly.graph_objects.Figure``, which rejects any property plotly does not know, and checks that
the page carries exactly what plotly itself would write of it.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import plotly.graph_objects as go
import pytest
from plotly.io.json import to_json_plotly
from plotly.subplots import make_subplots

from brake_campaign.report import figures as F
from brake_campaign.report import figures_levers as FL
from brake_campaign.report import figures_qc as FQ
from brake_campaign.report.payload import figure_json
from brake_campaign.report.sequential import progress_figure
from brake_campaign.report.speed_distance import speed_curve, speed_distance_figure

UNIT_RE = re.compile(r"\[[^\]]+\]$")
HOSTILE = "<b>soft</b><script>alert(1)</script>"


def _valid(fig: F.Figure) -> go.Figure:
    """The figure validated by plotly; the page's JSON of it is plotly's own."""
    assert isinstance(fig, dict) and set(fig) == {"data", "layout"}
    assert all(isinstance(t, dict) and "type" in t for t in fig["data"])
    checked = go.Figure(fig)
    assert json.loads(to_json_plotly(figure_json(fig))) == json.loads(to_json_plotly(
        checked.to_dict()))
    return checked


def _axis_titles(fig: go.Figure) -> list[str]:
    layout = fig.to_plotly_json()["layout"]
    return [ax["title"]["text"] for name, ax in layout.items()
            if re.match(r"[xy]axis\d*$", name) and "title" in ax]


def _assert_units(fig: go.Figure) -> None:
    titles = _axis_titles(fig)
    assert titles, "figure has no axis titles"
    for t in titles:
        if t in ("Damper strategy", "Strategy", "Nuisance parameter", "Parameter", "Run"):
            continue  # categorical axes
        assert UNIT_RE.search(t), f"axis title without a unit: {t!r}"


@pytest.fixture()
def runs() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    n = 18
    strategy = np.array(["hard", "soft", HOSTILE] * 6)
    disc = rng.normal(80, 6, n)
    return pd.DataFrame({
        "run_id": [f"r{i:03d}" for i in range(n)], "strategy": strategy,
        "test_day": ["d1"] * 9 + ["d2"] * 9, "disc_temp_start_degc": disc,
        "braking_distance_corrected_m": 38 + 0.02 * (disc - 80) + rng.normal(0, 0.2, n),
        "calibration_factor": 1 + rng.normal(0, 0.01, n),
        "rim_alignment_residual_s": np.abs(rng.normal(5e-5, 1e-5, n)),
        "rim_clock_drift_ppm": rng.normal(20, 2, n),
    })


Q = F.Quantity("braking_distance_corrected_m", "Corrected braking distance", "m")
DISC = F.Quantity("disc_temp_start_degc", "Disc temperature", "degC")


def test_axis_title_carries_the_unit():
    assert F.axis_title("Braking distance", "m") == "Braking distance [m]"
    assert F.axis_title("Slip", "") == "Slip [1]"


def test_distribution_figure_escapes_strategy_names(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    fig = _valid(F.distribution_figure(runs, Q, strategies=list(colors), colors=colors))
    _assert_units(fig)
    names = [t.name for t in fig.data]
    assert "&lt;b&gt;soft&lt;/b&gt;&lt;script&gt;alert(1)&lt;/script&gt;" in names
    assert all("<script>" not in str(n) for n in names)
    assert sum(len(t.y) for t in fig.data) == len(runs)


def test_forest_figure_intervals_match_the_contrasts():
    contrasts = pd.DataFrame({
        "strategy": ["soft", "wlc"], "estimate": [0.4, -0.9], "ci_low": [0.1, -1.3],
        "ci_high": [0.7, -0.5], "estimate_pct": [1.0, -2.3], "ci_low_pct": [0.2, -3.4],
        "ci_high_pct": [1.8, -1.2], "naive_estimate": [0.6, -0.7],
        "naive_ci_low": [0.0, -1.4], "naive_ci_high": [1.2, 0.0],
    })
    fig = _valid(F.forest_figure(contrasts, Q, baseline="hard"))
    _assert_units(fig)
    adjusted = [t for t in fig.data if t.name == "adjusted (95 % CI)"]
    assert len(adjusted) == 2  # in m and in %
    m = adjusted[0]
    np.testing.assert_allclose(np.asarray(m.x) + np.asarray(m.error_x.array), [0.7, -0.5])
    np.testing.assert_allclose(np.asarray(m.x) - np.asarray(m.error_x.arrayminus), [0.1, -1.3])
    assert any("[%]" in t for t in _axis_titles(fig))


def test_covariate_figure_draws_the_model_slope(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    fig = _valid(F.covariate_figure(runs, Q, [DISC], colors=colors,
                                    slopes={"disc_temp_start_degc": 0.5}))
    _assert_units(fig)
    line = next(t for t in fig.data if t.mode == "lines")
    assert line.name == "model slope (adjusted)"
    dx = line.x[1] - line.x[0]
    assert (line.y[1] - line.y[0]) / dx == pytest.approx(0.5)
    fig2 = _valid(F.covariate_figure(runs, Q, [DISC], colors=colors))
    assert next(t for t in fig2.data if t.mode == "lines").name == "least-squares line"


def test_drift_balance_variance_figures_have_units(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    _assert_units(_valid(F.drift_figure(runs, [Q, DISC], colors=colors)))
    bal = pd.DataFrame({"parameter": ["Disc temperature"] * 2, "strategy": ["soft", "wlc"],
                        "smd": [0.3, -0.1]})
    _assert_units(_valid(F.balance_figure(bal, colors=colors)))
    _assert_units(_valid(F.variance_figure(pd.DataFrame({"parameter": ["a", "b"],
                                                         "share_pct": [60.0, 40.0]}))))


def test_qc_figures_scale_and_mark(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    cal = _valid(FQ.calibration_figure(runs, colors=colors, bound_fraction=0.03))
    _assert_units(cal)
    hlines = [s.y0 for s in cal.layout.shapes if s.type == "line"]
    assert pytest.approx(0.97) in hlines and pytest.approx(1.03) in hlines
    align = _valid(FQ.alignment_figure(runs, colors=colors))
    _assert_units(align)
    shown = np.concatenate([np.asarray(t.y) for t in align.data if t.yaxis == "y"])
    assert np.sort(shown) == pytest.approx(np.sort(runs["rim_alignment_residual_s"] * 1e3))


def test_diagnostic_figures_flag_runs(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    res = runs[["run_id", "strategy"]].assign(
        fitted=38.0, residual=np.linspace(-1, 1, len(runs)),
        studentized_residual=np.linspace(-2, 2, len(runs)),
        cooks_distance=np.linspace(0, 0.5, len(runs)),
        outlier=False, influential=np.linspace(0, 0.5, len(runs)) > 4 / len(runs),
        flag="")
    fig = _valid(FQ.residuals_figure(res, unit="m", colors=colors))
    _assert_units(fig)
    ringed = next(t for t in fig.data if t.name == "flagged run")
    assert len(ringed.x) == int(res["influential"].sum())
    qq = _valid(FQ.qq_figure(res))
    _assert_units(qq)
    assert np.all(np.diff(qq.data[0].x) > 0)
    infl = _valid(FQ.influence_figure(res))
    _assert_units(infl)
    assert infl.layout.shapes[0].y0 == pytest.approx(4 / len(res))


@pytest.mark.parametrize(("rows", "cols", "options"), [
    (1, 1, {}), (1, 2, {"shared_yaxes": True, "horizontal_spacing": 0.06}),
    (2, 3, {"shared_yaxes": True, "vertical_spacing": 0.16, "horizontal_spacing": 0.05}),
    (3, 3, {"horizontal_spacing": 0.08, "vertical_spacing": 0.28 / 3}),
    (4, 1, {"shared_xaxes": True, "vertical_spacing": 0.12 / 4 + 0.04}),
    (3, 2, {"shared_xaxes": True, "shared_yaxes": True}),
    (9, 1, {"vertical_spacing": 0.02, "row_heights": [1.3, 1, 1, 1, 1, 1, 1, 1, 2.2]}),
    (7, 1, {"vertical_spacing": 0.16}),  # domains a rounding error outside [0, 1]
])
@pytest.mark.parametrize("titles", [(), ("a", "", "c <b>", "d")])
def test_subplots_lay_out_the_grid_as_plotly_does(rows, cols, options, titles):
    fig = F.subplots(rows, cols, titles=list(titles), **options)
    ref = make_subplots(rows=rows, cols=cols, subplot_titles=list(titles) or None,
                        **options).to_plotly_json()
    ref["layout"].pop("template")
    assert json.loads(to_json_plotly(fig)) == json.loads(to_json_plotly(
        {"data": [], "layout": ref["layout"]}))
    last = "" if rows * cols == 1 else str(rows * cols)
    assert F.axis_ids(rows, cols, cols) == (f"x{last}", f"y{last}")
    assert f"xaxis{last}" in fig["layout"] and f"xaxis{rows * cols + 1}" not in fig["layout"]


def test_day_lines_cross_every_drift_panel(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    fig = _valid(F.drift_figure(runs, [Q, DISC], colors=colors))
    lines = [(s.x0, s.xref, s.yref) for s in fig.layout.shapes]
    assert lines == [(8.5, "x", "y domain"), (8.5, "x2", "y2 domain")]  # between d1 and d2


def test_lever_speed_and_sequential_figures_are_valid_plotly(runs):
    colors = F.strategy_colors(["hard", "soft", HOSTILE])
    q = [Q, DISC]
    strip = _valid(FL.strip_grid_figure(runs, q, strategies=list(colors), colors=colors))
    assert [a.text for a in strip.layout.annotations] == [Q.label, DISC.label]
    wheel = _valid(FL.wheel_metric_figure(
        runs, [("disc_temp_{w}", "Disc", "degC")], wheels=["fl", "fr"],
        strategies=list(colors), colors=colors))
    assert all(np.isnan(t.y).all() for t in wheel.data)  # no such column: gaps, not zeros
    con = pd.DataFrame({"response": ["a", "a"], "strategy": ["soft", "wlc"],
                        "estimate_pct": [1.0, 2.0], "ci_low_pct": [0.0, 1.0],
                        "ci_high_pct": [2.0, 3.0]})
    forest = _valid(FL.lever_forest_figure(con, labels={"a": "A"}, colors=colors,
                                           baseline="hard"))
    assert forest.data[0].marker.color == colors["soft"]
    t = np.linspace(0.0, 5.0, 501)
    curves = [speed_curve(f"r{i}", s, t, np.clip(20.0 - 5.0 * t, 0.0, None), 0.5)
              for i, s in enumerate(["hard", "soft"])]
    sd = _valid(speed_distance_figure([c for c in curves if c is not None], colors=colors))
    assert sd.layout.xaxis.title.text == "Distance from the trigger [m]"
    looks = pd.DataFrame({"runs": [10, 20], "z": [0.5, 1.5], "efficacy_z": [3.0, 2.5],
                          "futility_z": [0.1, 0.5], "decision": ["continue", "continue"]})
    seq = _valid(progress_figure(looks, strategy="soft", baseline="hard"))
    assert list(seq.data[-1].y) == [0.5, 1.5]
