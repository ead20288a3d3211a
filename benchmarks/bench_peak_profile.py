"""Benchmark: the μ_max interval of one run's peak profile, from the pairs that can reach it
(:func:`~brake_campaign.process.forces.peak_profile.mu_interval`) against the minimum over
every (λ*, c2) pair it replaced, in the same process on the same pairs, with a check that
both give the same interval ends to the last bit.

The pairs come from 800 noisy (slip, μ) samples of a Burckhardt curve, as a run's ABS phase
gives them (a dry-asphalt peak at λ* 0.17, noise 0.02).

    python benchmarks/bench_peak_profile.py [--repeat 50]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from brake_campaign.process.forces.peak_profile import (
    CHI2_95,
    PEAK_PER_C1,
    _interval,
    mu_interval,
    mu_profile,
    pair_sums,
)


def pairs(seed: int = 3) -> tuple:
    rng = np.random.default_rng(seed)
    s = np.abs(rng.normal(0.12, 0.06, 800)).clip(0.0, 1.0)
    c1, c2, top = 1.28, 24.0, 0.17
    y = c1 * (1 - np.exp(-c2 * s)) - c1 * c2 * np.exp(-c2 * top) * s + rng.normal(0, 0.02, s.size)
    _, _, gy, gg, yy, c, ssr = pair_sums(s, y)
    h = PEAK_PER_C1
    ok = np.isfinite(ssr) & (h > 0)
    i0 = np.unravel_index(np.argmin(ssr), ssr.shape)
    best = float(c[i0] * h[i0])
    grid = best + np.linspace(-0.25, 0.25, 201) * max(abs(best), 0.1)
    ssr_min = float(ssr.min())
    return grid, h[ok], gy[ok], gg[ok], yy, ssr[ok], ssr_min, ssr_min / 797 * 20.0


def every_pair(grid, h, gy, gg, yy, ssr, ssr_min, scale):
    return _interval(grid, (mu_profile(grid, h, gy, gg, yy) - ssr_min) / scale, CHI2_95)


def timed(fn, args, repeat):
    fn(*args)   # numba's compiled kernel loaded
    out = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn(*args)
        out.append(time.process_time() - t0)
    return statistics.median(out) * 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    data = pairs()
    same = np.array_equal(mu_interval(*data), every_pair(*data), equal_nan=True)
    full, pruned = timed(every_pair, data, args.repeat), timed(mu_interval, data, args.repeat)
    print(f"{data[1].size} pairs, interval {mu_interval(*data)}, same bits: {same}")
    print(f"every pair        : median CPU {full:6.2f} ms")
    print(f"pairs that reach  : median CPU {pruned:6.2f} ms   {full / pruned:.1f}x faster")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
