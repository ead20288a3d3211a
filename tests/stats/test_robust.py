import warnings

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm
from scipy import stats as sps
from statsmodels.stats.outliers_influence import OLSInfluence

from brake_campaign.stats import (
    bootstrap_contrasts,
    compare_strategies,
    permutation_test,
    rank_tests,
    robustness_table,
)
from brake_campaign.stats.robust import ROBUSTNESS_COLUMNS
from brake_campaign.synthetic.stats_campaign import synthetic_campaign


def _groups(seed: int, shift: float, n: int = 10) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    return pd.DataFrame({
        "run_id": [f"r{i:02d}" for i in range(2 * n)],
        "strategy": ["hard"] * n + ["wlc"] * n,
        "braking_distance_corrected_m": np.r_[38 + rng.normal(0, 0.5, n),
                                              38 + shift + rng.normal(0, 0.5, n)],
    })


def test_permutation_p_value_agrees_with_the_t_test_without_covariates():
    comp = compare_strategies(_groups(2, -0.45), covariates=[])
    perm = permutation_test(comp, n_permutations=3999, seed=1).set_index("strategy")
    p_t = comp.contrasts["p_value"].iloc[0]
    assert 0.005 < p_t < 0.2
    assert perm.loc["wlc", "p_value"] == pytest.approx(p_t, abs=0.02)
    assert perm.loc["all", "p_value"] == pytest.approx(p_t, abs=0.02)


def test_permutation_finds_a_large_effect_and_keeps_the_adjustment():
    camp = synthetic_campaign(2, effects_m={"hard": 0.0, "soft": 0.0, "wlc": -2.0},
                              order="interleaved", confounding=0.0)
    comp = compare_strategies(camp.runs)
    perm = permutation_test(comp, n_permutations=499, seed=0).set_index("strategy")
    assert perm.loc["wlc", "p_value"] <= 0.01
    assert perm.loc["soft", "p_value"] > 0.05


def test_permutation_is_reproducible_and_within_days():
    camp = synthetic_campaign(3, n_days=2, day_sd_m=1.0, n_per_strategy=8, order="interleaved")
    comp = compare_strategies(camp.runs)
    a = permutation_test(comp, 199, seed=4)
    b = permutation_test(comp, 199, seed=4)
    pd.testing.assert_frame_equal(a, b)
    assert "within test days" in a["method"].iloc[0]


def test_bootstrap_interval_is_close_to_the_model_interval():
    camp = synthetic_campaign(5, n_per_strategy=15, order="interleaved", confounding=0.0)
    comp = compare_strategies(camp.runs)
    boot = bootstrap_contrasts(comp, n_resamples=999, seed=0).set_index("strategy")
    c = comp.contrasts.set_index("strategy")
    for s in ("soft", "wlc"):
        assert boot.loc[s, "ci_low"] < c.loc[s, "estimate"] < boot.loc[s, "ci_high"]
        width = boot.loc[s, "ci_high"] - boot.loc[s, "ci_low"]
        assert width == pytest.approx(c.loc[s, "ci_high"] - c.loc[s, "ci_low"], rel=0.35)
        assert boot.loc[s, "ci_low_pct"] < c.loc[s, "estimate_pct"] < boot.loc[s, "ci_high_pct"]


def test_rank_tests_equal_scipy_without_covariates():
    runs = _groups(6, -0.4)
    comp = compare_strategies(runs, covariates=[])
    ranks = rank_tests(comp)
    a = runs["braking_distance_corrected_m"].to_numpy()[:10]
    b = runs["braking_distance_corrected_m"].to_numpy()[10:]
    raw = ranks[(ranks["test"] == "Kruskal-Wallis") & ~ranks["adjusted"]].iloc[0]
    assert raw["p_value"] == pytest.approx(sps.kruskal(a, b).pvalue)
    mw = ranks[ranks["strategy"] == "wlc"].iloc[0]
    # residuals of the intercept-only model are the centred response: same ranks
    assert mw["p_value"] == pytest.approx(sps.mannwhitneyu(b, a).pvalue)


