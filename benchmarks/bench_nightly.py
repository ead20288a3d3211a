"""The nightly batch: end-to-end throughput with 1 and 2 workers, and a night with nothing new.

Throughput: a campaign of ``--runs`` runs (default 100) from the physical simulator
(``brake_campaign.synthetic.physical``; ``--source analytic`` uses the fast analytic campaign
instead) goes through ``run_nightly`` into a fresh warehouse, ingest, process, statistics and
report, once with ``--jobs 1`` and once with ``--jobs 2``. Figures: wall time, raw samples per
second (every value of the three raw files: Autobox channels, rim columns, decoded CAN signals) and
the scaling from 1 to 2 workers. Beside it, in the same process and on the same files, the naive
baseline: asammdf's ``MDF.export("parquet")`` of each Autobox file and a pandas script that computes
the braking metrics from the export (reflector edges, 5 m calibration, braking distance and its
correction, MFDD, VI). The baseline reads only the Autobox file and computes only those metrics: no
rim alignment, CAN, ABS, slip, wheel load, nuisance parameters, QC, statistics or report; its
samples per second count the Autobox values only.

No-op night: ``--noop-runs`` runs (default 500, five analytic campaigns) are processed once
(without the report step, which has nothing to do with the no-op path), then the second
night is timed, in the process (``run_nightly``) and as the command line in a fresh process.

    python benchmarks/bench_nightly.py [--runs 100] [--source sim|analytic] [--repeat 3]
                                       [--noop-runs 500] [--skip-throughput] [--skip-noop]

The machine's other load disturbs the scaling figure most: each worker count is run
``--repeat`` times and the fastest night counts.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd


def _simulated(out: Path, runs: int) -> tuple[Path, str]:
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    truth = simulate_campaign(out, n_runs=runs, strategies=("hard", "soft", "wlc"), seed=7)
    return (Path(truth.campaign_dir),
            "physical simulator (brake_campaign.synthetic.physical), 3 strategies")


def _analytic(out: Path, runs: int, campaign_id: str = "bench_campaign",
              duration_s: float = 7.0) -> tuple[Path, str]:
    from brake_campaign.synthetic.example_campaign import write_example_campaign

    root, _ = write_example_campaign(out, n_runs=runs, duration_s=duration_s, seed=1,
                                     campaign_id=campaign_id)
    return root, f"analytic example campaign ({duration_s:g} s runs), 2 strategies"


def raw_samples(campaign: Path) -> dict[str, int]:
    """Values in the raw files of every run, counted with the project's readers."""
    from brake_campaign.core.channel_map import load_channel_map
    from brake_campaign.ingest.can.frames import read_can_log
    from brake_campaign.ingest.mdf.reader import read_mdf4
    from brake_campaign.ingest.rim_csv.reader import read_rim_csv
    from brake_campaign.pipeline.context import load_context

    ctx = load_context(campaign)
    cmap = load_channel_map("default")
    out = {"autobox": 0, "rim": 0, "can": 0}
    for run in sorted(ctx.layout.clean_run_ids()):
        folder = campaign / "runs" / run
        rec = read_mdf4(folder / "autobox.mf4", cmap)
        out["autobox"] += sum(c.values.size for c in rec.channels.values())
        rim = read_rim_csv(folder / "rim.csv", cmap)
        out["rim"] += sum(c.values.size for c in rim.channels.values())
        can = read_can_log(folder / "can.asc", ctx.dbc, cmap)
        out["can"] += sum(c.values.size for c in can.channels.values())
    return out


def _night(root: Path, warehouse: Path, jobs: int, pipeline: Path | None = None
           ) -> tuple[float, object]:
    """Wall time of a whole night, and its result (``runs_s``: first run out to last in)."""
    from brake_campaign.nightly.batch import run_nightly

    marks: dict[str, float] = {}
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_nightly(
            root, warehouse, jobs=jobs, pipeline=pipeline,
            on_start=lambda n, d: marks.setdefault("start", time.perf_counter()),
            on_run=lambda r: marks.__setitem__("end", time.perf_counter()))
    wall = time.perf_counter() - t0
    result.runs_s = marks.get("end", 0.0) - marks.get("start", 0.0)
    return wall, result


# the naive baseline ---------------------------------------------------------------------

