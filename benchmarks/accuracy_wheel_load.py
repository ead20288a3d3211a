"""Accuracy of the wheel-force analysis against the physical simulator's truth, in two worlds.

Simulates campaigns, ingests them, and processes every run again from the warehouse signals
with a known CAN latency added to the wheel speeds
(:mod:`brake_campaign.synthetic.wheel_force_accuracy`), in two tire worlds with everything else
alike (the realistic sensors, each run's pad friction ±15 %, the anti-roll rates drawn per
campaign):

* ``magic_formula``: the simulator's default, a published Magic Formula set with its carcass's
  force dynamics, which the estimators do not assume;
* ``burckhardt``: Burckhardt's curve with the first-order relaxation, the estimators' own models.

Each campaign folder gets a ``vehicle.toml`` with the rear torsion beam's anti-roll rate as a
lab would measure it (the drawn rate, off by a drawn 10 %, with 10 % as its uncertainty): no rim
sees a rear wheel, so the processing cannot estimate it; the front's it estimates from the rim.

For each world and seed it prints every wheel-force figure (median and worst over runs and
wheels, the goal where there is one), the coverage of every stated interval against the truth
(the goal 0.90-0.99 where the quantity is identifiable; an open interval, a bound only, counts
as unbounded on its open side and says how often it was open), the brake factors' recovery of
the pads' friction, the anti-roll rate, the pooled peak slip and the campaign's test of
rise = fall.

    python benchmarks/accuracy_wheel_load.py [--runs 6] [--seeds 11 12] [--latency-ms 5]
        [--worlds magic_formula burckhardt] [--gear N]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from brake_campaign.campaign.vehicle import load_vehicle_config
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.physical.campaign import read_truth, simulate_campaign
from brake_campaign.synthetic.physical.tire import TireParams
from brake_campaign.synthetic.wheel_force_accuracy import coverage, summary, wheel_force_errors

WORLDS = {"magic_formula": TireParams(),
          "burckhardt": TireParams(curve="burckhardt", transient="relaxation")}
#: the rear anti-roll rate's relative uncertainty as the simulated lab states it
REAR_ANTI_ROLL_U = 0.10


def _figure(pooled: dict[str, list[float]], key: str, scale: float = 1.0) -> str:
    a = np.asarray(pooled.get(key, []), dtype=float) * scale
    ok = np.isfinite(a)
    if not ok.any():
        return "n/a"
    return f"median |.| {np.median(np.abs(a[ok])):.4g}, worst {np.max(np.abs(a[ok])):.4g}"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12])
    ap.add_argument("--latency-ms", type=float, default=5.0)
    ap.add_argument("--worlds", nargs="+", choices=tuple(WORLDS), default=list(WORLDS))
    ap.add_argument("--gear", default="N", choices=("N", "3", "2"))
    args = ap.parse_args()
    for world in args.worlds:
        for seed in args.seeds:
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp)
                sim = simulate_campaign(out / "campaigns", n_runs=args.runs, seed=seed,
                                        bad_run_share=0.0, violation_share=0.0, write_frf=True,
                                        tire=WORLDS[world], gear=args.gear)
                rear = float(read_truth(out / "campaigns", sim.campaign_id)
                             ["anti_roll_rate_rear_npm"].iloc[0])
                measured = rear * (1 + REAR_ANTI_ROLL_U * np.random.default_rng(seed)
                                   .standard_normal())
                toml = sim.campaign_dir / "vehicle.toml"
                toml.write_text(f"anti_roll_rate_rear_npm = {measured:.1f}\n"
                                f"anti_roll_rate_rear_u_npm = "
                                f"{REAR_ANTI_ROLL_U * measured:.1f}\n")
                run_campaign(sim.campaign_dir, out / "wh")
                pooled = wheel_force_errors(out / "campaigns", out / "wh", sim.campaign_id,
                                            latency_s=args.latency_ms * 1e-3,
                                            vehicle=load_vehicle_config(toml))
            print(f"\n== world {world}, seed {seed}: {args.runs} simulated runs in gear "
                  f"{args.gear}, CAN latency {args.latency_ms} ms added")
            print(f"{'figure':<20} {'median |.|':>12} {'worst |.|':>12} {'goal':>10}  met")
            for r in summary(pooled).itertuples():
                print(f"{r.figure:<20} {r.median_abs:12.4g} {r.worst_abs:12.4g} {r.goal:10.3g}  "
                      f"{'yes' if r.met else 'NO'}")
            for key, label in (("fz_abs_std_rel", "ABS-band load std (rel)"),
                               ("fz_abs_std_instantaneous_rel",
                                "  ... with the instantaneous transfer"),
                               ("fb_rel", "braking force per wheel (rel)"),
                               ("sum_fb_rel", "sum of braking forces vs true (rel)"),
                               ("anti_roll_front_rel", "front anti-roll rate from rim (rel)"),
                               ("slip_opt_pooled_abs", "pooled slip_opt per wheel+strategy")):
                print(f"{label:<40} {_figure(pooled, key)}")
            print("stated interval               coverage   stated/of")
            for r in coverage(pooled).itertuples():
                print(f"  {r.interval:<27} {r.coverage:8.2f}   {r.stated}/{r.of}")
            print(f"slip_opt intervals open on a side: "
                  f"{np.nanmean(pooled['slip_opt_open']):.0%} per run, "
                  f"{np.nanmean(pooled['slip_opt_pooled_open']):.0%} pooled")
            for d in ("rise", "fall"):
                err = np.asarray(pooled[f"lag_{d}_err_s"]) * 1e3
                u = np.asarray(pooled[f"lag_{d}_u_s"]) * 1e3
                print(f"lag {d} error [ms] {np.round(err, 1).tolist()}, stated u [ms] "
                      f"{np.round(u, 1).tolist()}")
            print(f"rise = fall over the campaign: mean rise - fall "
                  f"{pooled['lag_asymmetry_s'][0] * 1e3:+.1f} ms, p = "
                  f"{pooled['lag_asymmetry_p'][0]:.3f} (truth "
                  f"{pooled['lag_asymmetry_true_s'][0] * 1e3:+.1f} ms)")
            true, err = np.asarray(pooled["dlc_steady_true"]), np.abs(pooled["dlc_steady_abs"])
            print(f"steady-driving DLC (0.5-20 Hz std / static load, {true.size} wheels): true "
                  f"{true.min():.3f}-{true.max():.3f}, estimate off by median "
                  f"{np.median(err):.4f}, worst {err.max():.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