def test_rank_tests_hold_their_level_in_a_confounded_campaign():
    # with the full model's covariate coefficients removed, the ranks would reject far too
    # often here; residuals of the model without strategy must not
    rejections = 0
    for seed in range(40):
        camp = synthetic_campaign(seed, effects_m={"hard": 0.0, "soft": 0.0, "wlc": 0.0})
        ranks = rank_tests(compare_strategies(camp.runs))
        rejections += int((ranks.loc[ranks["strategy"] == "wlc", "p_value"] < 0.05).iloc[0])
    assert rejections <= 6


def test_robustness_table_lists_every_method_per_contrast():
    comp = compare_strategies(synthetic_campaign(7).runs)
    table = robustness_table(comp, n_resamples=199, seed=0)
    assert list(table.columns) == list(ROBUSTNESS_COLUMNS)
    per = table[table["strategy"] == "wlc"]["method"].tolist()
    assert per[0] == comp.model_name
    assert "OLS (HC3 robust errors)" in per and "bootstrap (stratified, percentile)" in per
    assert "permutation (Freedman-Lane)" in per
    hc3 = table[(table["method"] == "OLS (HC3 robust errors)") & (table["strategy"] == "wlc")]
    model = table[(table["method"] == comp.model_name) & (table["strategy"] == "wlc")]
    assert float(hc3["estimate"].iloc[0]) == pytest.approx(float(model["estimate"].iloc[0]))


def test_robustness_of_a_mixed_model_adds_fixed_day_effects():
    camp = synthetic_campaign(3, n_days=3, day_sd_m=1.0, n_per_strategy=9, order="interleaved")
    table = robustness_table(compare_strategies(camp.runs), n_resamples=99, seed=0)
    fixed = table[table["method"].str.startswith("OLS with fixed test_day effects")]
    assert list(fixed["strategy"]) == ["soft", "wlc"]
    assert (fixed["ci_low"] < fixed["estimate"]).all()


def test_outlier_is_flagged_and_kept():
    camp = synthetic_campaign(8, order="interleaved", confounding=0.0)
    runs = camp.runs
    runs.loc[5, "braking_distance_corrected_m"] += 4.0
    comp = compare_strategies(runs)
    res = comp.residuals.set_index("run_id")
    assert res.loc["r006", "outlier"]
    assert "outlier (studentised residual +" in res.loc["r006", "flag"]
    assert res["outlier"].sum() == 1
    assert len(comp.design.frame) == len(runs)  # never dropped
    check = comp.diagnostics.set_index("check").loc["outliers (studentised residual, Bonferroni)"]
    assert check["flagged"] and "r006" in check["detail"]


def test_influence_measures_are_statsmodels():
    comp = compare_strategies(synthetic_campaign(9).runs)
    d = comp.design
    infl = OLSInfluence(sm.OLS(d.y, d.X.to_numpy(dtype=float)).fit())
    assert comp.residuals["cooks_distance"].to_numpy() == pytest.approx(
        infl.cooks_distance[0])
    assert comp.residuals["studentized_residual"].to_numpy() == pytest.approx(
        infl.resid_studentized_external)


def test_normality_and_variance_checks_flag_what_they_should():
    rng = np.random.default_rng(3)
    n = 40
    runs = pd.DataFrame({
        "strategy": np.repeat(["hard", "wlc"], n // 2),
        "braking_distance_corrected_m": np.r_[38 + rng.normal(0, 0.2, n // 2),
                                              37 + rng.exponential(1.5, n // 2)],
    })
    checks = compare_strategies(runs, covariates=[]).diagnostics.set_index("check")
    assert checks.loc["residual normality (Shapiro-Wilk)", "flagged"]
    assert checks.loc["equal variance across strategies (Brown-Forsythe)", "flagged"]
    clean = compare_strategies(_groups(2, 0.0, n=20), covariates=[]).diagnostics
    clean = clean.set_index("check")
    assert not clean.loc["equal variance across strategies (Brown-Forsythe)", "flagged"]


def test_two_runs_per_strategy_skip_the_variance_check_without_a_warning():
    # With two runs a group, both absolute deviations from the group's median are equal, so
    # the Brown-Forsythe statistic divides by a zero within-group variance.
    runs = pd.DataFrame({
        "strategy": ["hard", "hard", "wlc", "wlc"],
        "braking_distance_corrected_m": [38.1, 38.4, 37.6, 37.9],
    })
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        checks = compare_strategies(runs, covariates=[]).diagnostics
    assert "equal variance across strategies (Brown-Forsythe)" not in set(checks["check"])