def _crossing(t: np.ndarray, x: np.ndarray, level: float, start: int) -> float:
    """Time at which ``x`` first falls below ``level`` after index ``start`` (interpolated)."""
    i = start + int(np.argmax(x[start:] < level))
    if i == start:
        return float("nan")
    return float(np.interp(level, [x[i], x[i - 1]], [t[i], t[i - 1]]))


def naive_metrics(parquet: Path, raw: dict[str, str], gap_m: float, v_nom_mps: float
                  ) -> dict[str, float]:
    """The braking metrics of one run from asammdf's Parquet export, the plain pandas way."""
    df = pd.read_parquet(parquet)
    t = df.index.to_numpy(dtype=float) if "timestamps" not in df else df["timestamps"].to_numpy()
    v = df[raw["speed_correvit_mps"]].to_numpy(dtype=float) / 3.6  # km/h in the file
    lb = df[raw["light_barrier_v"]].to_numpy(dtype=float) > 2.35
    rising = np.flatnonzero(lb[1:] & ~lb[:-1]) + 1
    if rising.size < 2:
        return {"braking_distance_m": float("nan")}
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    i1, i2 = rising[0], rising[1]
    k = gap_m / (x[i2] - x[i1])
    vc, xc = k * v, k * x
    v0 = vc[i2]
    stop = i2 + int(np.argmax(vc[i2:] < 0.5))
    s = xc[stop] - xc[i2]
    tb, te = _crossing(t, vc, 0.8 * v0, i2), _crossing(t, vc, 0.1 * v0, i2)
    sb, se = np.interp(tb, t, xc), np.interp(te, t, xc)
    seg = slice(i2, stop + 1)
    vi = float(np.sum(0.5 * (vc[seg][1:] ** 2 + vc[seg][:-1] ** 2) * np.diff(t[seg])))
    return {"calibration_factor": k, "initial_speed_mps": v0, "braking_distance_m": s,
            "braking_distance_corrected_m": s * (v_nom_mps / v0) ** 2,
            "mfdd_mps2": ((0.8 * v0) ** 2 - (0.1 * v0) ** 2) / (2 * (se - sb)),
            "velocity_integral_m2ps": vi}


def naive_baseline(campaign: Path, out: Path) -> tuple[float, pd.DataFrame]:
    """Export every Autobox file with asammdf and compute the metrics with pandas."""
    from asammdf import MDF

    from brake_campaign.campaign.layout import discover_campaign
    from brake_campaign.core.channel_map import load_channel_map

    layout = discover_campaign(campaign)
    raw = {c: m.raw_name for c, m in load_channel_map("default").by_canonical("autobox").items()}
    gap, v_nom = layout.config.reflector_gap_m, layout.config.nominal_speed_mps
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    for run_id in layout.clean_run_ids():
        target = out / f"{run_id}.parquet"
        with MDF(campaign / "runs" / run_id / "autobox.mf4") as mdf:
            mdf.export("parquet", filename=target)
        with np.errstate(all="ignore"):  # a run it cannot handle gives NaN, as a script would
            rows.append({"run_id": run_id, **naive_metrics(target, raw, gap, v_nom)})
    return time.perf_counter() - t0, pd.DataFrame(rows)


