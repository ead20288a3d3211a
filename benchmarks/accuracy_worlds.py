"""The corrected braking distance in worlds the estimators did not assume, beside the method of a
reference revision (``accuracy_realistic.py --worlds``).

Every world is the realistic simulator with one or two of its sensor ranges fixed
(:class:`~brake_campaign.synthetic.physical.realistic.SensorRanges`, what ``brake-campaign
simulate --sensors FILE`` reads): the Correvit without any height sensitivity, at a data sheet's
bound, at 0.1 % per cm; a light barrier whose beam lies outside the edge fit's prior; a latency
of 8 ms. Each world's campaigns are simulated once, then processed by this checkout's pipeline
(``run_campaign`` with its defaults) and, in a subprocess, by the reference revision's (``git
archive`` of ``--baseline-rev``, as :mod:`baseline_rev` does for the speed benchmarks): the
same files, the same run. Printed per world and method, over all runs of its campaigns: the
median and the worst absolute error of the corrected braking distance, the coverage of its 95 %
interval (``|e| <= 1.96 u``), the median ``|e| / u``, and the strategy artefact: the mean error
of each strategy minus the baseline strategy's over all runs of the world's campaigns (each
campaign runs every strategy equally often, so its shared offsets cancel), the largest in
absolute value with its standard error from the runs' scatter; beside it the largest of the
same difference within one campaign, where four runs per strategy leave ±0.015 m of noise.

The data sheet of the bound world is an input of this benchmark, not a cited figure (no data
sheet of the Correvit could be found): a sensor stated to ±0.2 % over a working distance of
0.2-0.4 m, which bounds the sensitivity by 2 %/m; the world's Correvit sits at the bound's
negative end, and its ``vehicle.toml`` cites the statement. The same world is also processed
with the height correction off, where that bound is what the budget carries (no goal applies to
that line: at the bound's end a uniform bound is its own worst case). The beam world's
``vehicle.toml`` holds a light-barrier calibration of a 5 ± 1.5 mm beam (the processing's former
prior), which its 40 mm light spot contradicts.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign import open_warehouse
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.process import ProcessOptions
from brake_campaign.synthetic.physical.campaign import (
    read_true_signals,
    read_truth,
    simulate_campaign,
)
from brake_campaign.synthetic.physical.realistic import SensorRanges
from brake_campaign.synthetic.truth import derived_truth

RESPONSE = "braking_distance_corrected_m"
U_COLUMN = "braking_distance_corrected_uncertainty_m"
#: the goals of every world (issue: done when)
GOALS = {"median_m": 0.05, "worst_m": 0.15, "coverage": 0.90, "ratio": (0.35, 1.0),
         "artefact_m": 0.03}
#: the bound world's data sheet, an input of this benchmark (module docstring)
DATASHEET_TOML = """[correvit_datasheet]
title = "hypothetical Correvit data sheet (an input of the benchmark, not a cited document)"
figure = "accuracy over the working distance"
accuracy_rel = 0.002
working_distance_m = [0.2, 0.4]
"""
BOUND_PER_M = 2 * 0.002 / 0.2
#: the beam world's light-barrier calibration, an input of this benchmark: a 5 ± 1.5 mm beam
#: and a 0.2 ± 0.06 ms front end (the processing's former priors), against a 40 mm light spot
CALIBRATION_TOML = """[light_barrier_calibration]
beam_width_m = 0.005
beam_width_u_m = 0.0015
tau_s = 0.0002
tau_u_s = 0.00006
date = "2026-05-12"
procedure = "an input of the benchmark: a calibration the light barrier does not follow"
"""


@dataclass(frozen=True)
class World:
    """One world: its name, its sensor ranges and the text of its vehicle.toml (or none)."""

    name: str
    ranges: SensorRanges
    vehicle_toml: str = ""


def worlds() -> list[World]:
    base = SensorRanges()
    fixed = {"height 0": {"correvit_height_per_m": (0.0, 0.0)},
             "height at the data-sheet bound": {"correvit_height_per_m": (-BOUND_PER_M,
                                                                          -BOUND_PER_M)},
             "height 0.1 %/cm": {"correvit_height_per_m": (0.10, 0.10)},
             "beam 40 mm against a 5 mm calibration": {"lb_beam_width_m": (0.040, 0.040)},
             "latency 8 ms": {"correvit_latency_s": (0.008, 0.008)}}
    toml = {"height at the data-sheet bound": DATASHEET_TOML,
            "beam 40 mm against a 5 mm calibration": CALIBRATION_TOML}
    return [World(name, dataclasses.replace(base, **changes), toml.get(name, ""))
            for name, changes in fixed.items()]


def baseline_runs(src: Path, campaign_dir: Path, wh_root: Path, campaign_id: str
                  ) -> pd.DataFrame:
    """The reference revision's runs table of the campaign, processed in a subprocess (from a
    copy without the vehicle.toml tables it does not know)."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    copy = wh_root.parent / "reference_campaign" / campaign_dir.name
    shutil.copytree(campaign_dir, copy, ignore=shutil.ignore_patterns("vehicle.toml"))
    code = ("import sys; from brake_campaign.pipeline.campaign import run_campaign; "
            "run_campaign(sys.argv[1], sys.argv[2])")
    subprocess.run([sys.executable, "-c", code, str(copy), str(wh_root)], check=True,
                   env=env, capture_output=True)
    shutil.rmtree(copy.parent)
    return pd.read_parquet(wh_root / "runs" / f"campaign_id={campaign_id}" / "part-0.parquet")


