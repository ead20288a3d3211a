"""Benchmark: process_run on a 20 s run (40,000 samples at 2 kHz) on one core.

The budget is 100 ms per run. Machines differ, so the script also times a reference workload
in the same process: converting every channel of the frame to float64 and passing each through
one zero-phase filter and one FFT, a floor for any per-run processing. It prints both and the
ratio; the exit status is 1 when the median exceeds the budget.

    python benchmarks/bench_process_run.py [--repeat 30] [--budget-ms 100] [--profile]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")   # one core

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy import fft, signal  # noqa: E402

from brake_campaign.process import process_run  # noqa: E402
from brake_campaign.synthetic.analytic_run import AnalyticRunSpec, analytic_run  # noqa: E402

ROW = {"run_id": "bench", "strategy": "wlc", "gear": "N", "tire_pressure_bar": "2.3",
       "tire_temp_degc": "30", "road_condition": "dry", "road_type": "asphalt",
       "pavement_temp_degc": "25", "slope_pct": "0.1"}
WEATHER = {"wind_speed_mps": 3.0, "wind_dir_deg": 40.0, "air_temp_degc": 20.0,
           "air_pressure_hpa": 1005.0, "rel_humidity_pct": 60.0}
HELD = {"tire_pressure_bar": [2.25, 2.35], "disc_temp_start_degc": [60.0, 120.0],
        "gear": ["N"], "initial_speed_kmh": [98.0, 104.0]}


def the_run():
    spec = AnalyticRunSpec(
        duration_s=20.0, strategy="wlc", correvit_noise_mps=0.03, light_barrier_noise_v=0.02,
        dropouts=((2.0, 0.006, True), (6.5, 0.3, False), (11.0, 0.01, True)),
        pressure_noise_bar=0.2, rim_noise_n=8.0, accel_noise_mps2=0.05)
    df, _ = analytic_run(spec)
    return df


def process(df):
    return process_run(df, reflector_gap_m=5.0, nominal_speed_mps=100 / 3.6, runsheet_row=ROW,
                       weather=WEATHER, held_constant=HELD, track_heading_deg=72.0)


def reference(df):
    sos = signal.butter(2, 40.0, fs=2000.0, output="sos")
    for name in df.columns:
        x = df[name].to_numpy(dtype=np.float64)
        signal.sosfiltfilt(sos, x)
        fft.rfft(x)


def timed(fn, df, repeat):
    fn(df)   # warm-up
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(df)
        out.append(time.perf_counter() - t0)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--budget-ms", type=float, default=100.0)
    ap.add_argument("--profile", action="store_true", help="print the 15 costliest calls")
    args = ap.parse_args(argv)
    df = the_run()
    ref = timed(reference, df, args.repeat)
    run = timed(process, df, args.repeat)
    med, p90 = statistics.median(run) * 1e3, float(np.percentile(run, 90)) * 1e3
    ref_med = statistics.median(ref) * 1e3
    print(f"run: {len(df)} samples x {df.shape[1] - 1} channels, {args.repeat} repeats")
    print(f"process_run : median {med:7.1f} ms   p90 {p90:7.1f} ms   "
          f"(budget {args.budget_ms:g} ms)")
    print(f"reference   : median {ref_med:7.1f} ms   (to_numpy + filtfilt + rfft per channel)")
    print(f"ratio       : {med / ref_med:5.2f} x the reference")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(10):
            process(df)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(15)
    ok = med <= args.budget_ms
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
