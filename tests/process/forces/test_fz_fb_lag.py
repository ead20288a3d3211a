"""The wheel-load to braking-force lag (brake_campaign.process.forces.fz_fb_lag)."""

import math

import numpy as np
import pytest

from brake_campaign.process.forces.fz_fb_lag import effective_load, fz_fb_lag
from brake_campaign.process.forces.mu_slip import burckhardt


def test_effective_load_rises_late_and_falls_at_once():
    fz = np.concatenate((np.full(100, 4000.0), np.full(400, 5000.0), np.full(400, 4000.0)))
    v = np.full(fz.size, 20.0)
    eff = effective_load(fz, v, 1e-3, np.array([0.2]), np.array([0.0]))[:, 0]
    tau = 0.2 / 20.0
    assert eff[100 + 10] == pytest.approx(4000 + 1000 * (1 - math.exp(-11e-3 / tau)), rel=1e-9)
    # at a quarter of the sample rate the same exponential: the discretisation is exact
    eff4 = effective_load(fz[::4], v[::4], 4e-3, np.array([0.2]), np.array([0.0]))[:, 0]
    steps = np.arange(1, 6)
    np.testing.assert_allclose(eff4[25:30], 4000 + 1000 * (1 - np.exp(-steps * 4e-3 / tau)),
                               rtol=1e-12)
    assert eff[500] == 4000.0


def test_effective_load_of_many_pairs_is_the_loop_of_each_pair():
    # the compiled recursion against the loop written out in numpy, pair by pair, on a
    # noisy load that rises and falls: the same operations, so the same bits
    rng = np.random.default_rng(3)
    n = 700
    fz = 5000 + np.cumsum(rng.normal(0, 60, n))
    v = 25.0 - 20.0 * np.arange(n) / n
    rise, fall = np.meshgrid(np.arange(0.0, 0.5, 0.05), np.arange(0.0, 0.5, 0.1), indexing="ij")
    got = effective_load(fz, v, 2e-3, rise.ravel(), fall.ravel())
    a_rise = -np.expm1(-np.outer(v * 2e-3, 1.0 / np.maximum(rise.ravel(), 1e-9)))
    a_fall = -np.expm1(-np.outer(v * 2e-3, 1.0 / np.maximum(fall.ravel(), 1e-9)))
    x = np.full(rise.size, fz[0])
    want = np.empty((n, rise.size))
    for i in range(n):
        x = x + np.where(fz[i] > x, a_rise[i], a_fall[i]) * (fz[i] - x)
        want[i] = x
    np.testing.assert_array_equal(got, want)
    # and a pair alone gives its column of the grid (the one-pair path, plain floats)
    one = effective_load(fz, v, 2e-3, rise.ravel()[7:8], fall.ravel()[7:8])[:, 0]
    np.testing.assert_allclose(one, want[:, 7], rtol=1e-13)


def _lagged_force(sigma_rise_m, sigma_fall_m, *, noise_n, seed=0):
    """A braking force behind a known asymmetric lag of the wheel load, with ABS-like slip
    swings and a carcass-damping term, at 500 Hz over 1.5 s."""
    rng = np.random.default_rng(seed)
    dt = 2e-3
    t = np.arange(0, 1.5, dt)
    v = 22.0 - 8.0 * t
    fz = (5200 + 400 * np.sin(2 * np.pi * 12 * t) + 300 * np.sin(2 * np.pi * 2.3 * t + 1)
          + 150 * np.sin(2 * np.pi * 17 * t + 2))
    slip = 0.14 + 0.07 * np.sin(2 * np.pi * 7 * t)
    shape = burckhardt(slip, 1.2801, 23.99, 0.52)
    rate = np.gradient(slip, dt)
    eff = effective_load(fz, v, dt, np.array([sigma_rise_m]), np.array([sigma_fall_m]))[:, 0]
    fb = eff * (0.98 * shape + 0.03 * rate) + 40.0 + rng.normal(0, noise_n, t.size)
    return fb, fz, shape, v, dt, rate