def errors(runs: pd.DataFrame, truth: pd.DataFrame, true_values: dict[str, float]
           ) -> pd.DataFrame:
    """Per run: the corrected distance's error and standard uncertainty, and the strategy."""
    runs = runs[runs["process_status"] == "ok"].set_index("run_id")
    rows = []
    for run_id, t in truth.iterrows():
        if run_id not in runs.index:
            continue
        m = runs.loc[run_id]
        rows.append({"run_id": run_id, "campaign_id": t["campaign_id"],
                     "strategy": t["strategy"],
                     "e": float(m[RESPONSE]) - true_values[run_id],
                     "u": float(m.get(U_COLUMN, math.nan))})
    return pd.DataFrame(rows)


def summary(e: pd.DataFrame, baseline_strategy: str) -> dict[str, float]:
    ok = np.isfinite(e["e"]) & np.isfinite(e["u"]) & (e["u"] > 0)
    err, u = e["e"][ok].to_numpy(), e["u"][ok].to_numpy()
    sel = e[ok]
    per_campaign = 0.0
    for _, camp in sel.groupby("campaign_id"):
        means = camp.groupby("strategy")["e"].mean()
        if baseline_strategy in means:
            diffs = (means - means[baseline_strategy]).drop(baseline_strategy)
            if len(diffs):
                per_campaign = max(per_campaign, float(diffs.abs().max()))
    # over all campaigns, each run's error from its campaign's mean (the shared offsets out)
    within = sel["e"] - sel.groupby("campaign_id")["e"].transform("mean")
    artefact, artefact_se = 0.0, 0.0
    base = within[sel["strategy"] == baseline_strategy]
    for s, group in within.groupby(sel["strategy"]):
        if s == baseline_strategy or not len(base):
            continue
        d = float(group.mean() - base.mean())
        if abs(d) >= artefact:
            artefact = abs(d)
            artefact_se = math.sqrt(group.var() / len(group) + base.var() / len(base))
    return {"n": int(ok.sum()), "missing": int((~ok).sum()),
            "median_m": float(np.median(np.abs(err))), "worst_m": float(np.max(np.abs(err))),
            "mean_m": float(np.mean(err)),
            "coverage": float(np.mean(np.abs(err) <= 1.96 * u)),
            "ratio": float(np.median(np.abs(err) / u)), "median_u_m": float(np.median(u)),
            "artefact_m": artefact, "artefact_se_m": artefact_se,
            "artefact_campaign_m": per_campaign}


def misses(s: dict[str, float]) -> list[str]:
    out = []
    if not s["median_m"] <= GOALS["median_m"]:
        out.append(f"median {s['median_m']:.3f} m")
    if not s["worst_m"] <= GOALS["worst_m"]:
        out.append(f"worst {s['worst_m']:.3f} m")
    if not s["coverage"] >= GOALS["coverage"]:
        out.append(f"coverage {s['coverage']:.2f}")
    lo, hi = GOALS["ratio"]
    if not lo <= s["ratio"] <= hi:
        out.append(f"median |e|/u {s['ratio']:.2f}")
    if not s["artefact_m"] <= GOALS["artefact_m"]:
        out.append(f"artefact {s['artefact_m']:.3f} m")
    if s["missing"]:
        out.append(f"{s['missing']} runs without an interval")
    return out


