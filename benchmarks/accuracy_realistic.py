"""Accuracy and uncertainty coverage on simulations with the sensors as they are.

Simulates ``--campaigns`` campaigns of ``--runs`` runs over two test days each (seeds
``--seed``, ``--seed + 1``, ...; realistic sensors: the light barrier's analog front end, the
Correvit's latency, coloured noise and height dependence, the reflector gap's tape, CAN latency,
the rim's front end; every other campaign without a measured rim response), ingests and
processes them with the pipeline's defaults (``run_campaign``), and compares, per compared
response, with the simulator's truth:

* ``today``: the processing as it was (``ProcessOptions.for_ideal_sensors()``: midpoint edges,
  v0 from the Correvit, no latency or height correction, each run's own factor), the same ingested
  signals processed again;
* ``default``: the pipeline's defaults (front-end edges, v0 from the light barrier, height
  correction, the campaign's latency, each run's own factor);
* ``pooled``: the same runs with the factor pooled per test day (``correvit_calibration =
  "test_day"``; the campaign step's :func:`brake_campaign.process.pooling.pool_runs` on the
  same per-run results).

Printed per response and method: the median and the worst absolute error, and the coverage of
the per-run 95 % interval (``|error| <= 1.96 u``); the goals are coverage 0.90-0.99 for every
response and, for the corrected braking distance, a median error <= 0.05 m and a worst <=
0.15 m. Then: the light-barrier edges' errors, the campaign's latency and height sensitivity
against the truth, the budget groups' typical sizes, and the contact-patch wheel load's error
per frequency band (Newton at the wheel, the former 45 Hz default model, the measured
response). With ``--ablations`` each correction is switched off in turn, to show which changed
what. Exit status 1 when a goal is missed.

With ``--worlds`` it runs instead the worlds of :mod:`accuracy_worlds` (no height sensitivity,
a data sheet's bound, 0.1 % per cm, a beam outside the prior, a latency of 8 ms; ``--campaigns``
campaigns of ``--runs`` runs each, 3 of 12 by default there), this checkout's method beside the
reference revision's (``--baseline-rev``, default the last revision before the height
sensitivity was estimated; ``none`` leaves it out).

    python benchmarks/accuracy_realistic.py [--campaigns 5] [--runs 44] [--seed 301]
        [--ablations]
    python benchmarks/accuracy_realistic.py --worlds [--campaigns 3] [--runs 12] [--seed 301]
        [--baseline-rev 9d4c0ec] [--only TEXT]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import signal

from brake_campaign import open_warehouse
from brake_campaign.pipeline.campaign import run_campaign, runsheet_fields
from brake_campaign.pipeline.context import load_context
from brake_campaign.pipeline.process_step import (
    held_constant_windows,
    runsheet_row,
    weather_at_start,
)
from brake_campaign.process import ProcessOptions, process_run
from brake_campaign.process.budget.uncertainty import GROUPS, RESPONSES
from brake_campaign.process.columns import PASSTHROUGH_COLUMNS
from brake_campaign.process.pooling import pool_runs
from brake_campaign.process.wheels.rim_inverse import contact_patch_fz
from brake_campaign.process.wheels.rim_transfer import DEFAULT_MODEL, read_frf_csv
from brake_campaign.synthetic.physical.campaign import (
    read_true_signals,
    read_truth,
    simulate_campaign,
)
from brake_campaign.synthetic.truth import derived_truth

sys.path.insert(0, str(Path(__file__).resolve().parent))
from accuracy_worlds import run_worlds  # noqa: E402  (benchmarks/, beside this script)
from baseline_rev import extract_baseline  # noqa: E402

#: the last revision that corrected every distance with a fixed 0.1 % per cm
REFERENCE_REV = "13a8eac06bf7d4dd05eef3c4439b997e56210c78"

COMPARED = {"braking_distance_corrected_m": ("braking_distance_corrected_uncertainty_m", "m"),
            "velocity_integral_corrected_m2ps": ("velocity_integral_corrected_uncertainty_m2ps",
                                                 "m^2/s"),
            "mfdd_mps2": ("mfdd_uncertainty_mps2", "m/s^2")}
COVERAGE_GOAL = (0.90, 0.99)
DISTANCE_GOAL_M = {"median": 0.05, "worst": 0.15}
BANDS_HZ = ((0.5, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, 20.0), (20.0, 30.0),
            (30.0, 40.0))
ABLATIONS = {
    "without the front-end edge fit": {"light_barrier_frontend": "none"},
    "with v0 from the Correvit": {"initial_speed_method": "correvit"},
    "without the latency correction": {"correvit_latency": "none"},
    "without the height correction": {"correvit_height_correction": False},
}


def reprocess(campaign_dir: Path, wh_root: Path, options: ProcessOptions) -> pd.DataFrame:
    """The campaign's runs table processed again from the warehouse's signals with ``options``
    (as the pipeline's process step and campaign step would), pooled."""
    ctx = load_context(campaign_dir)
    wh = open_warehouse(wh_root)
    sheet = runsheet_fields(ctx).set_index("run_id")
    rows = []
    for run_id in ctx.layout.runs:
        try:
            sig = wh.signals(run_id, campaign_id=ctx.campaign_id).reset_index()
        except (OSError, KeyError):
            continue
        row = runsheet_row(ctx, run_id)
        res = process_run(sig, reflector_gap_m=ctx.config.reflector_gap_m,
                          nominal_speed_mps=ctx.config.nominal_speed_mps, runsheet_row=row,
                          weather=weather_at_start(ctx, row),
                          held_constant=held_constant_windows(ctx),
                          track_heading_deg=ctx.config.track_heading_deg, rim_frf=ctx.rim_frf,
                          options=options)
        metrics = {k: v for k, v in res.metrics.items() if k not in PASSTHROUGH_COLUMNS}
        rows.append({"run_id": run_id, "test_day": sheet.loc[run_id, "test_day"],
                     "ingest_status": "ok", "process_status": "ok", **metrics})
    return pool_runs(pd.DataFrame(rows))


def errors_of(runs: pd.DataFrame, truth: pd.DataFrame, derived: dict[str, dict]) -> pd.DataFrame:
    """Per run: error and standard uncertainty of every compared response, and the rest."""
    rows = []
    runs = runs[runs["process_status"] == "ok"].set_index("run_id")
    for run_id, t in truth.iterrows():
        if run_id not in runs.index:
            continue
        m, d = runs.loc[run_id], derived[run_id]
        row = {"run_id": run_id, "campaign_id": t["campaign_id"]}
        for name, (u_col, _) in COMPARED.items():
            row[name] = float(m[name]) - d[name]
            row[f"{name}_u"] = float(m.get(u_col, math.nan))
        row["braking_distance_m"] = float(m["braking_distance_m"]) - t["braking_distance_m"]
        row["braking_distance_onset_m"] = (float(m.get("braking_distance_onset_m", math.nan))
                                           - d.get("braking_distance_onset_m", math.nan))
        row["initial_speed_mps"] = float(m["initial_speed_mps"]) - t["initial_speed_mps"]
        row["edge_1_s"] = float(m["reflector_edge_1_s"]) - t["t_first_reflector_s"]
        row["edge_2_s"] = float(m["reflector_edge_2_s"]) - t["t_trigger_s"]
        row["edge_2_u_s"] = float(m["reflector_edge_2_u_s"])
        row["factor_used_rel"] = (float(m.get("calibration_factor_used",
                                              m["calibration_factor"]))
                                  * t["correvit_scale_gap"] - 1)
        row["latency_run_s"] = float(m.get("correvit_latency_run_s", math.nan))
        row["latency_run_u_s"] = float(m.get("correvit_latency_run_u_s", math.nan))
        row["latency_s"] = float(m.get("correvit_latency_s", math.nan))
        row["latency_u_s"] = float(m.get("correvit_latency_u_s", math.nan))
        row["latency_true_s"] = t["sensor_correvit_latency_s"]
        for name, unit in RESPONSES.items():
            for g in GROUPS:
                row[f"u_{name}_{g}"] = float(m.get(f"{name}_u_{g}_{unit}", math.nan))
        rows.append(row)
    return pd.DataFrame(rows)


def band_errors(estimate: np.ndarray, truth: np.ndarray, fs: float) -> list[float]:
    """RMS error in each band of :data:`BANDS_HZ` over the true signal's RMS in it [1]."""
    n = truth.size
    w = signal.windows.tukey(n, 0.2)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    e = np.abs(np.fft.rfft((estimate - truth) * w)) ** 2
    s = np.abs(np.fft.rfft((truth - truth.mean()) * w)) ** 2
    out = []
    for lo, hi in BANDS_HZ:
        b = (f >= lo) & (f < hi)
        out.append(float(np.sqrt(e[b].sum() / s[b].sum())) if s[b].sum() > 0 else math.nan)
    return out


def rim_bands(campaign_dir: Path, wh_root: Path, sim_root: Path, cid: str,
              truth: pd.DataFrame, n: int) -> dict[str, list[list[float]]]:
    """Per-band errors of the contact-patch wheel load while braking, first ``n`` runs."""
    wh = open_warehouse(wh_root)
    frf_path = campaign_dir / "transfer" / "rim_fz_frf.csv"
    frf = read_frf_csv(frf_path) if frf_path.is_file() else None
    out: dict[str, list[list[float]]] = {"newton": [], "former default model": [],
                                         "measured response": [], "raw rim": []}
    from brake_campaign.process.wheels.rim_inverse import newton_fz

    o = ProcessOptions()
    for run_id, t in list(truth.iterrows())[:n]:
        sig = wh.signals(run_id, ["fz_rim_fl_n", "a_z_wheel_fl_mps2"], campaign_id=cid)
        time_s = sig.index.to_numpy()
        fs = 1.0 / float(np.median(np.diff(time_s)))
        true = read_true_signals(sim_root, cid, run_id)
        fz_true = np.interp(time_s, true["time_s"], true["fz_contact_fl_n"])
        rim = sig["fz_rim_fl_n"].to_numpy(np.float64)
        a_z = sig["a_z_wheel_fl_mps2"].to_numpy(np.float64)
        sel = (time_s >= t["t_trigger_s"]) & (time_s <= t["t_standstill_s"]) & np.isfinite(rim)
        ests = {"newton": newton_fz(rim, a_z, fs, outboard_mass_kg=o.outboard_mass_kg,
                                    lowpass_hz=o.rim_newton_lowpass_hz)[0],
                "former default model": contact_patch_fz(rim, None, fs, DEFAULT_MODEL)[0],
                "raw rim": rim}
        if frf is not None:
            ests["measured response"] = contact_patch_fz(rim, None, fs, frf)[0]
        for k, e in ests.items():
            ok = sel & np.isfinite(e)
            out[k].append(band_errors(e[ok], fz_true[ok], fs))
    return out


def summary_line(errors: pd.DataFrame, name: str) -> dict[str, float]:
    e = errors[name].to_numpy(np.float64)
    u = errors[f"{name}_u"].to_numpy(np.float64)
    ok = np.isfinite(e)
    cov_ok = ok & np.isfinite(u)
    return {"n": int(ok.sum()), "median": float(np.median(np.abs(e[ok]))),
            "worst": float(np.max(np.abs(e[ok]))), "mean": float(np.mean(e[ok])),
            "coverage": float(np.mean(np.abs(e[cov_ok]) <= 1.96 * u[cov_ok]))
            if cov_ok.any() else math.nan,
            "median_u": float(np.median(u[cov_ok])) if cov_ok.any() else math.nan}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaigns", type=int, default=None, help="default 5, 3 with --worlds")
    ap.add_argument("--runs", type=int, default=None,
                    help="runs per campaign (two test days); default 44, 12 with --worlds")
    ap.add_argument("--seed", type=int, default=301)
    ap.add_argument("--rim-runs", type=int, default=8, help="runs per campaign for Fz bands")
    ap.add_argument("--ablations", action="store_true")
    ap.add_argument("--worlds", action="store_true",
                    help="the worlds of accuracy_worlds.py beside the reference revision")
    ap.add_argument("--only", default="", metavar="TEXT",
                    help="with --worlds: only the worlds whose name contains TEXT")
    ap.add_argument("--baseline-rev", default=REFERENCE_REV,
                    help="the reference revision of --worlds ('none': leave it out)")
    args = ap.parse_args()
    if args.worlds:
        with tempfile.TemporaryDirectory() as tmp:
            src = extract_baseline(args.baseline_rev, Path(tmp))
            return run_worlds(Path(tmp) / "worlds", campaigns=args.campaigns or 3,
                              runs=args.runs or 12, seed=args.seed, baseline_src=src,
                              only=args.only)
    args.campaigns = args.campaigns or 5
    args.runs = args.runs or 44
    t_start = time.perf_counter()
    methods: dict[str, list[pd.DataFrame]] = {"today": [], "default": [], "pooled": []}
    ablated: dict[str, list[pd.DataFrame]] = {k: [] for k in ABLATIONS}
    bands: dict[str, list[list[float]]] = {}
    lat_rows, n_failed = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.campaigns):
            seed = args.seed + i
            root = Path(tmp) / f"c{i}"
            sim = simulate_campaign(root / "campaigns", n_runs=args.runs, seed=seed, days=2,
                                    bad_run_share=0.0, violation_share=0.0,
                                    write_frf=i % 2 == 1)
            wh_root = root / "warehouse"
            res = run_campaign(sim.campaign_dir, wh_root)
            n_failed += len(res.failed)
            truth = read_truth(root / "campaigns", sim.campaign_id).set_index("run_id")
            derived = {r: derived_truth(read_true_signals(root / "campaigns", sim.campaign_id,
                                                          r), t.to_dict(),
                                        nominal_speed_mps=float(t["nominal_speed_mps"]))
                       for r, t in truth.iterrows()}
            runs = open_warehouse(wh_root).runs_of(sim.campaign_id)
            methods["default"].append(errors_of(runs, truth, derived))
            pooled = reprocess(sim.campaign_dir, wh_root,
                               ProcessOptions(correvit_calibration="test_day"))
            methods["pooled"].append(errors_of(pooled, truth, derived))
            today = reprocess(sim.campaign_dir, wh_root, ProcessOptions.for_ideal_sensors())
            methods["today"].append(errors_of(today, truth, derived))
            if args.ablations:
                for label, change in ABLATIONS.items():
                    part = reprocess(sim.campaign_dir, wh_root, ProcessOptions(**change))
                    ablated[label].append(errors_of(part, truth, derived))
            for k, v in rim_bands(sim.campaign_dir, wh_root, root / "campaigns",
                                  sim.campaign_id, truth, args.rim_runs).items():
                bands.setdefault(k, []).extend(v)
            d = methods["default"][-1]
            lat_rows.append({"campaign": sim.campaign_id, "runs": len(d),
                             "true_ms": 1e3 * d["latency_true_s"].iloc[0],
                             "pooled_ms": 1e3 * d["latency_s"].iloc[0],
                             "pooled_u_ms": 1e3 * d["latency_u_s"].iloc[0],
                             "c_true": float(truth["sensor_correvit_height_per_m"].iloc[0]),
                             "c": float(runs["correvit_height_per_m"].iloc[0]),
                             "c_u": float(runs["correvit_height_u_per_m"].iloc[0]),
                             "corr": float(runs["correvit_latency_height_corr"].iloc[0]),
                             "birge": float(runs["correvit_latency_birge"].iloc[0]),
                             "run_sd_ms": 1e3 * (d["latency_run_s"]
                                                 - d["latency_true_s"]).std(),
                             "run_median_u_ms": 1e3 * d["latency_run_u_s"].median()})
            print(f"campaign {i + 1}/{args.campaigns} ({sim.campaign_id}, "
                  f"{'measured rim response' if i % 2 else 'no rim response'}): "
                  f"{time.perf_counter() - t_start:.0f} s", file=sys.stderr)
    err = {k: pd.concat(v, ignore_index=True) for k, v in methods.items()}
    n_runs = len(err["default"])
    print(f"{args.campaigns} campaigns x {args.runs} runs (seeds {args.seed}.."
          f"{args.seed + args.campaigns - 1}, two test days each, realistic sensors): "
          f"{n_runs} runs compared, {n_failed} failed, in {time.perf_counter() - t_start:.0f} s")
    failures = []
    print(f"\n{'response':34s} {'method':8s} {'n':>4s} {'median |e|':>11s} {'worst |e|':>10s} "
          f"{'mean e':>9s} {'median u':>9s} {'coverage':>9s}")
    for name, (_, unit) in COMPARED.items():
        for method, e in err.items():
            s = summary_line(e, name)
            print(f"{name:34s} {method:8s} {s['n']:4d} {s['median']:11.4g} {s['worst']:10.4g} "
                  f"{s['mean']:9.3g} {s['median_u']:9.3g} {s['coverage']:9.3f}  [{unit}]")
            if method == "pooled" or method == "default":
                lo, hi = COVERAGE_GOAL
                if not lo <= s["coverage"] <= hi:
                    failures.append(f"{method} {name}: coverage {s['coverage']:.3f}")
                if name == "braking_distance_corrected_m":
                    if not s["median"] <= DISTANCE_GOAL_M["median"]:
                        failures.append(f"{method} {name}: median {s['median']:.3f} m")
                    if not s["worst"] <= DISTANCE_GOAL_M["worst"]:
                        failures.append(f"{method} {name}: worst {s['worst']:.3f} m")
    print("\nother errors (median |e| / worst |e|):")
    for col, label, scale, unit in (
            ("braking_distance_m", "braking distance from the trigger", 1, "m"),
            ("braking_distance_onset_m", "braking distance from the onset", 1, "m"),
            ("initial_speed_mps", "initial speed", 1, "m/s"),
            ("factor_used_rel", "calibration factor used (relative)", 1, "1"),
            ("edge_1_s", "first reflector edge", 1e6, "us"),
            ("edge_2_s", "trigger edge", 1e6, "us")):
        parts = []
        for method, e in err.items():
            x = np.abs(e[col].to_numpy(np.float64)) * scale
            x = x[np.isfinite(x)]
            parts.append(f"{method} {np.median(x):.3g} / {x.max():.3g}")
        print(f"  {label:38s} [{unit}]: " + "; ".join(parts))
    d = err["default"]
    edges = 1e6 * np.abs(np.concatenate([d["edge_1_s"], d["edge_2_s"]]))
    within = float(np.mean(edges <= 100.0))
    print(f"  light-barrier edges with the front-end fit: {100 * within:.1f} % within 0.1 ms, "
          f"99th percentile {np.percentile(edges, 99):.0f} us, worst {edges.max():.0f} us; "
          f"trigger-edge coverage of its 95 % interval "
          f"{np.mean(np.abs(d['edge_2_s']) <= 1.96 * d['edge_2_u_s']):.3f}")
    lat = pd.DataFrame(lat_rows)
    print("\nCorrevit latency [ms] and height sensitivity [%/m] per campaign: true; the "
          "campaign's joint estimate +- its u; their correlation and Birge ratio; the runs' "
          "latency scatter and median u:")
    for r in lat.itertuples():
        print(f"  {r.campaign}: latency true {r.true_ms:.3f}, estimated {r.pooled_ms:.3f} +- "
              f"{r.pooled_u_ms:.3f} (error {r.pooled_ms - r.true_ms:+.3f}); height true "
              f"{100 * r.c_true:.2f}, estimated {100 * r.c:.2f} +- {100 * r.c_u:.2f}; corr "
              f"{r.corr:+.2f}, Birge {r.birge:.2f}; runs: sd {r.run_sd_ms:.2f}, median u "
              f"{r.run_median_u_ms:.2f}")
    err_ms = (lat["pooled_ms"] - lat["true_ms"]).abs()
    print(f"  latency: worst error {err_ms.max():.3f} ms, |error| <= 1.96 u in "
          f"{int((err_ms <= 1.96 * lat['pooled_u_ms']).sum())} of {len(lat)}; height: "
          f"|error| <= 1.96 u in "
          f"{int(((lat['c'] - lat['c_true']).abs() <= 1.96 * lat['c_u']).sum())} of {len(lat)}")
    print("\nbudget groups, median over the runs (default | pooled):")
    for name, unit in RESPONSES.items():
        cells = []
        for g in GROUPS:
            a = np.nanmedian(err["default"][f"u_{name}_{g}"])
            b = np.nanmedian(err["pooled"][f"u_{name}_{g}"])
            cells.append(f"{g} {a:.3g}|{b:.3g}")
        print(f"  {name} [{unit}]: " + ", ".join(cells))
    print("\ncontact-patch wheel load while braking, RMS error over the true fluctuation's "
          "RMS per band (mean over runs):")
    print("  " + " " * 22 + "".join(f"{lo:g}-{hi:g} Hz".rjust(11) for lo, hi in BANDS_HZ))
    for k, v in bands.items():
        if v:
            print(f"  {k:22s}" + "".join(f"{x:11.3f}" for x in np.nanmean(v, axis=0))
                  + f"   ({len(v)} runs)")
    if args.ablations:
        print("\nablations (default with one correction off): median |e| / worst |e| / "
              "mean e of the corrected distance [m], the MFDD [m/s^2]")
        for label, parts in ablated.items():
            e = pd.concat(parts, ignore_index=True)
            s, m = summary_line(e, "braking_distance_corrected_m"), summary_line(e, "mfdd_mps2")
            print(f"  {label:34s} {s['median']:.4f} / {s['worst']:.4f} / {s['mean']:+.4f};  "
                  f"{m['median']:.4f} / {m['worst']:.4f} / {m['mean']:+.4f}")
    print("\nall goals met" if not failures else "\nMISSED:\n  " + "\n  ".join(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
