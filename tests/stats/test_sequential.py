"""Group-sequential boundaries against published tables, and the look-by-look analysis.

Published figures (each test names its source):

- Jennison & Turnbull (2000), *Group Sequential Methods with Applications to Clinical
  Trials*, Table 2.1 (Pocock's C_P) and Table 2.3 (O'Brien & Fleming's C_B), two-sided
  alpha = 0.05, K = 2..5 equally spaced looks; the same constants as Pocock (1977) and
  O'Brien & Fleming (1979);
- Armitage, McPherson & Rowe (1969), the overall level of repeated two-sided tests at the
  nominal 5 % (Jennison & Turnbull 2000, Table 1.1);
- DeMets & Lan (1994), Statistics in Medicine 13:1341, Table 1: Lan-DeMets spending bounds
  for five equally spaced looks at two-sided alpha = 0.05;
- the gsDesign package's own test suite (tests/testthat/_snaps/independent-test-print.gsDesign.md,
  "test.type=4"): ``gsDesign(k = 5, test.type = 4, n.fix = 800)``, the package's default
  design (one-sided alpha 0.025, power 0.9, Hwang-Shih-DeCani spending with gamma -4 for
  efficacy and a non-binding beta-spending futility bound with gamma -2).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from brake_campaign.errors import StatisticsError
from brake_campaign.stats.sequential import (
    OBRIEN_FLEMING,
    POCOCK,
    SequentialPlan,
    Spending,
    analyse_contrast,
    design,
    efficacy_bounds,
    obrien_fleming_constant,
    plan_table,
    pocock_constant,
    probabilities,
    sequential_status,
)
from brake_campaign.stats.sequential.inference import (
    stagewise_estimate,
    stagewise_p,
    t_information_ratio,
    t_target_information,
    z_from_t,
)
from brake_campaign.stats.sequential.integration import START, advance, cdf
from brake_campaign.synthetic.stats_campaign import synthetic_campaign

#: Jennison & Turnbull (2000), Table 2.1: C_P(K, 0.05)
POCOCK_TABLE = {2: 2.178, 3: 2.289, 4: 2.361, 5: 2.413}
#: Jennison & Turnbull (2000), Table 2.3: C_B(K, 0.05)
OBRIEN_FLEMING_TABLE = {2: 1.977, 3: 2.004, 4: 2.024, 5: 2.040}


@pytest.mark.parametrize("looks", sorted(POCOCK_TABLE))
def test_pocock_constants_reproduce_jennison_turnbull_table_2_1(looks):
    assert round(pocock_constant(looks, 0.05), 3) == POCOCK_TABLE[looks]


@pytest.mark.parametrize("looks", sorted(OBRIEN_FLEMING_TABLE))
def test_obrien_fleming_constants_reproduce_jennison_turnbull_table_2_3(looks):
    assert round(obrien_fleming_constant(looks, 0.05), 3) == OBRIEN_FLEMING_TABLE[looks]


def test_one_look_is_the_fixed_test():
    assert pocock_constant(1) == pytest.approx(sps.norm.isf(0.025), abs=1e-8)


@pytest.mark.parametrize(("looks", "level"), [(2, 0.083), (3, 0.107), (4, 0.126),
                                              (5, 0.142), (10, 0.193), (20, 0.248)])
def test_repeated_tests_at_nominal_5_percent_reproduce_armitage_mcpherson_rowe(looks, level):
    t = np.arange(1, looks + 1) / looks
    bound = np.full(looks, sps.norm.isf(0.025))
    assert round(probabilities(t, bound, None, 0.0).attrs["reject"], 3) == level


def test_lan_demets_spending_bounds_reproduce_demets_lan_1994():
    t = np.arange(1, 6) / 5
    assert efficacy_bounds(t, 0.05, OBRIEN_FLEMING).round(2).tolist() == \
        [4.88, 3.36, 2.68, 2.29, 2.03]
    assert efficacy_bounds(t, 0.05, POCOCK).round(2).tolist() == \
        [2.44, 2.43, 2.41, 2.40, 2.39]


def test_spending_bounds_spend_exactly_their_error():
    # unequally spaced looks: each look's crossing chance under no effect is the increment
    t = np.array([0.15, 0.4, 0.55, 0.9, 1.0])
    for spending in (OBRIEN_FLEMING, POCOCK, Spending("hsd", -2.0)):
        b = efficacy_bounds(t, 0.05, spending)
        table = probabilities(t, b, None, 0.0)
        spent = (table["efficacy_upper"] + table["efficacy_lower"]).cumsum().to_numpy()
        want = 2 * spending.spent(t, 0.025)
        assert spent == pytest.approx(want, abs=2e-7)


def test_gsdesign_default_design_with_a_non_binding_futility_bound():
    d = design(np.arange(1, 6) / 5, alpha=0.025, power=0.9, sided=1,
               efficacy_spending=Spending("hsd", -4.0), futility_spending=Spending("hsd", -2.0))
    assert d.efficacy.round(2).tolist() == [3.25, 2.99, 2.69, 2.37, 2.03]
    assert d.futility.round(2).tolist() == [-0.90, -0.04, 0.69, 1.36, 2.03]
    # maximum sample size 882 (gsDesign rounds the 881.x up) for n.fix = 800
    assert 881 < d.inflation * 800 <= 882
    null, alt = d.probabilities(0.0), d.probabilities(1.0)
    assert round(null.attrs["expected_fraction"] * d.inflation * 800, 1) == 458.0
    assert round(alt.attrs["expected_fraction"] * d.inflation * 800, 1) == 595.2
    assert null["efficacy_upper"].round(4).tolist() == [0.0006, 0.0013, 0.0028, 0.0062, 0.0117]
    assert null["futility"].round(4).tolist() == [0.1836, 0.3201, 0.2700, 0.1477, 0.0559]
    assert alt["efficacy_upper"].round(4).tolist() == [0.0417, 0.1679, 0.2806, 0.2654, 0.1444]
    assert alt["futility"].round(4).tolist() == [0.0077, 0.0115, 0.0171, 0.0256, 0.0381]


def test_crossing_chances_agree_with_the_multivariate_normal():
    # two looks: P(|Z1| < b1, Z2 > b2) from the recursion and from scipy's bivariate normal
    t1, b1, b2, eta = 0.4, 2.5, 2.0, 1.3
    s1 = advance(START, t1, eta, [(-b1, b1)])
    recursion = float(s1.continuing - cdf(s1, 1.0, eta, b2))
    rho = np.sqrt(t1)
    mvn = sps.multivariate_normal(mean=[eta * np.sqrt(t1), eta], cov=[[1, rho], [rho, 1]])
    direct = (mvn.cdf([b1, np.inf]) - mvn.cdf([-b1, np.inf])) - (mvn.cdf([b1, b2])
                                                                  - mvn.cdf([-b1, b2]))
    assert recursion == pytest.approx(direct, abs=1e-6)


def test_design_power_and_inflation_match_jennison_turnbull():
    # O'Brien-Fleming K = 5, power 0.8: R_B = 1.028 (Jennison & Turnbull 2000, Table 2.4,
    # as gsDesign's test.JT.OFss checks it)
    t = np.arange(1, 6) / 5
    of = obrien_fleming_constant(5) * np.sqrt(5 / np.arange(1, 6))
    fixed = sps.norm.isf(0.025) + sps.norm.ppf(0.8)
    from scipy import optimize
    eta = optimize.brentq(lambda e: probabilities(t, of, None, e)["efficacy_upper"].sum()
                          - 0.8, 1, 6)
    assert round((eta / fixed) ** 2, 3) == 1.028
    d = design(t, power=0.8, futility_spending=None)
    assert d.probabilities(1.0)["efficacy_upper"].sum() == pytest.approx(0.8, abs=1e-8)
    assert d.probabilities(0.0, futility=False).attrs["reject"] == pytest.approx(0.05, abs=1e-7)


def test_the_stagewise_estimate_is_median_unbiased():
    # simulated two-look test with a true effect: the estimate's median is the truth, while
    # the naive estimate at the stop is biased away from zero
    rng = np.random.default_rng(7)
    info = np.array([8.0, 16.0])
    b = efficacy_bounds(info / info[-1], 0.05, POCOCK)
    theta = 0.5
    n = 3000
    s1 = rng.normal(theta * info[0], np.sqrt(info[0]), n)
    s2 = s1 + rng.normal(theta * (info[1] - info[0]), np.sqrt(info[1] - info[0]), n)
    z1, z2 = s1 / np.sqrt(info[0]), s2 / np.sqrt(info[1])
    first = np.abs(z1) >= b[0]
    naive = np.where(first, z1 / np.sqrt(info[0]), z2 / np.sqrt(info[1]))
    mue = np.array([
        stagewise_estimate(z1[i], info[:1], b[:1])[0] if first[i]
        else stagewise_estimate(z2[i], info, b)[0] for i in range(300)])
    assert abs(np.median(mue) - theta) < 0.04
    assert np.mean(naive[first]) > theta + 0.05
    # at the first look it is the naive estimate
    est, lo, hi = stagewise_estimate(2.5, [4.0], [2.0])
    assert (est, lo, hi) == pytest.approx((1.25, 1.25 - 1.96 / 2, 1.25 + 1.96 / 2), abs=1e-4)


def test_stagewise_p_rises_with_the_effect():
    ps = [stagewise_p(th, 2.1, [5.0, 10.0, 15.0], [3.5, 2.7, 2.2]) for th in (-1, 0, 0.5, 1)]
    assert np.all(np.diff(ps) > 0)


def test_z_from_t_keeps_the_tail_chance():
    z = z_from_t(2.5, 8)
    assert sps.norm.sf(z) == pytest.approx(sps.t.sf(2.5, 8), rel=1e-10)
    assert z_from_t(-2.5, np.inf) == -2.5


@pytest.mark.parametrize("df", [5.0, 10.0, 30.0])
@pytest.mark.parametrize("power", [0.8, 0.95])
def test_t_information_gives_the_t_test_its_power(df, power):
    # the exact power of a two-sided t-test (noncentral t) at the information I_z / r(df)
    delta, alpha = 1.0, 0.05
    i_z = ((sps.norm.isf(alpha / 2) + sps.norm.ppf(power)) / delta) ** 2
    ncp = delta * np.sqrt(i_z / t_information_ratio(df, alpha, power))
    q = sps.t.isf(alpha / 2, df)
    exact = sps.nct.sf(q, df, ncp) + sps.nct.cdf(-q, df, ncp)
    assert exact == pytest.approx(power, abs=0.01)
    # the z-test's information falls short
    short = sps.nct.sf(q, df, delta * np.sqrt(i_z))
    assert short < power - 0.005


def test_t_target_information_foresees_the_df_at_the_end():
    assert t_target_information(3.0, np.inf, 10.0, alpha=0.05, power=0.8) == 10.0
    targets = [t_target_information(3.0, df, 10.0, alpha=0.05, power=0.8)
               for df in (4.0, 8.0, 30.0)]
    assert targets[0] > targets[1] > targets[2] > 10.0
    # the target is reached exactly where the df foreseen give the t-test its power
    info, df = 3.0, 8.0
    target = t_target_information(info, df, 10.0, alpha=0.05, power=0.8)
    u = target / info
    assert target * t_information_ratio(df * u, 0.05, 0.8) == pytest.approx(10.0, rel=1e-8)
    # a look already past it asks for its own df's share
    late = t_target_information(20.0, 40.0, 10.0, alpha=0.05, power=0.8)
    assert late == pytest.approx(10.0 / t_information_ratio(40.0, 0.05, 0.8))


def test_analyse_contrast_aims_at_the_t_tests_information():
    d = design([1 / 3, 2 / 3, 1.0], power=0.8)
    c = np.array([3 / 10, 3 / 20, 3 / 30])
    args = ([0.3, 0.35, 0.3], [0.5, 0.33, 0.26])
    normal = analyse_contrast(*args, [np.inf] * 3, c, [0.9] * 3, design=d, difference=0.6,
                              final=False)
    few = analyse_contrast(*args, [6.0, 14.0, 22.0], c, [0.9] * 3, design=d,
                           difference=0.6, final=False)
    i_max = d.max_information(0.6)
    assert normal.looks["target_information"].tolist() == pytest.approx([i_max] * 3)
    assert np.all(few.looks["target_information"] > i_max)
    assert few.looks["fraction"].to_numpy() == pytest.approx(
        (few.looks["information"] / few.looks["target_information"]).to_numpy())
    assert np.all(few.looks["fraction"] < normal.looks["fraction"])


def test_analyse_contrast_decides_once_and_reports_the_repeated_ci():
    d = design([1 / 3, 2 / 3, 1.0], power=0.8)
    c = [3 / 10, 3 / 20, 3 / 30]
    out = analyse_contrast([0.9, 0.95, 1.0], [0.5, 0.33, 0.26], [17, 37, 57], c,
                           [0.9, 0.9, 0.92], design=d, difference=0.6, final=False)
    looks = out.looks
    assert looks["decision"].tolist() == ["continue", "continue", "stop_difference"]
    last = looks.iloc[-1]
    assert abs(last["z"]) >= last["efficacy_z"]
    q = sps.t.isf(sps.norm.sf(last["efficacy_z"]), 57)
    assert last["rci_low"] == pytest.approx(1.0 - q * 0.26)
    assert 0 < out.adjusted < out.naive
    # a futility stop: a small estimate at a look with a futility bound above it
    flat = analyse_contrast([0.02, 0.01, 0.0], [0.5, 0.35, 0.29], [17, 37, 57], c,
                            [0.9, 0.9, 0.92], design=d, difference=0.6, final=True)
    assert flat.decision == "stop_no_difference"


def test_analyse_contrast_refuses_a_one_sided_design():
    d = design([0.5, 1.0], alpha=0.025, sided=1)
    with pytest.raises(StatisticsError, match="two-sided"):
        analyse_contrast([0.1], [0.1], [10], [0.1], [0.3], design=d, difference=0.5,
                         final=False)


def test_plan_rejects_an_unusable_plan():
    with pytest.raises(StatisticsError, match="smallest difference"):
        SequentialPlan(baseline="hard", primary=("wlc",), smallest_difference=0.0,
                       max_runs=30, look_every=6)
    with pytest.raises(StatisticsError, match="primary"):
        SequentialPlan(baseline="hard", primary=("hard",), smallest_difference=0.5,
                       max_runs=30, look_every=6)


def test_plan_table_expected_runs_and_fixed_design():
    plan = SequentialPlan(baseline="hard", primary=("wlc",), smallest_difference=0.5,
                          max_runs=60, look_every=6, strategies=("hard", "soft", "wlc"),
                          planning_sd=0.45)
    table = plan_table(plan)
    at = table.attrs
    fixed = 2 * 3 * 0.45**2 * ((sps.norm.isf(0.025) + sps.norm.ppf(0.8)) / 0.5) ** 2
    assert at["fixed_runs"] == pytest.approx(fixed)
    assert at["type_i_error"] == pytest.approx(0.05, abs=1e-6)
    assert at["expected_runs_target"] < at["fixed_runs"] < at["max_runs"]
    assert table["stop_null"].sum() == pytest.approx(1.0, abs=1e-6)


def test_sequential_status_on_a_campaign_with_a_large_difference():
    runs = synthetic_campaign(5, order="blocks", n_per_strategy=20,
                              effects_m={"hard": 0.0, "soft": 0.3, "wlc": -1.6}).runs
    plan = SequentialPlan(baseline="hard", primary=("wlc",), smallest_difference=0.75,
                          max_runs=60, look_every=6, strategies=("hard", "soft", "wlc"))
    status = sequential_status(runs, plan)
    row = status.contrasts.iloc[0]
    assert status.decision == "stop_difference"
    assert row["runs"] < 60
    assert row["rci_low"] < -1.6 < row["rci_high"]
    assert "wlc brakes" in row["message"] and "shorter" in row["message"]
    # the first looks cannot hold the final model and say so
    early = status.fits[~status.fits["fitted"].astype(bool)]
    assert len(early) and early["reason"].str.contains("too few runs").all()
    assert status.to_dict()["decision"] == "stop_difference"


def test_sequential_status_while_continuing():
    runs = synthetic_campaign(3, order="blocks", n_per_strategy=6).runs
    plan = SequentialPlan(baseline="hard", primary=("wlc",), smallest_difference=0.75,
                          max_runs=60, look_every=6, strategies=("hard", "soft", "wlc"))
    status = sequential_status(runs, plan)
    assert status.runs_driven == 18 and status.runs_left == 42 and status.next_look == 24
    assert status.decision == "continue"
    assert isinstance(status.looks, pd.DataFrame)