def throughput(work: Path, runs: int, source: str, repeat: int) -> None:
    root = work / "root"
    maker = _simulated if source == "sim" else _analytic
    t0 = time.perf_counter()
    campaign, what = maker(root, runs)
    print(f"campaign: {runs} runs from the {what}; written in {time.perf_counter() - t0:.1f} s")
    samples = raw_samples(campaign)
    total = sum(samples.values())
    print(f"raw values: {total / 1e6:.1f} M (Autobox {samples['autobox'] / 1e6:.1f} M, "
          f"rim {samples['rim'] / 1e6:.1f} M, CAN {samples['can'] / 1e6:.2f} M)\n")
    # warm up: the fork server's imports and the driver's (statistics, report) happen once
    warm, _ = _analytic(work / "warm_root", 4, campaign_id="warm_up")
    _night(work / "warm_root", work / "warm_wh", 2)
    walls, runs_s = {}, {}
    for jobs in (1, 2):
        tries = [_night(root, work / f"wh{jobs}-{i}", jobs) for i in range(repeat)]
        wall, result = min(tries, key=lambda t: t[0])  # the least disturbed by other load
        walls[jobs], runs_s[jobs] = wall, result.runs_s
        done = sum(r.action == "done" for r in result.runs)
        camp = result.campaigns[0]
        steps = ", ".join(f"{k} {camp.step_seconds.get(k, 0.0):.1f} s" for k in camp.steps)
        print(f"nightly --jobs {jobs}: {wall:7.1f} s  {total / wall / 1e6:6.2f} M values/s  "
              f"{wall / done * 1e3:6.0f} ms/run  ({done} runs, {len(result.failed_runs)} not "
              f"ok; runs {result.runs_s:.1f} s, {total / result.runs_s / 1e6:.2f} M values/s; "
              f"{steps})")
    print(f"scaling 1 -> 2 workers (best of {repeat} each): {walls[1] / walls[2]:.2f}x end to end, "
          f"{runs_s[1] / runs_s[2]:.2f}x for the runs alone")
    base_wall, metrics = naive_baseline(campaign, work / "naive")
    n = len(metrics)
    print(f"naive baseline:    {base_wall:7.1f} s  {samples['autobox'] / base_wall / 1e6:6.2f} M "
          f"Autobox values/s  {base_wall / n * 1e3:6.0f} ms/run  (asammdf export + pandas "
          "metrics, Autobox file only, one process)")
    from brake_campaign import open_warehouse

    ours = open_warehouse(work / "wh1-0").runs.set_index("run_id")
    both = metrics.set_index("run_id").join(
        ours[["braking_distance_m"]].rename(columns=lambda c: f"{c}_nightly"))
    diff = (both["braking_distance_m"] - both["braking_distance_m_nightly"]).abs()
    print(f"braking distance, baseline vs nightly: median |difference| {diff.median():.3f} m "
          f"over {diff.notna().sum()} runs (the baseline has no sub-sample edges, no dropout "
          "bridging, no smoothing)")


def noop(work: Path, runs: int) -> None:
    root = work / "noop_root"
    per = 100
    t0 = time.perf_counter()
    for i in range(max(1, runs // per)):
        _analytic(root, min(per, runs - i * per), campaign_id=f"noop_{i:02d}")
    print(f"\nno-op night: {runs} runs in {max(1, runs // per)} campaign(s) written in "
          f"{time.perf_counter() - t0:.1f} s")
    pipeline = work / "no_report.toml"
    pipeline.write_text('steps = ["ingest", "process", "stats"]\n', encoding="utf-8")
    wh = work / "noop_wh"
    wall, result = _night(root, wh, 2, pipeline)
    ok = sum(r.action == "done" and r.status == "ok" for r in result.runs)
    print(f"first night (ingest, process, stats; 2 workers): {wall:.1f} s, {ok} runs done ok")
    assert ok == runs, [r.error for r in result.runs if r.status != "ok"][:3]
    walls = []
    for _ in range(3):
        wall, result = _night(root, wh, 2, pipeline)
        assert all(r.action == "unchanged" for r in result.runs), "the second night redid runs"
        walls.append(wall)
    print(f"second night, nothing new, in the process: best {min(walls):.2f} s of 3 "
          f"({len(result.runs)} runs checked)")
    cmd = [sys.executable, "-m", "brake_campaign.cli", "nightly", str(root), "--warehouse",
           str(wh), "--pipeline", str(pipeline)]
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    print(f"second night, nothing new, the command in a fresh process: best {min(walls):.2f} s "
          "of 3 (interpreter start and imports included)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--source", choices=("sim", "analytic"), default="sim")
    parser.add_argument("--noop-runs", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=3,
                        help="nights per worker count; the fastest counts (default: 3)")
    parser.add_argument("--skip-throughput", action="store_true")
    parser.add_argument("--skip-noop", action="store_true")
    args = parser.parse_args()
    print(f"cpus available: {len(os.sched_getaffinity(0))}, load average "
          f"{os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="bench_nightly_") as tmp:
        work = Path(tmp)
        if not args.skip_throughput:
            throughput(work, args.runs, args.source, args.repeat)
        if not args.skip_noop:
            noop(work, args.noop_runs)


if __name__ == "__main__":
    main()
