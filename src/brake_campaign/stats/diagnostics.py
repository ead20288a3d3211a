"""Model checks of a comparison: outliers, influence, residual normality and variance.

Outliers and influential runs are flagged and shown, never dropped: a run with a large
studentised residual is what the engineer has to look at (a missed reflector, a wet patch),
not something a statistic should quietly discard.

- Externally studentised residuals and Cook's distance come from statsmodels'
  ``OLSInfluence`` of the OLS fit of the same design (with fixed day effects where the
  comparison used a mixed model: an approximation, said in the table).
- A run is an *outlier* when its studentised residual has a Bonferroni-adjusted two-sided
  p-value below 0.05 (the outlier test of a regression), and *influential* when its Cook's
  distance exceeds 4 / n (a screening level: expect a few flags in a clean campaign).
- Normality: Shapiro-Wilk of the residuals, with their skewness and excess kurtosis.
- Variance: Brown-Forsythe (Levene on medians) across strategies, Breusch-Pagan against the
  covariates. Robust (HC2) errors protect the OLS comparison against unequal variance; the mixed
  model's errors do not, so a flag there matters more.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats as sps
from statsmodels.regression.linear_model import OLS
from statsmodels.stats.diagnostic import het_breuschpagan
from statsmodels.stats.outliers_influence import OLSInfluence

from brake_campaign.stats._model import LinearFit, ModelDesign, day_dummies

RESIDUAL_COLUMNS: tuple[str, ...] = (
    "run_id", "strategy", "test_day", "run_order", "observed", "fitted", "residual",
    "studentized_residual", "p_outlier_bonferroni", "leverage", "cooks_distance",
    "outlier", "influential", "flag",
)
CHECK_COLUMNS: tuple[str, ...] = (
    "check", "statistic", "p_value", "threshold", "flagged", "detail",
)


def _influence_design(design: ModelDesign, mixed: bool) -> np.ndarray:
    if mixed:
        return pd.concat([design.X, day_dummies(design)], axis=1).to_numpy(dtype=float)
    return design.X.to_numpy(dtype=float)


def residual_table(design: ModelDesign, fit: LinearFit, *, alpha: float = 0.05) -> pd.DataFrame:
    """Per-run residuals, studentised residuals, leverage, Cook's distance and flags."""
    X = _influence_design(design, fit.by_day)
    n, p = X.shape
    frame = design.frame
    out = pd.DataFrame({
        "run_id": frame["run_id"].to_numpy(),
        "strategy": frame["strategy"].to_numpy(),
        "test_day": frame["test_day"].to_numpy() if "test_day" in frame else "",
        "run_order": frame["run_order"].to_numpy() if "run_order" in frame else np.nan,
        "observed": design.y,
        "fitted": fit.fitted,
        "residual": fit.resid,
    })
    if n - p < 2:
        for col in RESIDUAL_COLUMNS[7:]:
            out[col] = np.nan if col not in ("outlier", "influential", "flag") else False
        out["flag"] = ""
        return out[list(RESIDUAL_COLUMNS)]
    infl = OLSInfluence(OLS(design.y, X).fit())
    t = np.asarray(infl.resid_studentized_external)
    p_raw = 2 * sps.t.sf(np.abs(t), n - p - 1)
    p_bonf = np.minimum(p_raw * n, 1.0)
    cooks = np.asarray(infl.cooks_distance[0])
    out["studentized_residual"] = t
    out["p_outlier_bonferroni"] = p_bonf
    out["leverage"] = np.asarray(infl.hat_matrix_diag)
    out["cooks_distance"] = cooks
    out["outlier"] = p_bonf < alpha
    out["influential"] = cooks > 4.0 / n
    flags = []
    for o, i, ti, ci in zip(out["outlier"], out["influential"], t, cooks, strict=True):
        parts = []
        if o:
            parts.append(f"outlier (studentised residual {ti:+.1f})")
        if i:
            parts.append(f"influential (Cook's distance {ci:.2f} > 4/n = {4.0 / n:.2f})")
        flags.append("; ".join(parts))
    out["flag"] = flags
    return out[list(RESIDUAL_COLUMNS)]


def _row(check: str, statistic: float, p_value: float, threshold: str, flagged: bool,
         detail: str) -> dict:
    return {"check": check, "statistic": statistic, "p_value": p_value,
            "threshold": threshold, "flagged": bool(flagged), "detail": detail}


