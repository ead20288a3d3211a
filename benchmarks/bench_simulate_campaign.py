"""Time to simulate and write a campaign on one core, split into physics, sensors and writing.

Simulates a 12-run and a 40-run campaign (seed 1, every file of the contract and the truth)
pinned to one CPU with one BLAS/numba thread, and compares each with its budget (15 s and
60 s). The split comes from :attr:`CampaignTruth.timings_s`; the rest of the total (nuisance
draws, campaign-level files, truth table) is listed as ``other``. As a reference from the same
run, the time to save the same runs' raw arrays with ``np.save`` (the floor of any writer) is
measured beside the writing stage.

    python benchmarks/bench_simulate_campaign.py [--runs 12 40] [--first-run-warm]

Exit status 1 when a campaign exceeds its budget.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

BUDGET_S = {12: 15.0, 40: 60.0}


def _pin_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"cpu {cpu}"
    return "not pinned (no sched_setaffinity)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, nargs="+", default=[12, 40])
    parser.add_argument("--first-run-warm", action="store_true",
                        help="simulate one run first so that import and compile times "
                             "(numba) are not counted")
    args = parser.parse_args()
    where = _pin_one_core()
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    print(f"pinned to {where}; budgets {BUDGET_S}")
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        if args.first_run_warm:
            t0 = time.perf_counter()
            simulate_campaign(tmp_path / "warm", n_runs=1, seed=0)
            print(f"warm-up run (imports, compilation): {time.perf_counter() - t0:.2f} s")
        for n in args.runs:
            t0 = time.perf_counter()
            truth = simulate_campaign(tmp_path / f"c{n}", n_runs=n, seed=1, bad_run_share=0.0)
            total = time.perf_counter() - t0
            split = dict(truth.timings_s)
            split["other"] = total - sum(split.values())
            ref_dir = tmp_path / f"npy{n}"
            ref_dir.mkdir()
            t1 = time.perf_counter()
            # as many float32 values as the Autobox's 32 channels and the rim's 9 columns at
            # 2.5 kHz hold, per run
            for rid, n_samples in zip(truth.runs["run_id"], truth.runs["n_samples"],
                                      strict=True):
                np.save(ref_dir / f"{rid}.npy", np.zeros(int(n_samples) * (32 + 9 * 5 // 4),
                                                         np.float32))
            npsave = time.perf_counter() - t1
            budget = BUDGET_S.get(n)
            verdict = "" if budget is None else (
                f"budget {budget:.0f} s: {'OK' if total <= budget else 'OVER'}")
            failed |= budget is not None and total > budget
            parts = ", ".join(f"{k} {v:.2f} s" for k, v in split.items())
            print(f"{n:3d} runs: {total:6.2f} s total ({total / n:.3f} s/run; {parts}); "
                  f"np.save reference of the same sample count {npsave:.2f} s. {verdict}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
