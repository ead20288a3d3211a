"""The systematic term of a contrast between strategies, from what the runs share.

A shared constant offset (the tape, a latency, a height sensitivity) moves every run of a
campaign alike and cancels in the difference of two strategies' means; what it does not cancel
is the part of its effect that depends on the strategy. The height correction differs between
soft and hard by the pitch (``E_R``, the response's change per unit sensitivity, is larger
where the body pitches more), the latency's effect by the initial speed, the tape's by the
distance itself. For a contrast ``A − B`` of response ``R`` the systematic standard uncertainty
is therefore

    u_sys² = Δ_J Σ Δ_Jᵀ + (Δ_gap)²

with ``Δ_J`` the differences of the strategies' mean sensitivities to the campaign's latency and
height sensitivity (``<R>_latency_sensitivity``, ``<R>_height_sensitivity``), ``Σ`` their
covariance (``correvit_latency_u_s``, ``correvit_height_u_per_m``,
``correvit_latency_height_corr``) and ``Δ_gap`` the difference of the strategies' mean gap
groups (the tape's relative error times each run's sensitivity to the scale). It is a bound on
a bias, not a scatter: the report shows it beside the statistical interval, not inside it. A
damper characteristic line, which enters the wheel load by strategy, is no shared term of the
Correvit's and is not here.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from brake_campaign.process.budget.uncertainty import RESPONSES


def _num(frame: pd.DataFrame, column: str) -> np.ndarray:
    if column not in frame.columns:
        return np.full(len(frame), np.nan)
    return np.array(pd.to_numeric(frame[column], errors="coerce"), dtype=np.float64)


def _median(x: np.ndarray) -> float:
    """The median of the finite values (NaN where none)."""
    v = x[np.isfinite(x)]
    return float(np.median(v)) if v.size else math.nan


def _stem(response: str) -> tuple[str, str] | None:
    """``(name, unit)`` of a response column with a budget (``braking_distance_corrected_m``)."""
    for name, unit in RESPONSES.items():
        if response == f"{name}_{unit}":
            return name, unit
    return None


def contrast_systematic(latency_diff: float, height_diff: float, gap_diff: float,
                        latency_u_s: float, height_u_per_m: float, correlation: float) -> float:
    """``sqrt(Δ_J Σ Δ_Jᵀ + Δ_gap²)`` (module docstring); non-finite terms count as zero."""
    def z(x: float) -> float:
        return x if math.isfinite(x) else 0.0

    j = np.array([z(latency_diff), z(height_diff)])
    s_l, s_c, rho = z(latency_u_s), z(height_u_per_m), z(correlation)
    cov = np.array([[s_l**2, rho * s_l * s_c], [rho * s_l * s_c, s_c**2]])
    return math.sqrt(max(float(j @ cov @ j), 0.0) + z(gap_diff) ** 2)


def contrast_systematics(runs: pd.DataFrame, response: str, baseline: str) -> pd.DataFrame:
    """One row per strategy other than ``baseline``: its systematic standard uncertainty
    against the baseline (``systematic_u``, the response's unit) and its parts.

    Uses the runs the processing measured (``process_status`` ok, the response finite); an
    empty frame for a response without a budget or a baseline without runs.
    """
    columns = ["strategy", "baseline", "systematic_u", "latency_part", "height_part",
               "gap_part", "n", "n_baseline"]
    stem = _stem(response)
    if stem is None or "strategy" not in runs.columns:
        return pd.DataFrame(columns=columns)
    name, unit = stem
    ok = np.isfinite(_num(runs, response))
    if "process_status" in runs.columns:
        ok &= (runs["process_status"] == "ok").to_numpy()
    sel = runs[ok]
    if not (sel["strategy"] == baseline).any():
        return pd.DataFrame(columns=columns)
    lat_u = _median(_num(sel, "correvit_latency_u_s"))
    c_u = _median(_num(sel, "correvit_height_u_per_m"))
    rho = _median(_num(sel, "correvit_latency_height_corr"))
    parts = {"latency": _num(sel, f"{name}_latency_sensitivity_{unit}"),
             "height": _num(sel, f"{name}_height_sensitivity_{unit}"),
             "gap": _num(sel, f"{name}_u_gap_{unit}")}
    strategy = sel["strategy"].astype(str).to_numpy()
    base = strategy == baseline

    def mean(x: np.ndarray, rows: np.ndarray) -> float:
        v = x[rows & np.isfinite(x)]
        return float(v.mean()) if v.size else math.nan

    out = []
    for s in sorted(set(strategy) - {baseline}):
        rows = strategy == s
        d = {k: mean(v, rows) - mean(v, base) for k, v in parts.items()}
        out.append({
            "strategy": s, "baseline": baseline,
            "systematic_u": contrast_systematic(d["latency"], d["height"], d["gap"], lat_u, c_u,
                                                rho),
            "latency_part": contrast_systematic(d["latency"], 0.0, 0.0, lat_u, c_u, rho),
            "height_part": contrast_systematic(0.0, d["height"], 0.0, lat_u, c_u, rho),
            "gap_part": abs(d["gap"]) if math.isfinite(d["gap"]) else 0.0,
            "n": int(rows.sum()), "n_baseline": int(base.sum())})
    return pd.DataFrame(out, columns=columns)
