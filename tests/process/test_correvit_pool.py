"""The campaign's latency and height sensitivity from its runs' (process.correvit_pool), and
the campaign-level QC findings (process.campaign_qc)."""

import math

import numpy as np
import pandas as pd
import pytest

from brake_campaign.process.campaign_qc import Finding, encode, findings_of
from brake_campaign.process.correvit_pool import given_height, given_latency, pool_joint


def _draw(n, rng, *, latency=2e-3, c=0.05, u_l=1.5e-3, u_c=0.006, rho=0.5):
    cov = np.array([[u_l**2, rho * u_l * u_c], [rho * u_l * u_c, u_c**2]])
    x = rng.multivariate_normal([latency, c], cov, size=n)
    return x[:, 0], np.full(n, u_l), x[:, 1], np.full(n, u_c), np.full(n, rho)


def test_the_gls_mean_covers_the_truth_with_its_stated_covariance():
    rng = np.random.default_rng(3)
    z = []
    for _ in range(200):
        est = pool_joint(*_draw(12, rng))
        d = np.array([est.latency_s - 2e-3, est.height_per_m - 0.05])
        z.append(float(d @ np.linalg.inv(est.cov) @ d))
    # chi-square with two degrees of freedom: 95 % below 5.99 (a little more with the Birge
    # inflation, which never shrinks an interval)
    assert 0.93 < np.mean(np.array(z) < 5.99) < 0.995


def test_the_correlation_matters_and_is_reported():
    rng = np.random.default_rng(4)
    est = pool_joint(*_draw(12, rng, rho=0.8))
    assert 0.6 < est.correlation < 0.95
    # with runs of unequal precision the GLS mean with the correlation is not the two
    # separate weighted means: the latency's residual informs the sensitivity
    lat, u_l, c, u_c, rho = _draw(12, np.random.default_rng(4), rho=0.8)
    scale = np.linspace(0.5, 2.0, 12)
    with_rho = pool_joint(lat, u_l * scale, c, u_c / scale, rho)
    without = pool_joint(lat, u_l * scale, c, u_c / scale, np.zeros(12))
    assert abs(with_rho.height_per_m - without.height_per_m) > 1e-4


def test_runs_that_scatter_widen_the_interval_by_the_birge_ratio():
    rng = np.random.default_rng(5)
    lat, u_l, c, u_c, rho = _draw(12, rng, u_l=3e-3, u_c=0.012)
    told = pool_joint(lat, u_l / 2, c, u_c / 2, rho)       # the runs claim half their scatter
    honest = pool_joint(lat, u_l, c, u_c, rho)
    assert told.birge == pytest.approx(2 * honest.birge, rel=1e-6)
    assert told.birge > 1.4
    assert told.latency_u_s == pytest.approx(max(1.0, told.birge) / 2 * honest.latency_u_s
                                             / max(1.0, honest.birge), rel=1e-6)


def test_an_outlier_run_is_left_out():
    rng = np.random.default_rng(6)
    lat, u_l, c, u_c, rho = _draw(10, rng)
    lat[3] = 0.015                      # 13 ms off, eight times its uncertainty
    est = pool_joint(lat, u_l, c, u_c, rho)
    assert not est.used[3] and est.used.sum() == 9


def test_a_latency_only_campaign_pools_in_one_dimension():
    lat = np.array([1e-3, 2e-3, 3e-3])
    est = pool_joint(lat, np.full(3, 1e-3), np.full(3, np.nan), np.full(3, np.nan),
                     np.full(3, np.nan))
    assert est.latency_s == pytest.approx(2e-3) and math.isnan(est.height_per_m)


def test_a_calibration_conditions_the_other_estimate():
    """Against a brute-force posterior: the joint Gaussian of (L, c) conditioned on c = c_cal
    with the calibration's own uncertainty propagated."""
    rng = np.random.default_rng(7)
    est = pool_joint(*_draw(12, rng))
    cal = given_height(est, 0.04, 0.002)
    samples = rng.multivariate_normal([est.latency_s, est.height_per_m], est.cov, 400_000)
    c_cal = rng.normal(0.04, 0.002, 400_000)
    beta = est.cov[0, 1] / est.cov[1, 1]
    lat = samples[:, 0] + beta * (c_cal - samples[:, 1])    # L given c, with c = c_cal
    assert cal.latency_s == pytest.approx(est.latency_s + beta * (0.04 - est.height_per_m))
    assert cal.latency_u_s == pytest.approx(lat.std(), rel=0.02)
    assert cal.height_per_m == 0.04 and cal.height_u_per_m == pytest.approx(0.002)
    both = given_latency(cal, 0.0021, 0.0003)
    assert both.latency_s == 0.0021 and both.latency_u_s == pytest.approx(0.0003)


def test_findings_travel_as_text_and_come_back():
    found = [Finding("latency_at_bound", "the latency estimate sits at the search bound in 9 "
                     "of 12 runs", "the height model", "Those runs are left out"),
             Finding("latency_height_scatter", "scatter 2.6 times", "a model", "Widened by 2.6")]
    runs = pd.DataFrame({"run_id": ["a", "b"], "campaign_qc": [encode(found)] * 2})
    back = findings_of(runs)
    assert back == found
    assert findings_of(pd.DataFrame({"run_id": ["a"]})) == []
    with pytest.raises(KeyError, match="unknown campaign QC code"):
        Finding("no_such_code", "", "", "")


def test_the_model_error_adds_its_covariance_beside_the_statistics():
    from brake_campaign.process.correvit_pool import with_model_error

    est = pool_joint(*_draw(12, np.random.default_rng(8)))
    more = with_model_error(est, 6e-4, 0.002, 0.8)
    np.testing.assert_allclose(more.cov - est.cov,
                               [[3.6e-7, 0.8 * 6e-4 * 0.002], [0.8 * 6e-4 * 0.002, 4e-6]])
    assert more.latency_s == est.latency_s and more.height_per_m == est.height_per_m
    one = pool_joint(np.array([1e-3, 2e-3]), np.full(2, 1e-3), np.full(2, np.nan),
                     np.full(2, np.nan), np.full(2, np.nan))
    assert with_model_error(one, 6e-4, 0.002, 0.8).cov[0, 1] == 0    # no sensitivity estimated
