"""Accuracy of the per-run processing against the simulator's ground truth, ideal sensors.

Simulates a campaign with the sensors as the estimators assume them (``ideal_sensors=True``;
default 40 runs, with Correvit dropouts, sensor noise, the rim on its own drifting clock and
with dynamics of its own), runs ingest and the processing made for them
(``ProcessOptions.for_ideal_sensors()``), and prints per metric the median and worst absolute error
against the truth, beside issue 4's targets. The sensors as they are, and the processing's
defaults, are ``benchmarks/accuracy_realistic.py``.

The contact-patch wheel load is measured twice on the same simulated runs: with the campaign's
``transfer/rim_fz_frf.csv`` (a 4-post rig's noisy measurement of the rim's true dynamics,
which the processing smooths and inverts; the target applies here), and with no such file, so
that the processing falls back to its documented default model, a different rim (reported,
not held to the target). Exit status 1 when a target of the measured case is missed.

    python benchmarks/accuracy_on_simulation.py [--runs 40] [--seed 7]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.process import ProcessOptions
from brake_campaign.synthetic.accuracy import (
    FZ_ERROR_RATIO_TARGET,
    RIM_OFFSET_TARGET_S,
    TruthComparison,
    compare_with_truth,
)
from brake_campaign.synthetic.physical.campaign import simulate_campaign
from brake_campaign.synthetic.truth import ACCURACY_TARGETS


def _case(out: Path, runs: int, seed: int, write_frf: bool) -> tuple[TruthComparison, str]:
    t0 = time.perf_counter()
    truth = simulate_campaign(out / "campaigns", n_runs=runs, seed=seed, write_frf=write_frf,
                              ideal_sensors=True)
    t1 = time.perf_counter()
    result = run_campaign(truth.campaign_dir, out / "wh",
                          process_options=ProcessOptions.for_ideal_sensors())
    t2 = time.perf_counter()
    cmp = compare_with_truth(out / "wh", out / "campaigns", truth.campaign_id)
    rim = truth.runs.iloc[0]
    note = (f"{runs} runs simulated in {t1 - t0:.1f} s, ingested and processed in "
            f"{t2 - t1:.1f} s; {len(result.failed)} failed, {len(cmp.errors)} compared; "
            f"true rim: resonance {rim['rim_tf_resonance_hz']:.1f} Hz, belt damping "
            f"{rim['rim_tf_belt_damping_ratio']:.3f}, outboard "
            f"{rim['rim_tf_outboard_mass_kg']:.1f} kg, delay {rim['rim_tf_delay_s'] * 1e3:.2f} ms")
    return cmp, note


def _fz_line(label: str, cmp: TruthComparison) -> str:
    e = cmp.errors
    per_run = (e["fz_contact_rms_n"] / e["fz_rim_rms_n"]).to_numpy(np.float64)
    return (f"{label}: {cmp.summary['fz_error_ratio']['value']:.3f} "
            f"(runs: median {np.median(per_run):.3f}, worst {per_run.max():.3f}; raw rim "
            f"{e['fz_rim_rms_n'].mean():.0f} N, estimate {e['fz_contact_rms_n'].mean():.0f} N "
            f"RMS) with {'; '.join(cmp.transfer_functions)}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        measured, note = _case(Path(tmp) / "measured", args.runs, args.seed, write_frf=True)
        fallback, _ = _case(Path(tmp) / "fallback", args.runs, args.seed, write_frf=False)
    print(note)
    targets = dict(ACCURACY_TARGETS)
    targets["rim_clock_offset_s"] = {"max_abs": RIM_OFFSET_TARGET_S}
    print(f"\n{'metric':28s} {'n':>4s} {'median |err|':>14s} {'max |err|':>12s}  target")
    for name, s in measured.summary.items():
        if name == "fz_error_ratio":
            continue
        target = ", ".join(f"{k} <= {v:g}" for k, v in targets.get(name, {}).items())
        print(f"{name:28s} {int(s['n']):4d} {s['median_abs']:14.3g} {s['max_abs']:12.3g}  {target}")
    print(f"\ncontact-patch Fz RMS error (0-40 Hz) / raw rim Fz RMS error "
          f"(target <= {FZ_ERROR_RATIO_TARGET:g}):")
    print("  " + _fz_line("measured FRF", measured))
    print("  " + _fz_line("no FRF, default model", fallback))
    print("all targets met" if not measured.failures
          else "MISSED:\n  " + "\n  ".join(measured.failures))
    others = [f for f in fallback.failures if not f.startswith("contact-patch Fz")]
    print("without the FRF: " + ("the Fz target is missed" if len(others) < len(fallback.failures)
                                 else "the Fz target is met")
          + ("; other targets missed: " + "; ".join(others) if others else ""))
    return 1 if measured.failures else 0


if __name__ == "__main__":
    sys.exit(main())
