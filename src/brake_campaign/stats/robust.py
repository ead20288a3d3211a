"""Robustness of a comparison: permutation test, bootstrap intervals, rank tests.

Each method answers the same question as the model with fewer assumptions, so a reviewer can
see whether the conclusion hangs on normal errors or on the linear model:

- **Permutation (Freedman-Lane)**: the residuals of the model without the strategy are
  permuted (within test days where there are several) and added back to its fitted values;
  the strategy's F (overall) or t (per contrast) statistic is recomputed each time. Exact
  under exchangeable errors, and it keeps the covariate adjustment.
- **Bootstrap**: runs are resampled with replacement within each strategy (and test day),
  the model refitted, and percentile intervals taken of the contrast in the response's unit
  and in per cent.
- **Rank tests**: Kruskal-Wallis of the raw response across strategies (no adjustment), then
  Kruskal-Wallis and Mann-Whitney (each strategy against the baseline, Holm-adjusted) of the
  residuals of the model without the strategy (response on the covariates and days). Under
  "no strategy effect" those residuals are exchangeable, so the tests hold their level; where
  a covariate is confounded with the strategy it absorbs part of a real effect, so they are
  conservative then. (Ranking ``y - b x`` with the full model's ``b`` instead would ignore
  the uncertainty of ``b`` and reject far too often in a confounded campaign.)

Where the comparison used several test days, the permutation and bootstrap models hold the
days as fixed effects.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats as sps
from statsmodels.regression.linear_model import OLS

from brake_campaign.stats._model import day_dummies, fit_ols
from brake_campaign.stats.compare import Comparison, holm

ROBUSTNESS_COLUMNS: tuple[str, ...] = (
    "method", "strategy", "estimate", "ci_low", "ci_high", "p_value", "unit", "detail",
)


def _design(comparison: Comparison) -> tuple[np.ndarray, list[str]]:
    d = comparison.design
    X = d.X
    if comparison.fit.by_day:
        X = pd.concat([X, day_dummies(d)], axis=1)
    return X.to_numpy(dtype=float), list(X.columns)


def _blocks(comparison: Comparison) -> list[np.ndarray]:
    d = comparison.design
    groups = d.groups() if comparison.fit.by_day else np.zeros(len(d.y)).astype(str)
    return [np.flatnonzero(groups == g) for g in sorted(set(groups))]


def _residual_maker(X: np.ndarray) -> np.ndarray:
    q, _ = np.linalg.qr(X)
    return np.eye(X.shape[0]) - q @ q.T


def permutation_test(
    comparison: Comparison, n_permutations: int = 999, seed: int = 0
) -> pd.DataFrame:
    """Freedman-Lane permutation p-values: overall strategy F and each contrast's t.

    Parameters
    ----------
    comparison : Comparison
    n_permutations : int
        Permutations of the reduced model's residuals.
    seed : int
        Seed of the permutations (results are reproducible).

    Returns
    -------
    DataFrame
        ``strategy`` ("all" for the overall test), ``statistic``, ``p_value``,
        ``n_permutations``, ``method``.
    """
    rng = np.random.default_rng(seed)
    X, names = _design(comparison)
    y = comparison.design.y
    n, p = X.shape
    blocks = _blocks(comparison)
    perms = np.tile(np.arange(n), (n_permutations, 1))
    for b in blocks:
        perms[:, b] = b[rng.permuted(np.tile(np.arange(len(b)), (n_permutations, 1)), axis=1)]
    m_full = _residual_maker(X)
    strategy_idx = [names.index(f"strategy[{s}]") for s in comparison.design.strategies[1:]]
    tests = [("all", strategy_idx)] + [
        (s, [j]) for s, j in zip(comparison.design.strategies[1:], strategy_idx, strict=True)]
    rows = []
    for label, idx in tests:
        keep = [j for j in range(p) if j not in idx]
        m_red = _residual_maker(X[:, keep])
        r_red = m_red @ y
        fit_red = y - r_red
        ystar = fit_red[:, None] + r_red[perms].T  # n x B
        ystar = np.hstack([y[:, None], ystar])
        rss_full = np.sum((m_full @ ystar) ** 2, axis=0)
        rss_red = np.sum((m_red @ ystar) ** 2, axis=0)
        f = (rss_red - rss_full) / len(idx) / (rss_full / (n - p))
        observed = f[0]
        p_value = (1 + np.sum(f[1:] >= observed * (1 - 1e-12))) / (n_permutations + 1)
        rows.append({"strategy": label, "statistic": float(observed), "p_value": float(p_value),
                     "n_permutations": n_permutations,
                     "method": "Freedman-Lane permutation, F statistic"
                               + (" (within test days)" if len(blocks) > 1 else "")})
    return pd.DataFrame(rows)


def bootstrap_contrasts(
    comparison: Comparison, n_resamples: int = 999, seed: int = 0, confidence: float = 0.95
) -> pd.DataFrame:
    """Stratified case-bootstrap percentile intervals of each contrast [unit] and [%].

    Parameters
    ----------
    comparison : Comparison
        From :func:`brake_campaign.stats.compare_strategies`; its model is refitted on every
        resample.
    n_resamples : int
        Bootstrap resamples (runs drawn with replacement within each strategy).
    seed : int
        Seed of the resampling.
    confidence : float
        Coverage of the percentile intervals [1].

    Returns
    -------
    DataFrame
        ``strategy, estimate, boot_se, ci_low, ci_high, estimate_pct, ci_low_pct,
        ci_high_pct, n_resamples``.
    """
    rng = np.random.default_rng(seed)
    d = comparison.design
    X, names = _design(comparison)
    y = d.y
    strategy = d.frame["strategy"].to_numpy()
    day = d.groups() if comparison.fit.by_day else np.zeros(len(y)).astype(str)
    strata = [np.flatnonzero((strategy == s) & (day == g))
              for s in d.strategies for g in sorted(set(day))]
    strata = [s for s in strata if len(s)]
    W = d.weights()
    if W.shape[1] < X.shape[1]:
        share = X[:, W.shape[1]:].mean(axis=0)
        W = np.hstack([W, np.tile(share, (W.shape[0], 1))])
    est = np.empty((n_resamples, len(d.strategies) - 1))
    pct = np.empty_like(est)
    for b in range(n_resamples):
        idx = np.concatenate([s[rng.integers(0, len(s), len(s))] for s in strata])
        beta, *_ = np.linalg.lstsq(X[idx], y[idx], rcond=None)
        means = W @ beta
        est[b] = means[1:] - means[0]
        pct[b] = 100 * est[b] / means[0]
    lo_q, hi_q = 50 * (1 - confidence), 50 * (1 + confidence)
    rows = []
    contrasts = comparison.contrasts.set_index("strategy")
    for k, s in enumerate(d.strategies[1:]):
        rows.append({
            "strategy": s, "estimate": float(contrasts.loc[s, "estimate"]),
            "boot_se": float(np.std(est[:, k], ddof=1)),
            "ci_low": float(np.percentile(est[:, k], lo_q)),
            "ci_high": float(np.percentile(est[:, k], hi_q)),
            "estimate_pct": float(contrasts.loc[s, "estimate_pct"]),
            "ci_low_pct": float(np.percentile(pct[:, k], lo_q)),
            "ci_high_pct": float(np.percentile(pct[:, k], hi_q)),
            "n_resamples": n_resamples,
        })
    return pd.DataFrame(rows)


def covariate_residuals(comparison: Comparison) -> np.ndarray:
    """Residuals of the response on the covariates (and test days), strategy left out [unit]."""
    X, names = _design(comparison)
    keep = [j for j, name in enumerate(names) if not name.startswith("strategy[")]
    return _residual_maker(X[:, keep]) @ comparison.design.y


def rank_tests(comparison: Comparison) -> pd.DataFrame:
    """Kruskal-Wallis (raw response, covariate residuals) and Mann-Whitney against the baseline.

    Parameters
    ----------
    comparison : Comparison
        From :func:`brake_campaign.stats.compare_strategies`.

    Returns
    -------
    DataFrame
        ``test, strategy, adjusted, statistic, p_value, p_adjusted``; ``adjusted`` is True
        for the tests of the covariate residuals (module docstring).
    """
    d = comparison.design
    strategy = d.frame["strategy"].to_numpy()
    y_adj = covariate_residuals(comparison)
    rows = []
    for adjusted, values in ((False, d.y), (True, y_adj)):
        groups = [values[strategy == s] for s in d.strategies]
        if np.ptp(values) > 0:
            h, p = sps.kruskal(*groups)
        else:
            h, p = np.nan, np.nan
        rows.append({"test": "Kruskal-Wallis", "strategy": "all", "adjusted": adjusted,
                     "statistic": float(h), "p_value": float(p), "p_adjusted": float(p)})
    base = y_adj[strategy == d.baseline]
    mw = []
    for s in d.strategies[1:]:
        u, p = sps.mannwhitneyu(y_adj[strategy == s], base, alternative="two-sided")
        mw.append({"test": "Mann-Whitney against the baseline", "strategy": s,
                   "adjusted": True, "statistic": float(u), "p_value": float(p)})
    p_adj = holm(np.array([r["p_value"] for r in mw]))
    for r, pa in zip(mw, p_adj, strict=True):
        r["p_adjusted"] = float(pa)
    return pd.DataFrame(rows + mw)


def robustness_table(
    comparison: Comparison, n_resamples: int = 999, seed: int = 0
) -> pd.DataFrame:
    """Each contrast by every method side by side (columns :data:`ROBUSTNESS_COLUMNS`).

    Methods: the comparison's model, OLS with HC3 errors, the naive difference of means
    (Welch), the stratified bootstrap, the Freedman-Lane permutation test, the Mann-Whitney
    test of the covariate residuals and, for a mixed model, OLS with fixed day effects.
    Methods without an interval leave it NaN.

    Parameters
    ----------
    comparison : Comparison
        From :func:`brake_campaign.stats.compare_strategies`.
    n_resamples : int
        Resamples of the bootstrap and the permutation test.
    seed : int
        Seed of both, so that a report is reproducible.

    Returns
    -------
    DataFrame
        One row per contrast and method: estimate, interval and p-value in the response's
        unit [e.g. m].
    """
    d = comparison.design
    unit = comparison.unit
    c = comparison.contrasts.set_index("strategy")
    X, names = _design(comparison)
    hc3 = OLS(d.y, X).fit(cov_type="HC3", use_t=True)
    hc3_ci = hc3.conf_int(0.05)
    boot = bootstrap_contrasts(comparison, n_resamples, seed).set_index("strategy")
    perm = permutation_test(comparison, n_resamples, seed).set_index("strategy")
    ranks = rank_tests(comparison)
    mw = ranks[ranks["strategy"] != "all"].set_index("strategy")
    rows = []
    for s in d.strategies[1:]:
        j = names.index(f"strategy[{s}]")
        rows += [
            {"method": comparison.model_name, "strategy": s, "estimate": c.loc[s, "estimate"],
             "ci_low": c.loc[s, "ci_low"], "ci_high": c.loc[s, "ci_high"],
             "p_value": c.loc[s, "p_value"], "detail": "the comparison's own model"},
            {"method": "OLS (HC3 robust errors)", "strategy": s,
             "estimate": float(hc3.params[j]), "ci_low": float(hc3_ci[j, 0]),
             "ci_high": float(hc3_ci[j, 1]), "p_value": float(hc3.pvalues[j]),
             "detail": "df n - p" + ("; test days as fixed effects" if comparison.fit.by_day
                                     else "")},
            {"method": "naive difference of means (Welch)", "strategy": s,
             "estimate": c.loc[s, "naive_estimate"], "ci_low": c.loc[s, "naive_ci_low"],
             "ci_high": c.loc[s, "naive_ci_high"], "p_value": c.loc[s, "naive_p_value"],
             "detail": "no adjustment"},
            {"method": "bootstrap (stratified, percentile)", "strategy": s,
             "estimate": boot.loc[s, "estimate"], "ci_low": boot.loc[s, "ci_low"],
             "ci_high": boot.loc[s, "ci_high"], "p_value": np.nan,
             "detail": f"{n_resamples} resamples within strategy"
                       + (" and test day" if comparison.fit.by_day else "")},
            {"method": "permutation (Freedman-Lane)", "strategy": s, "estimate": np.nan,
             "ci_low": np.nan, "ci_high": np.nan, "p_value": perm.loc[s, "p_value"],
             "detail": f"{n_resamples} permutations"},
            {"method": "Mann-Whitney of the covariate residuals", "strategy": s,
             "estimate": np.nan, "ci_low": np.nan, "ci_high": np.nan,
             "p_value": mw.loc[s, "p_value"],
             "detail": "residuals of the model without strategy; conservative when confounded"},
        ]
    if comparison.fit.by_day and comparison.fit.day_effects:
        fixed = fit_ols(d, extra=day_dummies(d))
        for s in d.strategies[1:]:
            j = list(fixed.params.index).index(f"strategy[{s}]")
            e = np.eye(len(fixed.params))[j]
            est, se, df = float(fixed.params.iloc[j]), float(np.sqrt(fixed.cov.iloc[j, j])), \
                fixed.df(e)
            q = float(sps.t.ppf(0.975, df))
            rows.append({"method": "OLS with fixed test_day effects (HC2, Satterthwaite df)",
                         "strategy": s, "estimate": est, "ci_low": est - q * se,
                         "ci_high": est + q * se,
                         "p_value": float(2 * sps.t.sf(abs(est / se), df)),
                         "detail": "uses comparisons within days only"})
    rows.append({"method": "permutation (Freedman-Lane)", "strategy": "all",
                 "estimate": np.nan, "ci_low": np.nan, "ci_high": np.nan,
                 "p_value": perm.loc["all", "p_value"], "detail": "overall strategy F"})
    for r in ranks[ranks["strategy"] == "all"].itertuples():
        rows.append({"method": "Kruskal-Wallis" + (" of the covariate residuals" if r.adjusted
                                                   else " of the raw response"),
                     "strategy": "all", "estimate": np.nan, "ci_low": np.nan,
                     "ci_high": np.nan, "p_value": r.p_value,
                     "detail": "model without strategy" if r.adjusted else "no adjustment"})
    out = pd.DataFrame(rows)
    out["unit"] = unit
    return out[list(ROBUSTNESS_COLUMNS)]
