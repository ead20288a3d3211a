"""Calibration of ``brake_campaign.stats.compare_strategies`` by simulation, with figures.

Draws many run-level synthetic campaigns with a known truth
(:func:`brake_campaign.stats.synthetic_campaign`, scenarios in
:data:`brake_campaign.synthetic.stats_calibration.SCENARIOS`), compares the strategies in each, and
checks the criteria of the statistics issue:

1. the 95 % intervals of the adjusted contrast cover the true effect 93-97 % of the time
   (single day, confounded and not; several test days with the mixed model);
2. with no true effect, p < 0.05 in at most 6 % of the campaigns;
3. with confounding, the adjusted estimate is unbiased (mean error below 5 % of the effect)
   while the naive difference of means is visibly biased;
4. adjustment narrows the interval against the naive comparison when covariates explain
   scatter.

Beside the model's own intervals (OLS with HC2 errors and Satterthwaite df, or MixedLM) the
records hold the naive Welch difference and, for single-day scenarios, the classical and the
HC3 OLS intervals of the same contrast, so the figures show why the model is what it is.

Writes into ``--out`` (default ``out/calibrate_stats``): ``records.csv`` (one row per
campaign and contrast), ``summary.csv``, ``summary.md`` and ``calibration.html`` (plotly
figures). Prints the summary; exit status 1 when a criterion fails.

    python benchmarks/calibrate_stats.py [--reps 1000] [--bias-reps 3000] [--mixed-reps 600]
                                         [--jobs 2] [--out out/calibrate_stats]
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from brake_campaign.core.atomic import atomic_write_text
from brake_campaign.synthetic.stats_calibration import (
    SCENARIOS,
    run_calibration,
    summarise_calibration,
)

SINGLE_DAY = ("confounded", "null_confounded", "scatter", "heteroscedastic")
MULTI_DAY = ("multi_day", "multi_day_null")
COVERAGE_BAND = (0.93, 0.97)
MAX_FALSE_POSITIVE = 0.06
MAX_BIAS_SHARE = 0.05
CHUNK = 250


def _chunk(args: tuple[str, int, int, bool]) -> pd.DataFrame:
    name, seed, n, classical = args
    records = run_calibration(SCENARIOS[name], n, seed=seed, classical=classical)
    records["rep"] += seed
    return records


def simulate(reps: dict[str, int], jobs: int) -> pd.DataFrame:
    """Records of every scenario, seeds ``10_000 * k + i`` for scenario k, campaign i."""
    tasks = []
    for k, (name, n) in enumerate(reps.items()):
        classical = name in SINGLE_DAY
        for start in range(0, n, CHUNK):
            tasks.append((name, 10_000 * (k + 1) + start, min(CHUNK, n - start), classical))
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            parts = list(pool.map(_chunk, tasks))
    else:
        parts = [_chunk(t) for t in tasks]
    return pd.concat(parts, ignore_index=True)


def criteria(summary: pd.DataFrame) -> pd.DataFrame:
    """Each criterion of the issue with the measured value and whether it holds."""
    s = summary.set_index(["scenario", "strategy"])
    rows = []

    def add(criterion, scen, strat, value, se, ok, target):
        rows.append({"criterion": criterion, "scenario": scen, "strategy": strat,
                     "value": value, "mc_se": se, "target": target, "holds": bool(ok)})

    lo, hi = COVERAGE_BAND
    for scen in ("confounded", "scatter", "multi_day"):
        for strat in ("soft", "wlc"):
            r = s.loc[(scen, strat)]
            add("coverage of the adjusted 95 % interval", scen, strat, r["coverage"],
                r["coverage_se"], lo <= r["coverage"] <= hi, f"{lo:.2f}-{hi:.2f}")
    nulls = [("null_confounded", "soft"), ("null_confounded", "wlc"), ("confounded", "soft"),
             ("multi_day_null", "soft"), ("multi_day_null", "wlc")]
    for scen, strat in nulls:
        r = s.loc[(scen, strat)]
        add("false positive rate (p < 0.05, no true effect)", scen, strat,
            r["rejection_rate"], r["rejection_rate_se"],
            r["rejection_rate"] <= MAX_FALSE_POSITIVE, f"<= {MAX_FALSE_POSITIVE:.2f}")
    r = s.loc[("confounded", "wlc")]
    limit = MAX_BIAS_SHARE * abs(r["true_effect_m"])
    add("adjusted mean error [m]", "confounded", "wlc", r["mean_error_m"], r["mean_error_se"],
        abs(r["mean_error_m"]) < limit, f"|.| < {limit:.3f} (5 % of the effect)")
    add("naive mean error [m] (shown, expected biased)", "confounded", "wlc",
        r["naive_mean_error_m"], r["naive_mean_error_se"],
        abs(r["naive_mean_error_m"]) > 4 * limit, f"|.| > {4 * limit:.3f} (visibly biased)")
    for strat in ("soft", "wlc"):
        r = s.loc[("scatter", strat)]
        add("median width adjusted / naive", "scatter", strat, r["width_ratio"], np.nan,
            r["width_ratio"] < 1.0, "< 1")
    return pd.DataFrame(rows)


def _coverage_figure(summary: pd.DataFrame) -> go.Figure:
    fig = go.Figure()
    labels = [f"{r.scenario}<br>{r.strategy}" for r in summary.itertuples()]
    methods = [("coverage", "model (HC2 + Satterthwaite df / MixedLM)", "#1f77b4"),
               ("hc3_coverage", "OLS HC3 (df n - p)", "#ff7f0e"),
               ("classical_coverage", "OLS classical errors", "#7f7f7f"),
               ("naive_coverage", "naive difference of means (Welch)", "#d62728")]
    for k, (col, name, color) in enumerate(methods):
        if col not in summary:
            continue
        se = summary[col.replace("coverage", "coverage_se")] if col != "coverage" else \
            summary["coverage_se"]
        fig.add_trace(go.Scatter(
            x=labels, y=summary[col], error_y={"type": "data", "array": 1.96 * se},
            mode="markers", name=name, marker={"color": color, "size": 9},
            offsetgroup=str(k)))
    fig.add_hrect(y0=COVERAGE_BAND[0], y1=COVERAGE_BAND[1], fillcolor="green", opacity=0.12,
                  line_width=0)
    fig.add_hline(y=0.95, line_dash="dot")
    fig.update_layout(title="Coverage of the 95 % interval of each contrast (error bars: "
                            "Monte Carlo 95 %; band: 93-97 %)",
                      yaxis_title="share of campaigns whose interval holds the true effect",
                      scattermode="group", height=520)
    return fig


def _rejection_figure(summary: pd.DataFrame) -> go.Figure:
    nulls = summary[summary["true_effect_m"] == 0.0]
    labels = [f"{r.scenario}<br>{r.strategy}" for r in nulls.itertuples()]
    fig = go.Figure([
        go.Bar(x=labels, y=nulls["rejection_rate"], name="adjusted (model)",
               error_y={"type": "data", "array": 1.96 * nulls["rejection_rate_se"]}),
        go.Bar(x=labels, y=nulls["naive_rejection_rate"], name="naive difference of means",
               error_y={"type": "data", "array": 1.96 * nulls["naive_rejection_rate_se"]}),
    ])
    fig.add_hline(y=MAX_FALSE_POSITIVE, line_dash="dash", annotation_text="6 %")
    fig.add_hline(y=0.05, line_dash="dot")
    fig.update_layout(title="False positive rate: p < 0.05 when the strategy has no effect",
                      yaxis_title="share of campaigns", barmode="group", height=480)
    return fig


def _bias_figure(records: pd.DataFrame) -> go.Figure:
    conf = records[records["scenario"] == "confounded"]
    strategies = list(dict.fromkeys(conf["strategy"]))
    truth = conf.groupby("strategy")["true_effect_m"].first()
    fig = make_subplots(rows=1, cols=len(strategies),
                        subplot_titles=[f"{s} (true effect {truth[s]:+.2f} m)"
                                        for s in strategies])
    for j, s in enumerate(strategies, start=1):
        g = conf[conf["strategy"] == s]
        for col, name, color in (("estimate", "adjusted", "#1f77b4"),
                                 ("naive_estimate", "naive", "#d62728")):
            err = g[col] - g["true_effect_m"]
            fig.add_trace(go.Histogram(x=err, name=f"{name} (mean {err.mean():+.3f} m)",
                                       opacity=0.6, marker_color=color, nbinsx=60,
                                       legendgroup=f"{s}{name}"), row=1, col=j)
            fig.add_vline(x=float(err.mean()), line_color=color, row=1, col=j)
        fig.add_vline(x=0.0, line_dash="dot", row=1, col=j)
    fig.update_layout(barmode="overlay", height=460,
                      title="Confounded campaigns (blocks + disc drift + faster wlc runs): "
                            "estimate minus truth [m]")
    fig.update_xaxes(title_text="error [m]")
    return fig


def _width_figure(records: pd.DataFrame) -> go.Figure:
    fig = go.Figure()
    for scen in records["scenario"].unique():
        g = records[records["scenario"] == scen]
        fig.add_trace(go.Box(y=g["ci_high"] - g["ci_low"], name=f"{scen}: adjusted",
                             marker_color="#1f77b4", boxpoints=False))
        fig.add_trace(go.Box(y=g["naive_ci_high"] - g["naive_ci_low"], name=f"{scen}: naive",
                             marker_color="#d62728", boxpoints=False))
    fig.update_layout(title="Width of the 95 % interval [m]: adjustment narrows it where the "
                            "covariates explain scatter ('scatter'), and widens it where it must "
                            "undo strong confounding ('confounded')",
                      showlegend=False, height=520, yaxis_title="interval width [m]")
    return fig


def write_figures(records: pd.DataFrame, summary: pd.DataFrame, path: Path) -> None:
    figs = [_coverage_figure(summary), _rejection_figure(summary), _bias_figure(records),
            _width_figure(records)]
    parts = ["<html><head><meta charset='utf-8'><title>Calibration of compare_strategies"
             "</title></head><body><h1>Calibration of compare_strategies</h1>"]
    for k, fig in enumerate(figs):
        parts.append(fig.to_html(full_html=False, include_plotlyjs=(k == 0)))
    parts.append("</body></html>")
    atomic_write_text(path, "\n".join(parts))


def _markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in df.itertuples(index=False):
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reps", type=int, default=1000, help="campaigns per single-day scenario")
    parser.add_argument("--bias-reps", type=int, default=3000,
                        help="campaigns of the confounded scenario (bias needs more)")
    parser.add_argument("--mixed-reps", type=int, default=600, help="campaigns per multi-day "
                                                                     "scenario")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--out", type=Path, default=Path("out/calibrate_stats"))
    args = parser.parse_args(argv)
    reps = {name: args.reps for name in SINGLE_DAY}
    reps["confounded"] = args.bias_reps
    reps.update({name: args.mixed_reps for name in MULTI_DAY})
    t0 = time.perf_counter()
    records = simulate(reps, args.jobs)
    elapsed = time.perf_counter() - t0
    summary = summarise_calibration(records)
    crit = criteria(summary)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "records.csv", records.to_csv(index=False))
    atomic_write_text(args.out / "summary.csv", summary.to_csv(index=False))
    shown = ["scenario", "strategy", "n_reps", "true_effect_m", "coverage", "hc3_coverage",
             "classical_coverage", "naive_coverage", "rejection_rate", "naive_rejection_rate",
             "mean_error_m", "mean_error_se", "naive_mean_error_m", "median_width_m",
             "naive_median_width_m", "width_ratio"]
    table = summary[[c for c in shown if c in summary]]
    text = "\n".join([
        "# Calibration of compare_strategies",
        "",
        f"{len(records)} contrasts from {sum(reps.values())} synthetic campaigns in "
        f"{elapsed:.0f} s ({args.jobs} process(es)).",
        "",
        "## Scenarios",
        "",
        *[f"- **{n}** ({reps[n]} campaigns): {SCENARIOS[n].description}" for n in reps],
        "",
        "## Criteria",
        "",
        _markdown(crit),
        "",
        "## Summary per scenario and contrast",
        "",
        _markdown(table),
        "",
    ])
    atomic_write_text(args.out / "summary.md", text)
    write_figures(records, summary, args.out / "calibration.html")
    pd.set_option("display.width", 200)
    print(text)
    print(f"written: {args.out}/summary.md, summary.csv, records.csv, calibration.html")
    return 0 if crit["holds"].all() else 1


if __name__ == "__main__":
    sys.exit(main())