def run_worlds(work: Path, *, campaigns: int, runs: int, seed: int, baseline_src: Path | None,
               only: str = "", log=print) -> int:
    """Every world (whose name contains ``only``), this checkout's method beside the
    reference's; exit status 1 on a miss."""
    failures: list[str] = []
    rows = []
    for world in (w for w in worlds() if only in w.name):
        per_method: dict[str, list[pd.DataFrame]] = {"this": [], "reference": []}
        if "bound" in world.name:
            per_method["this, correction off"] = []
        latency, height = [], []
        for i in range(campaigns):
            root = work / world.name.replace(" ", "_").replace("%", "pct").replace("/", "_") \
                / f"c{i}"
            sim = simulate_campaign(root / "campaigns", n_runs=runs, seed=seed + i, days=2,
                                    bad_run_share=0.0, violation_share=0.0, write_frf=False,
                                    sensor_ranges=world.ranges)
            if world.vehicle_toml:
                (sim.campaign_dir / "vehicle.toml").write_text(world.vehicle_toml)
            truth = read_truth(root / "campaigns", sim.campaign_id).set_index("run_id")
            true = {r: derived_truth(read_true_signals(root / "campaigns", sim.campaign_id, r),
                                     t.to_dict(), nominal_speed_mps=float(
                                         t["nominal_speed_mps"]))[RESPONSE]
                    for r, t in truth.iterrows()}
            run_campaign(sim.campaign_dir, root / "wh")
            mine = open_warehouse(root / "wh").runs_of(sim.campaign_id)
            per_method["this"].append(errors(mine, truth, true))
            latency.append((float(truth["sensor_correvit_latency_s"].iloc[0]),
                            float(mine["correvit_latency_s"].iloc[0]),
                            float(mine["correvit_latency_u_s"].iloc[0])))
            height.append((float(truth["sensor_correvit_height_per_m"].iloc[0]),
                           float(mine["correvit_height_per_m"].iloc[0]),
                           float(mine["correvit_height_u_per_m"].iloc[0])))
            if "bound" in world.name:
                run_campaign(sim.campaign_dir, root / "wh_off", process_options=ProcessOptions(
                    correvit_height_correction=False))
                off = open_warehouse(root / "wh_off").runs_of(sim.campaign_id)
                per_method["this, correction off"].append(errors(off, truth, true))
            if baseline_src is not None:
                ref = baseline_runs(baseline_src, sim.campaign_dir, root / "wh_ref",
                                    sim.campaign_id)
                per_method["reference"].append(errors(ref, truth, true))
            log(f"  {world.name}: campaign {i + 1}/{campaigns} done", file=sys.stderr)
        print(f"\n{world.name} ({campaigns} campaigns x {runs} runs, seeds {seed}.."
              f"{seed + campaigns - 1})")
        for lbl, vals, scale, unit in (("latency", latency, 1e3, "ms"),
                                       ("height sensitivity", height, 100.0, "%/m")):
            print(f"  {lbl} [{unit}] true / estimated +- u: " + "; ".join(
                f"{a * scale:.3g} / {b * scale:.3g} +- {c * scale:.2g}" for a, b, c in vals))
        for method, parts in per_method.items():
            if not parts:
                continue
            s = summary(pd.concat(parts, ignore_index=True), "hard")
            missed = misses(s)
            rows.append({"world": world.name, "method": method, **s})
            print(f"  {method:22s} n {s['n']:3d}  median |e| {s['median_m']:.3f}  worst "
                  f"{s['worst_m']:.3f}  mean {s['mean_m']:+.3f}  coverage {s['coverage']:.2f}  "
                  f"median |e|/u {s['ratio']:.2f}  median u {s['median_u_m']:.3f}  artefact "
                  f"{s['artefact_m']:.3f} +- {s['artefact_se_m']:.3f} (in one campaign "
                  f"{s['artefact_campaign_m']:.3f}) [m]" + (f"  MISSED: {', '.join(missed)}"
                                                  if missed and method == "this" else ""))
            if method == "this" and missed:
                failures.append(f"{world.name}, {method}: {', '.join(missed)}")
    print("\nall goals met" if not failures else "\nMISSED:\n  " + "\n  ".join(failures))
    return 1 if failures else 0
