"""Calibration of :func:`compare_strategies` by repeated synthetic campaigns.

A scenario fixes how synthetic campaigns are drawn
(:func:`brake_campaign.synthetic.stats_campaign.synthetic_campaign`); :func:`run_calibration` draws
many, compares the strategies in each and records, per campaign and contrast, the true effect, the
adjusted estimate with its interval and p-value, and the naive difference of means with its (Welch)
interval. :func:`summarise_calibration` turns that into coverage, rejection rate, bias and interval
width, each with its Monte Carlo error.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import statsmodels.api as sm

from brake_campaign.stats.compare import compare_strategies
from brake_campaign.synthetic.stats_campaign import synthetic_campaign

RECORD_COLUMNS: tuple[str, ...] = (
    "scenario", "rep", "strategy", "true_effect_m", "estimate", "ci_low", "ci_high", "p_value",
    "naive_estimate", "naive_ci_low", "naive_ci_high", "naive_p_value", "classical_ci_low",
    "classical_ci_high", "hc3_ci_low", "hc3_ci_high", "model", "covered", "naive_covered",
    "classical_covered", "hc3_covered",
)


@dataclass(frozen=True)
class Scenario:
    """A named set of keyword arguments of
    :func:`brake_campaign.synthetic.stats_campaign.synthetic_campaign`."""

    name: str
    description: str
    campaign: Mapping[str, Any] = field(default_factory=dict)


def _reference_intervals(comparison: Any, strategy: str) -> dict[str, float]:
    """The same contrast with classical and with HC3 OLS errors (df n - p), for comparison."""
    d = comparison.design
    X = d.X.to_numpy(dtype=float)
    j = list(d.X.columns).index(f"strategy[{strategy}]")
    out = {}
    for key, cov_type in (("classical", "nonrobust"), ("hc3", "HC3")):
        lo, hi = sm.OLS(d.y, X).fit(cov_type=cov_type, use_t=True).conf_int(0.05)[j]
        out[f"{key}_ci_low"], out[f"{key}_ci_high"] = float(lo), float(hi)
    return out


def run_calibration(
    scenario: Scenario, n_reps: int, seed: int = 0, *, classical: bool = False
) -> pd.DataFrame:
    """Compare strategies in ``n_reps`` synthetic campaigns of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    n_reps : int
        Campaigns to draw.
    seed : int
        Seed of the first campaign; campaign ``i`` uses ``seed + i``.
    classical : bool
        Also record the classical and the HC3 OLS intervals (single-day scenarios only).

    Returns
    -------
    DataFrame
        One row per campaign and contrast, columns :data:`RECORD_COLUMNS` [m].
    """
    rows = []
    for rep in range(n_reps):
        camp = synthetic_campaign(seed + rep, **scenario.campaign)
        comp = compare_strategies(camp.runs, baseline=camp.baseline)
        for r in comp.contrasts.itertuples():
            truth = camp.true_contrast_m(r.strategy)
            ref = _reference_intervals(comp, r.strategy) if classical else {
                k: np.nan for k in ("classical_ci_low", "classical_ci_high", "hc3_ci_low",
                                    "hc3_ci_high")}
            rows.append({
                "scenario": scenario.name, "rep": rep, "strategy": r.strategy,
                "true_effect_m": truth, "estimate": r.estimate, "ci_low": r.ci_low,
                "ci_high": r.ci_high, "p_value": r.p_value, "naive_estimate": r.naive_estimate,
                "naive_ci_low": r.naive_ci_low, "naive_ci_high": r.naive_ci_high,
                "naive_p_value": r.naive_p_value, **ref, "model": r.model,
                "covered": r.ci_low <= truth <= r.ci_high,
                "naive_covered": r.naive_ci_low <= truth <= r.naive_ci_high,
                "classical_covered": ref["classical_ci_low"] <= truth <= ref["classical_ci_high"],
                "hc3_covered": ref["hc3_ci_low"] <= truth <= ref["hc3_ci_high"],
            })
    return pd.DataFrame(rows, columns=list(RECORD_COLUMNS))


def _rate(x: pd.Series) -> tuple[float, float]:
    p = float(np.mean(x))
    return p, float(np.sqrt(max(p * (1 - p), 1e-12) / len(x)))


def summarise_calibration(records: pd.DataFrame) -> pd.DataFrame:
    """Coverage, rejection rate, bias and interval width per scenario and strategy.

    Columns: ``coverage``, ``naive_coverage`` (share of 95 % intervals holding the truth),
    ``rejection_rate``, ``naive_rejection_rate`` (share with p < 0.05), ``mean_error_m``,
    ``naive_mean_error_m`` (estimate minus truth [m]), ``mean_error_pct_of_effect``,
    ``median_width_m``, ``naive_median_width_m``, ``width_ratio`` (adjusted / naive), and
    ``*_se`` Monte Carlo standard errors.
    """
    rows = []
    for (scen, strat), g in records.groupby(["scenario", "strategy"], sort=False):
        cov, cov_se = _rate(g["covered"])
        ncov, ncov_se = _rate(g["naive_covered"])
        rej, rej_se = _rate(g["p_value"] < 0.05)
        nrej, nrej_se = _rate(g["naive_p_value"] < 0.05)
        err = g["estimate"] - g["true_effect_m"]
        nerr = g["naive_estimate"] - g["true_effect_m"]
        truth = float(g["true_effect_m"].iloc[0])
        width = g["ci_high"] - g["ci_low"]
        nwidth = g["naive_ci_high"] - g["naive_ci_low"]
        row = {
            "scenario": scen, "strategy": strat, "n_reps": len(g), "true_effect_m": truth,
            "model": g["model"].iloc[0],
            "coverage": cov, "coverage_se": cov_se,
            "naive_coverage": ncov, "naive_coverage_se": ncov_se,
            "rejection_rate": rej, "rejection_rate_se": rej_se,
            "naive_rejection_rate": nrej, "naive_rejection_rate_se": nrej_se,
            "mean_error_m": float(err.mean()), "mean_error_se": float(err.std() / np.sqrt(len(g))),
            "naive_mean_error_m": float(nerr.mean()),
            "naive_mean_error_se": float(nerr.std() / np.sqrt(len(g))),
            "mean_error_pct_of_effect": (100 * float(err.mean()) / abs(truth)) if truth else np.nan,
            "naive_mean_error_pct_of_effect":
                (100 * float(nerr.mean()) / abs(truth)) if truth else np.nan,
            "median_width_m": float(width.median()),
            "naive_median_width_m": float(nwidth.median()),
            "width_ratio": float((width / nwidth).median()),
        }
        if g["classical_ci_low"].notna().any():
            for key in ("classical", "hc3"):
                row[f"{key}_coverage"], row[f"{key}_coverage_se"] = _rate(g[f"{key}_covered"])
                row[f"{key}_median_width_m"] = float(
                    (g[f"{key}_ci_high"] - g[f"{key}_ci_low"]).median())
        rows.append(row)
    return pd.DataFrame(rows)


SCENARIOS: dict[str, Scenario] = {
    "confounded": Scenario(
        "confounded",
        "strategies driven in blocks while the disc heats up, and faster with wlc: "
        "true effects soft 0 (a null contrast), wlc -0.8 m against hard",
        {"order": "blocked", "confounding": 1.0,
         "effects_m": {"hard": 0.0, "soft": 0.0, "wlc": -0.8}},
    ),
    "null_confounded": Scenario(
        "null_confounded",
        "no strategy effect, same confounding as 'confounded'",
        {"order": "blocked", "confounding": 1.0,
         "effects_m": {"hard": 0.0, "soft": 0.0, "wlc": 0.0}},
    ),
    "scatter": Scenario(
        "scatter",
        "interleaved strategies, no confounding, initial speed scattering 3 km/h: the "
        "covariates explain much of the scatter",
        {"order": "interleaved", "confounding": 0.0, "speed_sd_kmh": 3.0},
    ),
    "heteroscedastic": Scenario(
        "heteroscedastic",
        "unbalanced (12/12/5 runs) with three times the scatter for wlc, no confounding",
        {"order": "random", "confounding": 0.0,
         "n_per_strategy": {"hard": 12, "soft": 12, "wlc": 5},
         "noise_sd_m": {"hard": 0.3, "soft": 0.3, "wlc": 0.9}},
    ),
    "multi_day": Scenario(
        "multi_day",
        "three test days with day effects (sd 0.6 m), strategies unevenly spread over the "
        "days, speed confounding",
        {"order": "interleaved", "n_days": 3, "day_sd_m": 0.6, "day_imbalance": 1.0,
         "n_per_strategy": 12, "confounding": 1.0, "disc_drift_degc_per_run": 0.0},
    ),
    "multi_day_null": Scenario(
        "multi_day_null",
        "as 'multi_day' with no strategy effect",
        {"order": "interleaved", "n_days": 3, "day_sd_m": 0.6, "day_imbalance": 1.0,
         "n_per_strategy": 12, "confounding": 1.0, "disc_drift_degc_per_run": 0.0,
         "effects_m": {"hard": 0.0, "soft": 0.0, "wlc": 0.0}},
    ),
}
