"""Profile-likelihood intervals of the μ-slip peak (brake_campaign.process.forces
.peak_profile), on Burckhardt curves sampled as the ABS samples them."""

import numpy as np
import pytest

from brake_campaign.process.forces.mu_slip import burckhardt, burckhardt_peak
from brake_campaign.process.forces.peak_profile import (
    CHI2_95,
    PEAK_PER_C1,
    POOLED_GRID,
    _interval,
    integrated_autocorrelation,
    mu_interval,
    mu_profile,
    pair_sums,
    peak_profile,
    pooled_interval,
)

DRY = (1.2801, 23.99, 0.52)          # peak at 0.170


def _abs_pairs(centre, swing, seed, n=750, noise=0.01):
    """(slip, μ) pairs of an ABS cycling around ``centre`` with coloured noise on μ."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 500.0
    slip = centre + swing * np.sin(2 * np.pi * 7 * t) + 0.01 * rng.standard_normal(n)
    white = rng.standard_normal(n + 40)
    coloured = np.convolve(white, np.ones(20) / np.sqrt(20), "valid")[:n]
    return slip, burckhardt(slip, *DRY) + noise * coloured


def test_the_autocorrelation_time_counts_the_pairs_per_independent_one():
    rng = np.random.default_rng(5)
    assert integrated_autocorrelation(rng.standard_normal(5000)) == pytest.approx(1.0, abs=0.3)
    smooth = np.convolve(rng.standard_normal(5020), np.ones(20), "valid")
    assert integrated_autocorrelation(smooth) > 10


def test_data_across_the_peak_bracket_it_and_the_interval_holds_the_truth():
    lam, mu_max = burckhardt_peak(*DRY)
    covered = covered_mu = 0
    for seed in range(20):
        slip, mu = _abs_pairs(0.17, 0.09, seed)
        prof = peak_profile(slip, mu)
        assert prof.bracketed
        covered += prof.slip_lo <= lam <= prof.slip_hi
        covered_mu += prof.mu_lo < mu_max < prof.mu_hi
        assert len(prof.dchi2) == len(POOLED_GRID) and min(prof.dchi2) >= 0
    assert covered >= 17 and covered_mu >= 17      # 95 % intervals: 19 of 20 expected


def test_data_below_the_peak_give_a_lower_bound_only():
    slip, mu = _abs_pairs(0.08, 0.03, 0)
    prof = peak_profile(slip, mu)
    assert not prof.bracketed and np.isnan(prof.slip_hi)
    assert prof.slip_lo < burckhardt_peak(*DRY)[0]


def test_pooled_profiles_add_and_narrow_the_interval():
    rows = [peak_profile(*_abs_pairs(0.17, 0.09, seed)).dchi2 for seed in range(6)]
    one = pooled_interval(np.array(rows[:1]))
    six = pooled_interval(np.array(rows))
    assert six.runs == 6 and one.runs == 1
    assert six.slip_hi - six.slip_lo < one.slip_hi - one.slip_lo
    assert six.slip_lo <= 0.17 <= six.slip_hi
    assert pooled_interval(np.full((3, len(POOLED_GRID)), np.nan)).runs == 0


def test_mu_profile_is_the_least_ssr_numpy_gives():
    # the compiled loop against the one-line numpy expression it replaced, on pairs as the
    # profile makes them: the same operations per pair and an exact minimum, so the same bits
    rng = np.random.default_rng(5)
    h = rng.uniform(0.2, 1.0, 3000)
    gg = rng.uniform(50.0, 400.0, h.size)
    gy = gg * rng.uniform(0.5, 1.2, h.size) * h
    yy = 900.0
    grid = np.linspace(0.8, 1.2, 201)
    q = grid[:, None] / h[None, :]
    want = np.min(yy - 2.0 * q * gy[None, :] + q * q * gg[None, :], axis=1)
    np.testing.assert_array_equal(mu_profile(grid, h, gy, gg, yy), want)
    gy[17] = np.nan                       # a NaN pair makes every minimum NaN, as in numpy
    assert np.isnan(mu_profile(grid, h, gy, gg, yy)).all()


def _full_interval(grid, h, gy, gg, yy, ssr_min, scale):
    return _interval(grid, (mu_profile(grid, h, gy, gg, yy) - ssr_min) / scale, CHI2_95)


@pytest.mark.parametrize("seed", range(40))
def test_mu_interval_is_the_full_profiles_to_the_last_bit(seed):
    # pairs as a profile makes them, from noisy Burckhardt data with and without a bracketed
    # peak: the pruned minimum gives the same interval ends as every pair's
    rng = np.random.default_rng(seed)
    n = 800
    top = rng.uniform(0.08, 0.6)
    s = np.abs(rng.normal(0.5 * top, rng.uniform(0.02, 0.3), n)).clip(0.0, 1.0)
    c1, c2 = rng.uniform(0.8, 1.3), rng.uniform(10.0, 60.0)
    y = c1 * (1 - np.exp(-c2 * s)) - c1 * c2 * np.exp(-c2 * top) * s
    y = y + rng.normal(0.0, rng.uniform(0.005, 0.1), n)
    _, _, gy, gg, yy, c, ssr = pair_sums(s, y)
    h = PEAK_PER_C1
    finite = np.isfinite(ssr) & (h > 0)
    ssr_min = float(ssr.min())
    scale = ssr_min / (n - 3) * rng.uniform(1.0, 80.0)
    i0, j0 = np.unravel_index(np.argmin(ssr), ssr.shape)
    mu_best = float(c[i0, j0] * h[i0, j0])
    grid = mu_best + np.linspace(-0.25, 0.25, 201) * max(abs(mu_best), 0.1)
    args = (h[finite], gy[finite], gg[finite], yy)
    want = _full_interval(grid, *args, ssr_min, scale)
    got = mu_interval(grid, *args, ssr[finite], ssr_min, scale)
    assert np.array_equal(np.array(got), np.array(want), equal_nan=True)
    # a narrow grid whose every point lies inside, and one far outside the interval
    for g in (mu_best + np.linspace(-1e-4, 1e-4, 21), mu_best + 5.0 + np.linspace(0, 1, 11)):
        assert np.array_equal(np.array(mu_interval(g, *args, ssr[finite], ssr_min, scale)),
                              np.array(_full_interval(g, *args, ssr_min, scale)),
                              equal_nan=True)
