"""What the run-to-run scatter is made of: type II ANOVA shares and partial R^2.

The comparison's model is refitted by OLS (test days as fixed effects where there are
several) and decomposed with statsmodels' type II ANOVA: each term's sum of squares is what it
explains after every other term. From it:

- ``share_of_total``: the term's sum of squares over the total sum of squares of the response.
  Type II shares do not add up to one when the terms are correlated (what two correlated
  terms explain together is given to neither);
- ``partial_r2``: ``SS_term / (SS_term + SS_residual)``, the share of the scatter the model
  would otherwise leave that the term takes up;
- ``sd_from_spread``: for a numeric parameter, its coefficient times its observed standard
  deviation [response unit], i.e. how much the response moved because the parameter was not
  held tighter;
- ``vif``: the variance inflation factor among the covariates; above 10 a parameter moves
  with others (temperatures and air density over a day) and its own share is not to be
  trusted alone, which the advice says.

:func:`scatter_advice` turns the table into sentences: which parameter to hold tighter next
time, and how much of the scatter is left to what Table 2.1 calls neither measurable nor
controllable (local friction, ABS actions).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

from brake_campaign.stats._runs import column_label, column_unit
from brake_campaign.stats.compare import Comparison

VARIANCE_COLUMNS: tuple[str, ...] = (
    "term", "column", "kind", "label", "unit", "df", "sum_sq", "share_of_total", "partial_r2",
    "F", "p_value", "sd_from_spread", "vif",
)
COLLINEAR_VIF = 10.0


def variance_decomposition(comparison: Comparison) -> pd.DataFrame:
    """Type II ANOVA of the comparison's model (columns :data:`VARIANCE_COLUMNS`).

    Parameters
    ----------
    comparison : Comparison
        From :func:`brake_campaign.stats.compare_strategies`.

    Returns
    -------
    DataFrame
        One row per term (strategy, each covariate, residual): ``sum_sq`` [unit^2], ``df``,
        ``F``, ``p_value``, ``share_of_total`` and ``partial_r2`` [1], ``sd_from_spread``
        [unit] and ``vif``; the response's unit in ``attrs["response_unit"]``.
    """
    d = comparison.design
    frame = pd.DataFrame({"y": d.y, "strategy": d.frame["strategy"].astype(str).to_numpy()})
    terms = ["C(strategy)"]
    term_column = {"C(strategy)": ("strategy", "strategy")}
    kinds = {c.column: ("numeric" if c.level == "" else "categorical")
             for c in d.columns if c.kind == "covariate"}
    for col in d.covariates:
        if kinds[col] == "numeric":
            frame[col] = d.frame[col].to_numpy(dtype=float)
            term = f'Q("{col}")'
        else:
            frame[col] = d.frame[col].astype(str).to_numpy()
            term = f'C(Q("{col}"))'
        terms.append(term)
        term_column[term] = (col, "covariate")
    if comparison.fit.by_day:
        frame["test_day"] = d.groups()
        terms.append("C(test_day)")
        term_column["C(test_day)"] = ("test_day", "test_day")
    fit = smf.ols("y ~ " + " + ".join(terms), data=frame).fit()
    table = anova_lm(fit, typ=2)
    vif = dict(zip(comparison.covariates["column"], comparison.covariates["vif"], strict=True))
    ss_total = float(np.sum((d.y - d.y.mean()) ** 2))
    ss_resid = float(table.loc["Residual", "sum_sq"])
    rows = []
    for term, r in table.iterrows():
        if term == "Residual":
            col, kind, label, unit = "", "residual", "left unexplained (run-to-run scatter)", ""
        else:
            col, kind = term_column[str(term)]
            label = "damper strategy" if kind == "strategy" else (
                "test day" if kind == "test_day" else column_label(col))
            unit = column_unit(col) if kind == "covariate" else ""
        spread = np.nan
        if kind == "covariate" and kinds[col] == "numeric":
            spread = abs(float(fit.params[str(term)])) * float(np.std(frame[col], ddof=1))
        ss = float(r["sum_sq"])
        rows.append({
            "term": str(term), "column": col, "kind": kind, "label": label, "unit": unit,
            "df": float(r["df"]), "sum_sq": ss, "share_of_total": ss / ss_total,
            "partial_r2": ss / (ss + ss_resid) if kind != "residual" else np.nan,
            "F": float(r["F"]) if kind != "residual" else np.nan,
            "p_value": float(r["PR(>F)"]) if kind != "residual" else np.nan,
            "sd_from_spread": spread,
            "vif": float(vif.get(col, np.nan)) if kind == "covariate" else np.nan,
        })
    out = pd.DataFrame(rows, columns=list(VARIANCE_COLUMNS))
    out.attrs["response_unit"] = comparison.unit
    return out


def scatter_advice(table: pd.DataFrame, *, unit: str = "m", notable_r2: float = 0.1) -> list[str]:
    """Sentences on which nuisance parameter to hold tighter, from :func:`variance_decomposition`.

    Parameters
    ----------
    table : DataFrame
        :func:`variance_decomposition`'s table.
    unit : str
        The response's unit, for the sentences (``"m"``).
    notable_r2 : float
        Partial R^2 [1] from which a covariate (significant at 5 %) is worth holding tighter.

    Returns
    -------
    list of str
        One sentence per such covariate, largest share first (saying so where it moves
        together with others), then one on the share left to what was not measured.
    """
    advice = []
    cov = table[table["kind"] == "covariate"].sort_values("partial_r2", ascending=False)
    collinear = [r.label for r in cov.itertuples() if r.vif > COLLINEAR_VIF]
    for r in cov.itertuples():
        if r.partial_r2 < notable_r2 or r.p_value >= 0.05:
            continue
        if r.vif > COLLINEAR_VIF:
            others = ", ".join(lab for lab in collinear if lab != r.label) or "other covariates"
            advice.append(
                f"{r.label} takes up {100 * r.partial_r2:.0f} % of the scatter left by the "
                f"other terms (partial R^2), but it moves together with {others} (variance "
                "inflation factor {:.0f}): which of them acts cannot be told apart; hold them "
                "tighter together or vary them independently.".format(r.vif)
            )
            continue
        spread = (f"; its spread moved the response by about {r.sd_from_spread:.2g} {unit} "
                  "(1 sd)") if np.isfinite(r.sd_from_spread) else ""
        advice.append(
            f"{r.label} takes up {100 * r.partial_r2:.0f} % of the scatter left by the other "
            f"terms (partial R^2){spread}: hold it tighter next time."
        )
    resid = table[table["kind"] == "residual"]
    if len(resid):
        share = float(resid["share_of_total"].iloc[0])
        advice.append(
            f"{100 * share:.0f} % of the response's variance is left to parameters that were "
            "not measured (Table 2.1: local friction, ABS actions, ...); only more runs "
            "average it out."
        )
    return advice
