"""Speed of the braking simulation: the compiled inner loop against vectorising across runs.

The wheel–tire dynamics are stiff, so a run of about 8.5 s takes some 170,000 fixed substeps
at 20 kHz. Two ways to make that fast were measured, in this run:

1. **numba** (what :func:`brake_campaign.synthetic.physical.physics.simulate_run` does): one
   run at a time, the whole substep loop compiled. Reported: the first call in a fresh process
   with an empty cache (compilation), the first call with a warm cache (loading), and warm
   runs.
2. **numpy across runs**: the state of R runs in arrays, a Python loop over the substeps,
   every substep as numpy operations on (R, 4) arrays. Timed on a reduced substep (wheels,
   tires, suspension, body; no ABS, no damper controller, no bookkeeping), which bounds the
   cost of a full vectorised model from below, and extrapolated to the substeps of one record.

The campaign layer needs a 40-run campaign in <= 60 s and 12 runs in <= 15 s on one core,
sensors and writing included.

Run: ``python benchmarks/bench_sim_physics.py [--runs 40] [--substeps 2000]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from brake_campaign.synthetic.physical.physics import SUBSTEP_RATE_HZ, RunConditions, simulate_run

STRATEGIES = ("hard", "soft", "wlc")

_FIRST_CALL = """
import time
t0 = time.perf_counter()
from brake_campaign.synthetic.physical.physics import RunConditions, simulate_run
simulate_run(RunConditions(strategy="wlc", initial_speed_mps=27.78))
print(time.perf_counter() - t0)
"""


def first_call_s(cache_dir: str) -> float:
    """Import plus first run in a fresh interpreter with ``NUMBA_CACHE_DIR=cache_dir`` [s]."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                         capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def warm_runs(n: int) -> tuple[np.ndarray, float]:
    """Per-run wall times of ``n`` warm runs [s] and the mean record length [s]."""
    simulate_run(RunConditions(strategy="hard", initial_speed_mps=27.78))
    times, lengths = [], []
    for i in range(n):
        cond = RunConditions(strategy=STRATEGIES[i % 3], initial_speed_mps=27.78 + 0.05 * i,
                             seed=i)
        t0 = time.perf_counter()
        run = simulate_run(cond)
        times.append(time.perf_counter() - t0)
        lengths.append(run.time_s[-1])
    return np.array(times), float(np.mean(lengths))