@pytest.mark.parametrize(("sigma_rise", "sigma_fall"), [(0.15, 0.0), (0.20, 0.06)])
def test_fz_fb_lag_recovers_a_known_asymmetric_lag(sigma_rise, sigma_fall):
    fb, fz, shape, v, dt, rate = _lagged_force(sigma_rise, sigma_fall, noise_n=0.0)
    lag = fz_fb_lag(fb, fz, shape, v, dt, slip_rate_ps=rate)
    assert lag.sigma_rise_m == pytest.approx(sigma_rise, abs=2e-3)
    assert lag.sigma_fall_m == pytest.approx(sigma_fall, abs=4e-3)
    assert lag.rise_s == pytest.approx(lag.sigma_rise_m / v.mean(), rel=1e-12)
    # without the carcass-damping term part of the slip swings pass for a lag of the load
    blind = fz_fb_lag(fb, fz, shape, v, dt)
    assert abs(blind.sigma_rise_m - sigma_rise) > 2e-3 > abs(lag.sigma_rise_m - sigma_rise)
    # with noise: the estimate within three of its stated uncertainties, inside its profile
    # interval, and the uncertainty the larger of that interval's half-widths over 1.96
    # (3.5 blocks of three ABS cycles: too few for the bootstrap)
    fb, fz, shape, v, dt, rate = _lagged_force(sigma_rise, sigma_fall, noise_n=60.0, seed=0)
    noisy = fz_fb_lag(fb, fz, shape, v, dt, slip_rate_ps=rate, abs_period_s=1 / 7)
    assert 0 < noisy.rise_u_s < 1e-3 and noisy.blocks == 0
    assert abs(noisy.rise_s - sigma_rise / v.mean()) <= 3 * noisy.rise_u_s
    assert noisy.rise_lo_s <= sigma_rise / v.mean() <= noisy.rise_hi_s
    half = max(noisy.rise_hi_s - noisy.rise_s, noisy.rise_s - noisy.rise_lo_s) / 1.96
    assert noisy.rise_u_s == pytest.approx(max(half, 0.01 / math.sqrt(12) / v.mean()),
                                           rel=1e-3)
    assert abs(noisy.rise_s - noisy.fall_s - (sigma_rise - sigma_fall) / v.mean()) \
        <= 3 * noisy.diff_u_s
    # with short ABS cycles the window holds 12 blocks: the bootstrap runs, and can only
    # raise the profile's uncertainties
    fast = fz_fb_lag(fb, fz, shape, v, dt, slip_rate_ps=rate, abs_period_s=0.04)
    assert fast.blocks >= 10 and fast.rise_u_s >= noisy.rise_u_s * (1 - 1e-9)


def test_a_lag_at_its_bound_gets_a_one_sided_limit():
    # no lag for a falling load: the fit sits at the bound 0, which says "short", not "zero"
    fb, fz, shape, v, dt, rate = _lagged_force(0.15, 0.0, noise_n=60.0, seed=3)
    lag = fz_fb_lag(fb, fz, shape, v, dt, slip_rate_ps=rate, abs_period_s=1 / 7)
    assert lag.fall_s == 0.0 and lag.fall_lo_s == 0.0
    assert 0.0 < lag.fall_hi_s < lag.rise_s
    assert lag.fall_u_s >= 0.02 / math.sqrt(12) / v.mean()       # never below the grid's step
    # one-sided: the upper limit is 1.645 of its uncertainties
    assert lag.fall_u_s == pytest.approx(max(lag.fall_hi_s / 1.645,
                                             0.02 / math.sqrt(12) / v.mean()), rel=1e-3)
    # a lag the grid does not bound above (its end, 0.1 m, short of the 0.15 m): no
    # uncertainty, the lag a lower bound only
    open_ = fz_fb_lag(fb, fz, shape, v, dt, slip_rate_ps=rate, abs_period_s=1 / 7,
                      sigma_max_m=0.1)
    assert math.isnan(open_.rise_hi_s) and math.isnan(open_.rise_u_s)
    assert math.isnan(open_.diff_u_s) and open_.rise_lo_s > 0


def test_the_campaign_tests_rise_against_fall():
    from brake_campaign.process.forces.campaign import lag_symmetry

    rng = np.random.default_rng(0)
    u = np.full(12, 0.002)
    fall = np.abs(rng.normal(0.0, 0.002, 12))
    same = lag_symmetry(fall + rng.normal(0, 0.002, 12), fall, u * math.sqrt(2))
    apart = lag_symmetry(fall + 0.008 + rng.normal(0, 0.002, 12), fall, u * math.sqrt(2))
    assert same[2] > 0.05 and apart[2] < 1e-3 and apart[3] == 12
    assert apart[0] == pytest.approx(0.008, abs=3 * apart[1])
    # runs scattering beyond their uncertainties widen the mean's (Birge)
    wide = lag_symmetry(rng.normal(0.0, 0.02, 12), np.zeros(12), u)
    assert wide[1] > 3 * (0.002 / math.sqrt(12))


def test_the_block_sums_give_the_least_squares_residual():
    from brake_campaign.process.forces.fz_fb_lag import _block_sums, _ssr

    rng = np.random.default_rng(1)
    x = [rng.normal(size=(240, 5)), rng.normal(size=(240, 5))]
    y = rng.normal(size=240)
    total = _block_sums(x, y, 240, 1)[:, :, 0]
    blocks = _block_sums(x, y, 40, 6)
    np.testing.assert_allclose(blocks.sum(axis=2), total, rtol=1e-12)
    for j in range(5):
        design = np.column_stack((x[0][:, j], x[1][:, j], np.ones(240)))
        res = y - design @ np.linalg.lstsq(design, y, rcond=None)[0]
        assert _ssr(total)[j] == pytest.approx(res @ res, rel=1e-9)
        keep = np.r_[0:80, 120:240]           # the third block left out
        res = y[keep] - design[keep] @ np.linalg.lstsq(design[keep], y[keep], rcond=None)[0]
        assert _ssr(total - blocks[:, :, 2])[j] == pytest.approx(res @ res, rel=1e-9)
