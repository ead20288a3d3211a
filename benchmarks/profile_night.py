"""Profile of a night's runs by step: CPU per run [ms] of each step of ingest and processing.

A 40-run campaign of the physical simulator (20 s runs, 3 strategies) is ingested and processed
in one fresh process per tree (``run_campaign`` after the fork server's imports and warm-up,
:mod:`brake_campaign.nightly.preload`), with each step's function wrapped by a CPU timer
(:func:`time.process_time`; a profiler would double the Python-heavy steps): each step's CPU
over the runs, divided by their number, indented under the step that calls it. The trees
run interleaved, ``--repeat`` times each, and the median is printed.

    python benchmarks/profile_night.py [--runs 40] [--repeat 3] [--baseline-rev REV]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_rev import extract_baseline  # noqa: E402

#: the parts of a run, by (module suffix, function): ingest, each processing step, the writes
STEPS = (
    ("brake_campaign.pipeline.ingest_run", "ingest_run", "ingest_run"),
    ("brake_campaign.ingest.mdf.reader", "read_autobox", "  read_autobox"),
    ("brake_campaign.ingest.rim_csv.reader", "read_rim_csv", "  read_rim_csv"),
    ("brake_campaign.ingest.can.frames", "read_can_log", "  read_can_log"),
    ("brake_campaign.align.sync", "align_rim", "  align_rim"),
    ("brake_campaign.pipeline.process_step", "process_signals", "process_signals"),
    ("brake_campaign.pipeline.process_step", "weather_at_start", "  weather_at_start"),
    ("brake_campaign.process.run", "process_run", "  process_run"),
    ("brake_campaign.process.speed.steps", "*_step", "    speed: *"),
    ("brake_campaign.process.wheels.steps", "*_step", "    wheels: *"),
    ("brake_campaign.process.conditions.steps", "*_step", "    conditions: *"),
    ("brake_campaign.process.budget.steps", "*_step", "    budget: *"),
    ("brake_campaign.process.forces.steps", "*_step", "    forces: *"),
    ("brake_campaign.warehouse.writer", "WarehouseWriter.write_derived", "  write_derived"),
    ("brake_campaign.warehouse.campaign_tables", "write_campaign_tables",
     "write_campaign_tables"),
)

PROFILE = """
import importlib, json, shutil, sys, time, types, warnings
from pathlib import Path
warnings.simplefilter("ignore")
import brake_campaign.nightly.preload
from brake_campaign.pipeline.campaign import run_campaign
campaign, wh, steps = Path(sys.argv[1]), Path(sys.argv[2]), json.loads(sys.argv[3])
cpu = {}
def timed(fn, label):
    def wrapper(*args, **kwargs):
        c = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            cpu[label] = cpu.get(label, 0.0) + time.process_time() - c
    return wrapper
wrapped = {}
for module_name, name, label in steps:
    try:
        module = importlib.import_module(module_name)
    except ImportError:
        continue
    if "." in name:                     # a method: wrapped on its class
        cls, meth = name.split(".")
        setattr(getattr(module, cls), meth, timed(getattr(getattr(module, cls), meth), label))
        continue
    for attr, fn in vars(module).items():
        if isinstance(fn, types.FunctionType) and fn.__module__ == module_name and (
                attr == name or (name == "*_step" and attr.endswith("_step"))):
            wrapped[fn] = timed(fn, label.replace("*", attr))
for module in list(sys.modules.values()):
    if getattr(module, "__name__", "").startswith("brake_campaign"):
        for attr, value in list(vars(module).items()):
            if isinstance(value, types.FunctionType) and value in wrapped:
                setattr(module, attr, wrapped[value])
shutil.rmtree(wh, ignore_errors=True)
c = time.process_time()
run_campaign(campaign, wh)
print("PROFILE " + json.dumps({"cpu": time.process_time() - c, "steps": cpu}))
"""


def night(campaign: Path, warehouse: Path, env: dict[str, str]) -> dict:
    """CPU [s] of a night's runs in a fresh process, in all and by step."""
    res = subprocess.run([sys.executable, "-c", PROFILE, str(campaign), str(warehouse),
                          json.dumps(STEPS)], env=env, capture_output=True, text=True,
                         check=True)
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("PROFILE "))
    return json.loads(line[8:])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--baseline-rev", default="none")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        truth = simulate_campaign(work / "campaign", n_runs=args.runs,
                                  strategies=("hard", "soft", "wlc"), seed=7)
        trees = {"this tree": dict(os.environ)}
        base = extract_baseline(args.baseline_rev, work)
        if base is not None:
            trees[args.baseline_rev] = {**os.environ, "PYTHONPATH": str(base)}
        rows: dict[str, list[dict]] = {label: [] for label in trees}
        for _ in range(args.repeat):            # the trees interleaved
            for label, env in trees.items():
                rows[label].append(night(Path(truth.campaign_dir), work / "wh", env))
        labels = list(trees)
        per_run = {lb: {k: statistics.median(r["steps"].get(k, math.nan) for r in rows[lb])
                        / args.runs * 1e3 for k in rows[lb][0]["steps"]} for lb in labels}
        total = {lb: statistics.median(r["cpu"] for r in rows[lb]) / args.runs * 1e3
                 for lb in labels}
        print(f"{args.runs} runs of the physical simulator (20 s, 3 strategies), one process: "
              f"CPU per run [ms] by step, median of {args.repeat} (load average "
              f"{os.getloadavg()[0]:.1f}):")
        print(f"  {'':40s}" + "".join(f"{lb:>14s}" for lb in labels))
        order = [s[2].replace("*", "") for s in STEPS]
        keys = sorted(per_run[labels[0]], key=lambda k: (
            next(i for i, o in enumerate(order) if k.startswith(o)), -per_run[labels[0]][k]))
        for k in keys:
            print(f"  {k:40s}" + "".join(f"{per_run[lb].get(k, math.nan):14.1f}"
                                         for lb in labels))
        print(f"  {'every run, ingest to the warehouse':40s}"
              + "".join(f"{total[lb]:14.1f}" for lb in labels))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