def vectorised_substep_s(n_runs: int, n_substeps: int) -> float:
    """Time of one reduced substep of ``n_runs`` runs at once, numpy on (R, 4) arrays [s]."""
    rng = np.random.default_rng(0)
    dt = 1.0 / SUBSTEP_RATE_HZ
    shape = (n_runs, 4)
    road = rng.standard_normal((n_runs, 4, 8192)) * 1e-3
    x = np.zeros((n_runs, 1))
    v = np.full((n_runs, 1), 27.78)
    zb, vzb, th, vth = (np.zeros((n_runs, 1)) for _ in range(4))
    zu, vzu, u = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    om = np.full(shape, 27.78 / 0.3055)
    fz_eff = np.full(shape, 4500.0)
    pw = np.full(shape, 80.0)
    arm = np.array([-1.12, -1.12, 1.49, 1.49])
    kappa = np.array([0.06, 0.06, -0.49, -0.49])
    j_w = np.array([1.3, 1.3, 0.95, 0.95])
    k_brake = np.array([24.0, 24.0, 10.0, 10.0])
    rows = np.arange(n_runs)[:, None]
    cols = np.arange(4)[None, :]
    t0 = time.perf_counter()
    for _ in range(n_substeps):
        s = zu - (zb + arm * th)
        sd = vzu - (vzb + arm * vth)
        idx = np.clip(((x + 3.0) / 0.02).astype(np.int64), 0, 8190) + np.zeros(shape, np.int64)
        zr = road[rows, cols, idx]
        slope = (road[rows, cols, idx + 1] - zr) / 0.02
        delta = 0.019 + zr - zu
        ddelta = slope * v - vzu
        fz = np.where(delta > 0.0, np.maximum(250e3 * delta + 150.0 * ddelta, 0.0), 0.0)
        c = np.where(sd >= 0.0, 1700.0, 3400.0)
        a = np.abs(sd)
        fd = np.sign(sd) * np.where(a <= 0.15, c * a, c * 0.15 + 0.5 * c * (a - 0.15))
        fs = 4300.0 + 25e3 * s + fd
        vc = v - 0.52 * vth + kappa * sd
        dudt = vc - om * 0.3055 - np.abs(vc) * u / 0.15
        lam = np.clip(np.abs(u / 0.15), 0.0, 1.0)
        mu = np.sign(u) * (1.2801 * (1.0 - np.exp(-23.99 * lam)) - 0.52 * lam)
        g = np.clip(1.0 - 0.1 * (fz_eff - 4500.0) / 4500.0, 0.6, 1.2)
        fx = fz_eff * g * mu + 800.0 * fz_eff / 4500.0 * dudt
        m_res = k_brake * pw + 0.011 * fz * 0.3055
        o_new = om + dt * (fx * 0.3055 - m_res) / j_w
        om = np.where(om > 0.0, np.maximum(o_new, 0.0), 0.0)
        u = u + dt * (vc - om * 0.3055 - np.abs(vc) * u / 0.15)
        rising = fz > fz_eff
        fz_eff = np.where(rising, fz_eff + dt * (fz - fz_eff) * np.abs(vc) / 0.15, fz)
        azu = (fz - fs - 42.0 * 9.81 - kappa * fx) / 42.0
        azb = ((fs + kappa * fx).sum(axis=1, keepdims=True) - 1540.0 * 9.81) / 1540.0
        ath = ((arm * fs + kappa * fx * arm).sum(axis=1, keepdims=True)
               + 0.52 * fx.sum(axis=1, keepdims=True)) / 1870.0
        ax = -fx.sum(axis=1, keepdims=True) / 1700.0
        vzb = vzb + dt * azb
        vth = vth + dt * ath
        zb = zb + dt * vzb
        th = th + dt * vth
        vzu = vzu + dt * azu
        zu = zu + dt * vzu
        v = v + dt * ax
        x = x + dt * v
    return (time.perf_counter() - t0) / n_substeps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--substeps", type=int, default=2000,
                    help="substeps timed per vectorised measurement")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as cache:
        cold = first_call_s(cache)
        cached = first_call_s(cache)
    times, record_s = warm_runs(args.runs)
    substeps = record_s * SUBSTEP_RATE_HZ

    print(f"numba, one run at a time ({args.runs} runs, mean record {record_s:.2f} s, "
          f"{substeps:,.0f} substeps):")
    print(f"  first call, empty cache (compile):  {cold:6.2f} s")
    print(f"  first call, warm cache (load):      {cached:6.2f} s")
    print(f"  warm run: mean {times.mean() * 1e3:6.1f} ms, max {times.max() * 1e3:6.1f} ms, "
          f"{times.mean() / substeps * 1e9:5.0f} ns per substep")
    print(f"  {args.runs} runs: {times.sum():6.2f} s of physics (+ {cached:.1f} s start)")
    print("numpy across runs (reduced substep, extrapolated to one record):")
    for n in (1, 12, args.runs):
        per_step = vectorised_substep_s(n, args.substeps)
        total = per_step * substeps
        print(f"  R = {n:3d}: {per_step * 1e6:7.1f} us per substep -> {total:7.2f} s for "
              f"{n} runs ({total / n:6.2f} s per run); numba: {times.mean() * n:6.2f} s")
    print("choice: numba, one run at a time (see the ratio above; runs of different length "
          "also need no padding)")


if __name__ == "__main__":
    main()