def model_checks(
    design: ModelDesign, fit: LinearFit, residuals: pd.DataFrame, *, alpha: float = 0.05
) -> pd.DataFrame:
    """Tidy table of model checks (columns :data:`CHECK_COLUMNS`)."""
    rows = []
    r = fit.resid
    n = len(r)
    X = design.X.to_numpy(dtype=float)
    rows.append(_row("runs in the model", float(n), np.nan, "", False,
                     f"{n} runs, {X.shape[1]} coefficients, {fit.df_resid:.0f} residual df"))
    if not np.isnan(fit.r_squared):
        rows.append(_row("R^2 of the model", fit.r_squared, np.nan, "", False,
                         f"residual sd {fit.residual_sd:.3g}"))
    else:
        icc = fit.day_sd**2 / (fit.day_sd**2 + fit.residual_sd**2) if fit.day_sd > 0 else 0.0
        rows.append(_row("test-day intercept sd", fit.day_sd, np.nan, "", False,
                         f"residual sd {fit.residual_sd:.3g}, intra-day correlation {icc:.2f}"))
    num = [j for j, c in enumerate(design.columns) if c.kind != "intercept"]
    if num:
        Z = X[:, num]
        sd = Z.std(axis=0)
        Z = (Z - Z.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
        Z = np.hstack([np.ones((n, 1)), Z])
        s = np.linalg.svd(Z, compute_uv=False)
        cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
        rows.append(_row("condition number (standardised design)", cond, np.nan, "> 30",
                         cond > 30, "large values: coefficients poorly separated"))
    if n >= 3:
        w, p = sps.shapiro(r) if np.ptp(r) > 0 else (np.nan, np.nan)
        rows.append(_row(
            "residual normality (Shapiro-Wilk)", float(w), float(p), f"p < {alpha}",
            bool(p < alpha),
            f"skewness {sps.skew(r):+.2f}, excess kurtosis {sps.kurtosis(r):+.2f}; "
            "t intervals tolerate mild departures",
        ))
    groups = [r[design.frame["strategy"].to_numpy() == s] for s in design.strategies]
    # Brown-Forsythe needs three runs a group: with two, both deviations from the group's
    # median are equal and the statistic divides by a zero within-group variance.
    if all(len(g) >= 3 for g in groups) and len(groups) >= 2 and np.ptp(r) > 0:
        stat, p = sps.levene(*groups, center="median")
        sds = ", ".join(f"{s} {np.std(g, ddof=1):.3g}"
                        for s, g in zip(design.strategies, groups, strict=True))
        rows.append(_row("equal variance across strategies (Brown-Forsythe)", float(stat),
                         float(p), f"p < {alpha}", bool(p < alpha), f"residual sd: {sds}"))
    cov_idx = [j for j, c in enumerate(design.columns) if c.kind == "covariate"]
    if cov_idx and n > len(cov_idx) + 2:
        exog = np.hstack([np.ones((n, 1)), X[:, cov_idx]])
        lm, lm_p, _, _ = het_breuschpagan(r, exog)
        rows.append(_row("variance against the covariates (Breusch-Pagan)", float(lm),
                         float(lm_p), f"p < {alpha}", bool(lm_p < alpha),
                         "robust errors stay valid under this" if np.isnan(fit.day_sd)
                         else "mixed-model errors assume constant variance"))
    outliers = residuals.loc[residuals["outlier"].astype(bool), "run_id"].tolist()
    rows.append(_row("outliers (studentised residual, Bonferroni)", float(len(outliers)),
                     np.nan, f"p_bonferroni < {alpha}", bool(outliers),
                     ("runs " + ", ".join(outliers) + ": flagged, kept in the model")
                     if outliers else "none"))
    influential = residuals.loc[residuals["influential"].astype(bool), "run_id"].tolist()
    rows.append(_row("influential runs (Cook's distance)", float(len(influential)), np.nan,
                     f"> 4/n = {4.0 / n:.2f}", bool(influential),
                     ("runs " + ", ".join(influential) + ": flagged, kept in the model")
                     if influential else "none"))
    if fit.by_day:
        rows.append(_row("influence measures", np.nan, np.nan, "", False,
                         "from OLS with fixed test_day effects (approximation of the mixed "
                         "model)"))
    return pd.DataFrame(rows, columns=list(CHECK_COLUMNS))
