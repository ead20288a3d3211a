"""Accuracy of the wheel-force analysis against the physical simulator's truth (issue 15).

Simulates a campaign, ingests it, and processes every run again from the warehouse signals with
a known CAN latency added to the wheel speeds (the simulator's CAN has none), then prints per
goal the median and worst figure over runs and wheels:

* dynamic wheel load at every wheel: RMS error of its 0.5-20 Hz part over the RMS of that part
  (MFDD window; goal <= 25 %), and the four steady-driving mean loads against m g (goal 2 %);
* mu_max (goal 5 %) and slip_opt (goal 0.02) against the tire model's;
* the Fz -> F_B rise lag at FL against sigma / v (goal 1 ms), the fall lag against 0;
* the sum of the braking forces against m a + drag (goal 5 %);
* the CAN latency estimate against the one added.

    python benchmarks/accuracy_wheel_load.py [--runs 6] [--seed 11] [--latency-ms 5]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.process import process_run
from brake_campaign.process.load_dynamics import band_std
from brake_campaign.synthetic.physical.campaign import (
    read_true_signals,
    read_truth,
    simulate_campaign,
)
from brake_campaign.warehouse import open_warehouse

WHEELS = ("fl", "fr", "rl", "rr")
FS = 2000.0


def run_errors(frame: pd.DataFrame, truth: pd.Series, true_sig: pd.DataFrame,
               latency_s: float) -> dict[str, list[float]]:
    t = frame["time_s"].to_numpy()
    frame = frame.copy()
    for w in WHEELS:
        col = f"speed_wheel_{w}_mps"
        x = frame[col].to_numpy(dtype=float)
        ok = np.isfinite(x)
        frame[col] = np.interp(t - latency_s, t[ok], x[ok])
    row = {"run_id": truth.name, "strategy": truth["strategy"], "gear": truth["gear"],
           "slope_pct": truth["slope_pct"]}
    r = process_run(frame, reflector_gap_m=float(truth["reflector_gap_m"]),
                    nominal_speed_mps=100 / 3.6, runsheet_row=row, weather=None,
                    held_constant={}, track_heading_deg=0.0)
    m, d = r.metrics, r.derived
    out: dict[str, list[float]] = {"fz_dyn_rel": [], "mu_max_rel": [], "slip_opt_abs": []}
    sel = (t >= m["mfdd_start_s"] if "mfdd_start_s" in m else t >= 0)
    ev = {e["kind"]: e["time_s"] for e in r.events}
    sel = (t >= ev.get("mfdd_start", np.nan)) & (t <= ev.get("mfdd_end", np.nan))
    for w in WHEELS:
        est = d[f"fz_{w}_n"].to_numpy()[sel]
        ref = true_sig[f"fz_contact_{w}_n"].to_numpy()[sel]
        out["fz_dyn_rel"].append(band_std(est - ref, FS, 0.5, 20) / band_std(ref, FS, 0.5, 20))
        out["mu_max_rel"].append(m[f"mu_max_{w}"] / truth[f"mu_max_{w}"] - 1)
        out["slip_opt_abs"].append(m[f"slip_opt_{w}"] - truth[f"slip_opt_{w}"])
    out["steady_sum_rel"] = [m["fz_sum_steady_rel"]]
    out["force_balance_rel"] = [m["braking_force_balance_rel"]]
    out["lag_rise_err_s"] = [m["fz_to_fb_lag_rise_s"] - truth["fz_to_fb_lag_rise_true_s"]]
    out["lag_fall_err_s"] = [m["fz_to_fb_lag_fall_s"] - truth["fz_to_fb_lag_fall_true_s"]]
    out["can_latency_err_s"] = [m["can_latency_s"] - latency_s]
    return out


GOALS = {"fz_dyn_rel": 0.25, "steady_sum_rel": 0.02, "mu_max_rel": 0.05, "slip_opt_abs": 0.02,
         "lag_rise_err_s": 1e-3, "lag_fall_err_s": 1e-3, "force_balance_rel": 0.05,
         "can_latency_err_s": 1e-3}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--latency-ms", type=float, default=5.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        sim = simulate_campaign(out / "campaigns", n_runs=args.runs, seed=args.seed,
                                bad_run_share=0.0, violation_share=0.0, write_frf=True)
        run_campaign(sim.campaign_dir, out / "wh")
        wh = open_warehouse(out / "wh")
        truth = read_truth(out / "campaigns", sim.campaign_id).set_index("run_id")
        pooled: dict[str, list[float]] = {}
        for run_id, tr in truth.iterrows():
            sig = wh.signals(str(run_id), campaign_id=sim.campaign_id).reset_index()
            ts = read_true_signals(out / "campaigns", sim.campaign_id, str(run_id))
            for k, v in run_errors(sig, tr, ts, args.latency_ms * 1e-3).items():
                pooled.setdefault(k, []).extend(v)
    print(f"{args.runs} simulated runs (seed {args.seed}), CAN latency {args.latency_ms} ms added")
    print(f"{'figure':<20} {'median |.|':>12} {'worst |.|':>12} {'goal':>10}  met")
    for k, vals in pooled.items():
        a = np.abs(np.asarray(vals, dtype=float))
        med, worst = float(np.nanmedian(a)), float(np.nanmax(a))
        print(f"{k:<20} {med:12.4g} {worst:12.4g} {GOALS[k]:10.3g}  "
              f"{'yes' if worst <= GOALS[k] else 'NO'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
