"""Design checks of a campaign: balance, drift over the run order, order confounding, advice.

Table 2.1 asks that the controllable parameters be held constant and the others be treated
statistically; the treatment works best when the design does not fight it. This module says
how far the campaign as run is from that:

- **Balance**: standardised mean difference (SMD) of every nuisance parameter between each
  strategy and the baseline, ``(mean_s - mean_b) / sqrt((sd_s^2 + sd_b^2) / 2)`` (per level,
  on the level's share, for categorical ones). With few runs, chance alone gives sizeable
  SMDs, so each is set against the limit that random allocation would stay inside 95 % of
  the time, ``1.96 sqrt(1/n_s + 1/n_b)``.
- **Drift**: OLS slope over the run order (within each day) of the disc and tyre
  temperatures and the response (the response's slope is taken within strategy).
- **Order confounding**: the share of the run-order variance that the strategy explains
  (eta^2, within days) and a Kruskal-Wallis test of the run order across strategies. Blocks
  of one strategy after another turn any drift into an apparent strategy effect.
- **Held-constant windows**: runs outside the campaign's ``[held_constant]`` windows.
- **Advice**: sentences a test engineer can act on (interleave, re-run the baseline, hold a
  parameter tighter, add runs).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as sps
from statsmodels.regression.linear_model import OLS

from brake_campaign.stats._runs import (
    DEFAULT_RESPONSES,
    choose_baseline,
    column_label,
    column_unit,
    select_runs,
)
from brake_campaign.stats.covariates import candidate_covariates, covariate_kind

DRIFT_COLUMNS: tuple[str, ...] = ("disc_temp_start_degc", "tire_temp_degc")
SMD_NOTABLE = 0.5
_DRIFT_TABLE_COLUMNS = ("column", "label", "unit", "n", "slope_per_run", "se", "ci_low",
                        "ci_high", "p_value", "change_over_day", "within", "flagged")


@dataclass(frozen=True)
class DesignCheck:
    """Outcome of :func:`check_design`.

    Attributes
    ----------
    balance : DataFrame
        ``parameter, label, unit, kind, level, strategy, baseline, n, n_baseline, mean,
        baseline_mean, smd, chance_limit, constant, flagged`` (``mean`` is a share for a
        level; ``flagged`` where ``|smd|`` exceeds both the chance limit and 0.5).
    drift : DataFrame
        ``column, label, unit, n, slope_per_run, se, ci_low, ci_high, p_value,
        change_over_day, within, flagged``.
    order : DataFrame
        Per strategy: ``n, mean_position, first_position, last_position`` (position = run
        order divided by the day's last run order, 0 first, 1 last).
    order_confounding : dict
        ``eta2``, ``p_value`` (Kruskal-Wallis), ``confounded``.
    held_constant : DataFrame
        ``parameter, window, n_outside, run_ids``.
    advice : list of str
    """

    balance: pd.DataFrame
    drift: pd.DataFrame
    order: pd.DataFrame
    order_confounding: dict[str, float | bool]
    held_constant: pd.DataFrame
    advice: list[str]


def _smd(a: np.ndarray, b: np.ndarray) -> float:
    pooled = np.sqrt((np.var(a, ddof=1) + np.var(b, ddof=1)) / 2) if min(len(a), len(b)) > 1 \
        else np.nan
    diff = float(np.mean(a) - np.mean(b))
    tiny = 1e-9 * max(1.0, float(np.max(np.abs(np.r_[a, b]))))
    if abs(diff) <= tiny:
        return 0.0
    if np.isnan(pooled) or pooled <= tiny:
        return float(np.sign(diff) * np.inf)
    return diff / float(pooled)


def balance_table(
    runs: pd.DataFrame, baseline: str, parameters: Sequence[str]
) -> pd.DataFrame:
    """SMD of each parameter between each strategy and ``baseline`` (module docstring)."""
    strategy = runs["strategy"].to_numpy()
    others = sorted(s for s in set(strategy) if s != baseline)
    rows = []
    for col in parameters:
        kind = covariate_kind(runs, col)
        if kind == "numeric":
            x = pd.to_numeric(runs[col], errors="coerce").to_numpy(dtype=float)
            series = [("", x)]
        else:
            text = runs[col].astype("string").str.strip()
            levels = sorted(text.dropna().unique())
            series = [(lev, (text == lev).fillna(False).to_numpy(dtype=float)) for lev in levels]
            series = series[1:] if len(series) == 2 else series
        for level, x in series:
            ok = np.isfinite(x)
            constant = bool(np.ptp(x[ok]) == 0) if ok.any() else True
            xb = x[ok & (strategy == baseline)]
            for s in others:
                xs = x[ok & (strategy == s)]
                if len(xs) == 0 or len(xb) == 0:
                    continue
                limit = 1.96 * np.sqrt(1 / len(xs) + 1 / len(xb))
                smd = _smd(xs, xb)
                rows.append({
                    "parameter": col, "label": column_label(col), "unit": column_unit(col),
                    "kind": kind, "level": level, "strategy": s, "baseline": baseline,
                    "n": len(xs), "n_baseline": len(xb), "mean": float(np.mean(xs)),
                    "baseline_mean": float(np.mean(xb)), "smd": smd, "chance_limit": limit,
                    "constant": constant, "flagged": bool(abs(smd) > max(limit, SMD_NOTABLE)),
                })
    return pd.DataFrame(rows, columns=[
        "parameter", "label", "unit", "kind", "level", "strategy", "baseline", "n",
        "n_baseline", "mean", "baseline_mean", "smd", "chance_limit", "constant", "flagged"])


def _days(runs: pd.DataFrame) -> np.ndarray:
    if "test_day" in runs.columns:
        return runs["test_day"].astype("string").fillna("unknown").to_numpy(dtype=str)
    return np.full(len(runs), "", dtype=object).astype(str)


def _position(runs: pd.DataFrame) -> np.ndarray:
    """Run order scaled to [0, 1] within each day."""
    order = runs["run_order"].to_numpy(dtype=float)
    days = _days(runs)
    pos = np.zeros(len(runs))
    for d in set(days):
        idx = days == d
        lo, hi = np.min(order[idx]), np.max(order[idx])
        pos[idx] = (order[idx] - lo) / (hi - lo) if hi > lo else 0.5
    return pos


def drift_table(runs: pd.DataFrame, columns: Sequence[str], response: str) -> pd.DataFrame:
    """Slope of each column over the run order, within days (and strategy, for the response)."""
    rows = []
    order = runs["run_order"].to_numpy(dtype=float)
    days = _days(runs)
    for col in [*columns, response]:
        if col not in runs.columns:
            continue
        y = pd.to_numeric(runs[col], errors="coerce").to_numpy(dtype=float)
        ok = np.isfinite(y) & np.isfinite(order)
        parts = [order[ok]]
        frames = [pd.get_dummies(days[ok], drop_first=True, dtype=float)]
        within = "test day" if len(set(days[ok])) > 1 else ""
        if col == response:
            frames.append(pd.get_dummies(runs["strategy"].to_numpy()[ok], drop_first=True,
                                         dtype=float))
            within = ", ".join(w for w in (within, "strategy") if w)
        X = np.column_stack([np.ones(ok.sum()), *parts, *[f.to_numpy() for f in frames]])
        if ok.sum() <= X.shape[1] or np.ptp(order[ok]) == 0:
            continue
        res = OLS(y[ok], X).fit()
        slope, se = float(res.params[1]), float(res.bse[1])
        lo, hi = res.conf_int(0.05)[1]
        span = np.mean([np.ptp(order[ok][days[ok] == d]) for d in set(days[ok])])
        rows.append({
            "column": col, "label": column_label(col), "unit": column_unit(col),
            "n": int(ok.sum()), "slope_per_run": slope, "se": se, "ci_low": float(lo),
            "ci_high": float(hi), "p_value": float(res.pvalues[1]),
            "change_over_day": slope * float(span), "within": within or "campaign",
            "flagged": bool(res.pvalues[1] < 0.05),
        })
    return pd.DataFrame(rows, columns=list(_DRIFT_TABLE_COLUMNS))


def order_confounding(runs: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, float | bool]]:
    """Per-strategy position in the day and whether the strategy predicts the run order."""
    pos = _position(runs)
    strategy = runs["strategy"].to_numpy()
    levels = sorted(set(strategy))
    table = pd.DataFrame([{
        "strategy": s, "n": int((strategy == s).sum()),
        "mean_position": float(pos[strategy == s].mean()),
        "first_position": float(pos[strategy == s].min()),
        "last_position": float(pos[strategy == s].max()),
    } for s in levels])
    total = float(np.sum((pos - pos.mean()) ** 2))
    between = sum((strategy == s).sum() * (pos[strategy == s].mean() - pos.mean()) ** 2
                  for s in levels)
    eta2 = float(between / total) if total > 0 else 0.0
    groups = [pos[strategy == s] for s in levels]
    p = float(sps.kruskal(*groups).pvalue) if len(levels) > 1 and np.ptp(pos) > 0 else 1.0
    return table, {"eta2": eta2, "p_value": p, "confounded": bool(p < 0.05 or eta2 > 0.25)}


def held_constant_table(
    runs: pd.DataFrame, held_constant: Mapping[str, Sequence[float] | Sequence[str]]
) -> pd.DataFrame:
    """Runs outside each ``[held_constant]`` window of campaign.toml."""
    rows = []
    ids = runs["run_id"].astype(str).to_numpy()
    for col, window in held_constant.items():
        if col not in runs.columns:
            continue
        values = runs[col]
        bounds: list = list(window)
        numeric = len(bounds) == 2 and all(isinstance(w, int | float) for w in bounds) \
            and covariate_kind(runs, col) == "numeric"
        if numeric:
            lo, hi = float(bounds[0]), float(bounds[1])
            x = pd.to_numeric(values, errors="coerce").to_numpy(dtype=float)
            outside = np.isfinite(x) & ((x < lo) | (x > hi))
            shown = f"[{lo:g}, {hi:g}] {column_unit(col)}"
        else:
            allowed = {str(w) for w in bounds}
            text = values.astype("string").str.strip()
            outside = (~text.isin(allowed)).fillna(False).to_numpy(dtype=bool) & text.notna()\
                .to_numpy(dtype=bool)
            shown = ", ".join(sorted(allowed))
        rows.append({"parameter": col, "window": shown, "n_outside": int(outside.sum()),
                     "run_ids": ", ".join(ids[outside])})
    return pd.DataFrame(rows, columns=["parameter", "window", "n_outside", "run_ids"])


def _advice(balance: pd.DataFrame, drift: pd.DataFrame, order: pd.DataFrame,
            conf: dict[str, float | bool], held: pd.DataFrame, baseline: str,
            response: str) -> list[str]:
    advice = []
    drifting = drift[drift["flagged"].astype(bool)]
    if conf["confounded"]:
        if len(drifting):
            what = "; ".join(f"{r.label} {r.slope_per_run:+.3g} {r.unit} per run"
                             for r in drifting.itertuples())
            advice.append(
                f"The strategies were run in blocks (run order explained by the strategy: "
                f"eta^2 = {conf['eta2']:.2f}) while {what}: the order confounds the comparison. "
                "Interleave the strategies (e.g. hard, soft, wlc, soft, wlc, hard, ...) and "
                f"re-run the baseline {baseline} at the end of the day."
            )
        else:
            advice.append(
                f"The strategies were run in blocks (eta^2 = {conf['eta2']:.2f}); no drift was "
                "found in what was measured, but blocks turn any unmeasured drift (track, "
                "tyre wear) into an apparent strategy effect: interleave them next time."
            )
    else:
        for r in drifting.itertuples():
            if r.column == response:
                continue
            advice.append(
                f"{r.label} drifts by {r.slope_per_run:+.3g} {r.unit} per run "
                f"({r.change_over_day:+.3g} {r.unit} over a day): measured and adjusted for, "
                "but hold it tighter (cooling laps, fixed waiting time)."
            )
    resp = drifting[drifting["column"] == response]
    for r in resp.itertuples():
        advice.append(
            f"The {r.label.lower()} drifts by {r.slope_per_run:+.3g} {r.unit} per run within "
            "a strategy: something changes over the day that no covariate holds; re-run the "
            f"baseline {baseline} at the end of the day to measure it."
        )
    base = order[order["strategy"] == baseline]
    if len(base) and float(base["last_position"].iloc[0]) < 0.5 and len(order) > 1:
        advice.append(
            f"The baseline {baseline} was run only in the first half of the day: re-run it "
            "at the end so that a change of the track or the car shows up."
        )
    flagged = balance[balance["flagged"].astype(bool)]
    for _, g in flagged.groupby("parameter", sort=False):
        worst = g.loc[g["smd"].abs().idxmax()]
        advice.append(
            f"{worst['label']} differs between strategies beyond chance (SMD {worst['smd']:+.2f}"
            f" for {worst['strategy']} against {baseline}): the comparison rests on the "
            "covariate adjustment; hold it tighter or interleave."
        )
    for r in held[held["n_outside"] > 0].itertuples():
        advice.append(
            f"{r.n_outside} run(s) outside the held-constant window of {r.parameter} "
            f"({r.window}): {r.run_ids}; check them or widen the window knowingly."
        )
    small = order[order["n"] < 5]
    for r in small.itertuples():
        advice.append(
            f"Only {r.n} compared run(s) of {r.strategy}: see the planning table for the "
            "runs needed to detect the difference that matters."
        )
    if not advice:
        advice.append("No design problem found: strategies interleaved, no drift, balanced.")
    return advice


def check_design(
    runs: pd.DataFrame,
    *,
    response: str = DEFAULT_RESPONSES[0],
    baseline: str | None = None,
    parameters: str | Sequence[str] = "auto",
    drift_columns: Sequence[str] = DRIFT_COLUMNS,
    held_constant: Mapping[str, Sequence[float] | Sequence[str]] | None = None,
) -> DesignCheck:
    """Balance, drift, order confounding and held-constant windows of a campaign.

    Parameters
    ----------
    runs : DataFrame
        Runs table; the compared runs (as for :func:`brake_campaign.stats.compare_strategies`) are
        checked. ``run_order`` is needed for the drift and order checks (skipped without it).
    response : str
        Response whose drift is checked, e.g. ``braking_distance_corrected_m`` [m].
    baseline : str, optional
        As for :func:`brake_campaign.stats.compare_strategies`.
    parameters : "auto" or sequence of str
        Nuisance parameters to balance (default: registry covariates in the table).
    drift_columns : sequence of str
        Columns checked for drift over the run order (disc and tyre temperature [degC]).
    held_constant : mapping, optional
        The ``[held_constant]`` table of campaign.toml: ``[lo, hi]`` or allowed values.

    Returns
    -------
    DesignCheck
    """
    compared = select_runs(runs, response).compared
    base, _ = choose_baseline(list(compared["strategy"]), baseline)
    params = candidate_covariates(compared) if isinstance(parameters, str) else list(parameters)
    balance = balance_table(compared, base, params)
    if "run_order" in compared.columns:
        drift = drift_table(compared, drift_columns, response)
        order, conf = order_confounding(compared)
    else:
        drift = pd.DataFrame(columns=list(_DRIFT_TABLE_COLUMNS))
        order = pd.DataFrame({"strategy": sorted(set(compared["strategy"]))})
        order["n"] = [int((compared["strategy"] == s).sum()) for s in order["strategy"]]
        for col in ("mean_position", "first_position", "last_position"):
            order[col] = np.nan
        conf = {"eta2": np.nan, "p_value": np.nan, "confounded": False}
    held = held_constant_table(compared, held_constant or {})
    advice = _advice(balance, drift, order, conf, held, base, response)
    if "run_order" not in compared.columns:
        advice.insert(0, "No run_order column: drift and order confounding not checked.")
    return DesignCheck(balance=balance, drift=drift, order=order, order_confounding=conf,
                       held_constant=held, advice=advice)
