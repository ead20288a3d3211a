"""The nightly batch: end-to-end throughput with 1 and 2 workers, and a night with nothing new.

Throughput: a campaign of ``--runs`` runs (default 40) from the physical simulator
(``brake_campaign.synthetic.physical``; ``--source analytic`` uses the fast analytic campaign
instead) goes through ``run_nightly`` into a fresh warehouse, ingest, process, statistics and
report. Each night is a fresh process (interpreter start and imports included, as the
command pays them), ``--jobs 1`` and ``--jobs 2`` interleaved, ``--repeat`` times each. The
machine is shared with other work, so each night's CPU time is printed beside its wall time:
the driver's, and that of every process of the night (driver, fork server, run and step
workers: this script makes itself the subreaper of its children, so that the workers'
times reach it even after their parent is gone). Per night also the phases: when the first
run's result was in, the window from the first run's result to the last, and the campaign
steps. From the CPU times follows what no scheduling can beat on the cores the night may use:
``--jobs 2`` takes at least its CPU time divided by the two cores.

The reference in the same run: ``--baseline-rev REV`` (default ``main``; ``none`` to skip)
extracts that revision's ``src`` and shipped data with ``git archive`` and runs the same
nights with it first on ``PYTHONPATH``.

The naive conversion, in the same run and on the same files, interleaved with the nights:
``bench_startup.py``'s naive per-run script in a fresh process (asammdf's
``MDF.export("parquet")`` of the Autobox file, pandas ``read_csv`` + ``to_parquet`` of the rim
export, python-can's ``ASCReader`` with cantools' ``decode_message`` frame by frame into
Parquet; interpreter start and imports included, as for a night). The goal is the nightly's
CPU per run at most 2x the conversion's; both are printed per run, as medians, with the ratio.

Each night's CPU is also split by process role, sampled from ``/proc`` every 0.05 s: the
driver, the fork server, the run workers, the step worker(s) and the resource tracker (a
process that ends between two samples loses its last 0.05 s at most: the remainder of the
night's total, which ``RUSAGE_CHILDREN`` counts exactly, is printed as "not sampled").

Beside it, in the same process and on the same files, the naive metrics: asammdf's
``MDF.export("parquet")`` of each Autobox file and a pandas script that computes the braking
metrics from the export (reflector edges, 5 m calibration, braking distance and its
correction, MFDD, VI). It reads only the Autobox file and computes only those metrics: no rim
alignment, CAN, ABS, slip, wheel load, nuisance parameters, QC, statistics or report; its
samples per second count the Autobox values only, and its braking distances are compared
with the nightly's.

No-op night: ``--noop-runs`` runs (default 500, five analytic campaigns) are processed once
(without the report step, which has nothing to do with the no-op path), then the second
night is timed, in the process (``run_nightly``) and as the command line in a fresh process.

``--campaigns K`` splits the runs over K campaigns (their statistics and reports run side by
side on the step workers); the CPU budget below and the naive baseline are then left out.

CPU budget (one campaign): each process role of a night (the driver, the fork server, the
runs, the step worker) in a fresh process of its own, part by part, and from it the serial
part of a night, the runs' share and the best scaling from 1 to 2 workers that the serial
part allows even with the runs exactly twice as fast.

    python benchmarks/bench_nightly.py [--runs 40] [--campaigns 1] [--source sim|analytic]
                                       [--repeat 3] [--baseline-rev main] [--jobs 1,2]
                                       [--noop-runs 500] [--skip-details]
                                       [--skip-throughput] [--skip-noop]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from baseline_rev import extract_baseline  # benchmarks/, beside this script

NAIVE_SCRIPT = Path(__file__).with_name("bench_startup.py")  # its --naive
CLOCK_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")

PR_SET_CHILD_SUBREAPER = 36

#: one night in a fresh process: marks of its phases and the driver's CPU time, as JSON
NIGHT = """
import json, resource, sys, time, warnings
t0 = time.time()
from brake_campaign.nightly.batch import run_nightly
marks = {}
def on_run(record):
    now = time.time() - t0
    marks.setdefault("first_result", now)
    marks["last_result"] = now
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    result = run_nightly(sys.argv[1], sys.argv[2], jobs=int(sys.argv[3]),
                         on_start=lambda n, d: marks.setdefault("submitted", time.time() - t0),
                         on_run=on_run)
me = resource.getrusage(resource.RUSAGE_SELF)
steps = {}
for camp in result.campaigns:  # summed over the campaigns
    for k, v in camp.step_seconds.items():
        steps[k] = steps.get(k, 0.0) + v
where = sorted({getattr(c, "steps_worker", "") or "driver" for c in result.campaigns})
print("NIGHT " + json.dumps({
    "marks": marks, "driver_cpu": me.ru_utime + me.ru_stime, "exit": result.exit_status,
    "done": sum(r.action == "done" for r in result.runs), "failed": len(result.failed_runs),
    "steps": steps, "steps_worker": ", ".join(where), "start": t0,
    "run_workers": sorted({r.worker for r in result.runs if r.action == "done"})}))
"""


#: the CPU time of one process role of a night, measured part by part in a fresh process
#: (the step worker's: its reports folder a fourth argument, the page's path printed; also
#: ``bench_report_cpu.py``'s)
BUDGET = """
import json, sys, time, warnings
from pathlib import Path
warnings.simplefilter("ignore")
role, campaign, wh = sys.argv[1], Path(sys.argv[2]).resolve(), Path(sys.argv[3])
out = {}
def part(name, fn):
    c = time.process_time()
    value = fn()
    out[name] = time.process_time() - c
    return value
def plan():
    from brake_campaign.nightly.plan import plan_campaign
    from brake_campaign.pipeline.config import load_pipeline
    return plan_campaign(campaign, wh, load_pipeline(None))
if role == "driver":
    part("import of the nightly", lambda: __import__("brake_campaign.nightly.batch"))
    part("plan (hashes, keys)", plan)
    from brake_campaign.pipeline.context import load_context
    part("prepare (campaign context: the ingest code)", lambda: load_context(campaign))
elif role == "fork server":
    part("import of the per-run code and warm-up", lambda: __import__(
        "brake_campaign.nightly.preload"))
elif role == "runs":
    import brake_campaign.nightly.preload
    from brake_campaign.pipeline.campaign import run_campaign
    part("ingest and process, every run", lambda: run_campaign(campaign, wh))
else:
    p = plan()
    def imports():
        import brake_campaign.nightly.report_step, brake_campaign.nightly.stats_step
        import brake_campaign.report
    part("import of statistics and report", imports)
    options = p.pipeline.step_config("stats")
    def stats():
        from brake_campaign.nightly.stats_step import run_stats
        from brake_campaign.warehouse import open_warehouse
        runs = open_warehouse(wh).runs_of(p.campaign_id)
        return run_stats(wh, p.campaign_id, runs, options, p.layout.config.baseline_strategy)
    res = part("statistics", stats)
    reports = Path(sys.argv[4]) if len(sys.argv) > 4 else wh / "reports"
    def report():
        from brake_campaign.nightly.report_step import run_report
        return run_report(wh, p.campaign_id, reports, config=p.layout.config,
                          responses=options["responses"], comparisons=res.comparisons)
    print("PAGE " + str(part("report", report).output))
print("BUDGET " + json.dumps(out))
"""
ROLES = ("driver", "fork server", "runs", "step worker")


def cpu_budget(campaign: Path, warehouse: Path, env: dict[str, str]
               ) -> dict[str, dict[str, float]]:
    """CPU time [s] of each part of a night, per process role, each role in a fresh process
    (the runs' role writes the warehouse the step worker's role reads)."""
    out = {}
    for role in ROLES:
        res = subprocess.run([sys.executable, "-c", BUDGET, role, str(campaign),
                              str(warehouse)], env=env, capture_output=True, text=True,
                             check=True)
        line = next(x for x in res.stdout.splitlines() if x.startswith("BUDGET "))
        out[role] = json.loads(line[7:])
    return out


def _become_subreaper() -> bool:
    """Orphaned descendants (the workers of a finished night) are re-parented to this
    process, which reaps them, so their CPU time counts in ``RUSAGE_CHILDREN``."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _reap_all() -> None:
    while True:
        try:
            os.waitpid(-1, 0)
        except ChildProcessError:
            return


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (from ``/proc``)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def _memory_kib(pid: int) -> dict[str, int] | None:
    """RSS, PSS and private (USS) memory of a process [KiB], from ``smaps_rollup``."""
    try:
        text = Path(f"/proc/{pid}/smaps_rollup").read_text()
    except OSError:
        return None
    fields = {}
    for line in text.splitlines()[1:]:
        key, _, rest = line.partition(":")
        if rest.strip().endswith("kB"):
            fields[key] = int(rest.split()[0])
    return {"rss": fields.get("Rss", 0), "pss": fields.get("Pss", 0),
            "uss": fields.get("Private_Clean", 0) + fields.get("Private_Dirty", 0)}


def _role(pid: int, driver: int) -> str:
    if pid == driver:
        return "driver"
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return "other"
    if b"forkserver" in cmdline:  # the fork server, or a worker forked from it
        try:
            ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            return "other"
        return "fork server" if ppid == driver else "worker"
    if b"resource_tracker" in cmdline:
        return "resource tracker"
    return "worker"


def _cpu_s(pid: int) -> float | None:
    """User + system CPU time [s] of process ``pid`` so far (its own, not its children's)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) * CLOCK_TICK_S


ROLE_ORDER = ("driver", "fork server", "run workers", "step worker", "resource tracker",
              "other")


def _fresh_night(root: Path, warehouse: Path, jobs: int, env: dict[str, str], *,
                 sample_memory: bool = False) -> dict[str, object]:
    """Wall and CPU time [s] of one night in a fresh process, with its phases and its CPU by
    process role (sampled every 0.05 s); with ``sample_memory``, the peak memory [KiB] of
    each of its processes, sampled every 0.2 s."""
    cpu0 = _children_cpu()
    t0 = time.time()
    with tempfile.TemporaryFile("w+") as out_f, tempfile.TemporaryFile("w+") as err_f:
        proc = subprocess.Popen([sys.executable, "-c", NIGHT, str(root), str(warehouse),
                                 str(jobs)], env=env, stdout=out_f, stderr=err_f, text=True)
        peaks: dict[int, dict[str, int]] = {}
        roles: dict[int, str] = {}
        cpu_seen: dict[int, float] = {}
        night_pss = 0
        while proc.poll() is None:
            total = 0
            for pid in _descendants(proc.pid):
                cpu = _cpu_s(pid)
                if cpu is None:
                    continue
                cpu_seen[pid] = max(cpu, cpu_seen.get(pid, 0.0))
                roles.setdefault(pid, _role(pid, proc.pid))
                if sample_memory:
                    mem = _memory_kib(pid)
                    if mem is None:
                        continue
                    top = peaks.setdefault(pid, dict.fromkeys(mem, 0))
                    for k, v in mem.items():
                        top[k] = max(top[k], v)
                    total += mem["pss"]
            night_pss = max(night_pss, total)
            time.sleep(0.2 if sample_memory else 0.05)
        wall = time.time() - t0
        out_f.seek(0)
        err_f.seek(0)
        stdout, stderr = out_f.read(), err_f.read()
    _reap_all()
    if proc.returncode != 0:
        raise RuntimeError(f"night with {jobs} worker(s) failed:\n{stderr[-3000:]}")
    line = next(x for x in stdout.splitlines() if x.startswith("NIGHT "))
    out = json.loads(line[6:])
    out.update(wall=wall, cpu=_children_cpu() - cpu0, python_start=out["start"] - t0)
    run_pids = {int(w.rsplit(":", 1)[1]) for w in out["run_workers"]}
    step_pids = {int(w.rsplit(":", 1)[1]) for w in out["steps_worker"].split(", ")
                 if ":" in w}

    def role_of(pid: int) -> str:
        if pid in run_pids:
            return "run workers"
        if pid in step_pids:
            return "step worker"
        role = roles[pid]
        return role if role in ROLE_ORDER else "other"

    by_role = dict.fromkeys(ROLE_ORDER, 0.0)
    for pid, cpu in cpu_seen.items():
        by_role[role_of(pid)] += cpu
    by_role["not sampled"] = out["cpu"] - sum(by_role.values())
    out["role_cpu"] = by_role
    if sample_memory:
        mem_roles: dict[str, dict[str, int]] = {}
        for pid, top in peaks.items():
            role = {"run workers": "run worker"}.get(role_of(pid), role_of(pid))
            agg = mem_roles.setdefault(role, dict.fromkeys(top, 0))
            for k, v in top.items():
                agg[k] = max(agg[k], v)
        out["memory"] = {"roles": mem_roles, "night_pss_kib": night_pss}
    return out


def _naive_conversion(campaign: Path, out: Path) -> dict[str, float]:
    """Wall and CPU time [s] of the naive conversion of ``campaign`` in a fresh process."""
    shutil.rmtree(out, ignore_errors=True)
    cpu0 = _children_cpu()
    t0 = time.perf_counter()
    subprocess.run([sys.executable, str(NAIVE_SCRIPT), "--naive", str(campaign), str(out)],
                   check=True, capture_output=True)
    wall = time.perf_counter() - t0
    _reap_all()
    return {"wall": wall, "cpu": _children_cpu() - cpu0}


def _baseline_env(rev: str, where: Path) -> dict[str, str] | None:
    """The environment that runs ``rev``'s code (extracted with ``git archive``)."""
    src = extract_baseline(rev, where)
    if src is None:
        return None
    return {**os.environ,
            "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")])}


def _simulated(out: Path, runs: int, index: int = 0) -> tuple[Path, str]:
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    truth = simulate_campaign(out, n_runs=runs, strategies=("hard", "soft", "wlc"),
                              seed=7 + index)
    return (Path(truth.campaign_dir),
            "physical simulator (brake_campaign.synthetic.physical), 3 strategies")


def _analytic(out: Path, runs: int, index: int = 0, campaign_id: str | None = None,
              duration_s: float = 7.0) -> tuple[Path, str]:
    campaign_id = campaign_id or f"bench_campaign_{index}"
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


def _range(values: list[float]) -> str:
    return f"{min(values):6.1f} {statistics.median(values):6.1f} {max(values):6.1f}"


def throughput(work: Path, runs: int, source: str, repeat: int, baseline_rev: str,
               n_campaigns: int = 1, worker_counts: tuple[int, ...] = (1, 2),
               details: bool = True) -> None:
    root = work / "root"
    maker = _simulated if source == "sim" else _analytic
    t0 = time.perf_counter()
    made = [maker(root, runs // n_campaigns, i) for i in range(n_campaigns)]
    campaign, what = made[0]
    print(f"{n_campaigns} campaign(s) of {runs // n_campaigns} runs from the {what}; written "
          f"in {time.perf_counter() - t0:.1f} s")
    counts = [raw_samples(c) for c, _ in made]
    samples = {k: sum(c[k] for c in counts) for k in counts[0]}
    total = sum(samples.values())
    print(f"raw values: {total / 1e6:.1f} M (Autobox {samples['autobox'] / 1e6:.1f} M, "
          f"rim {samples['rim'] / 1e6:.1f} M, CAN {samples['can'] / 1e6:.2f} M)")
    subreaper = _become_subreaper()
    print("CPU of the workers: " + ("counted (this process is their subreaper)" if subreaper
                                    else "NOT counted (prctl unavailable): driver's only"))
    trees = {"this tree": dict(os.environ)}
    base_env = _baseline_env(baseline_rev, work)
    if base_env is not None:
        trees[f"baseline {baseline_rev}"] = base_env
    warm, _ = _analytic(work / "warm_root", 4, campaign_id="warm_up")
    for k, env in enumerate(trees.values()):  # page cache, numba's on-disk cache of each tree
        _fresh_night(warm, work / f"warm_wh{k}", 2, env)
    nights: dict[tuple[str, int], list[dict[str, object]]] = {
        (tree, jobs): [] for tree in trees for jobs in worker_counts}
    naive: list[dict[str, float]] = []
    _naive_conversion(campaign, work / "naive_conversion")  # its page cache, as the nights'
    for i in range(repeat):
        for (tree, jobs), rows in nights.items():
            rows.append(_fresh_night(root, work / f"wh-{tree[:4]}-{jobs}-{i}", jobs,
                                     trees[tree]))
        if n_campaigns == 1:
            naive.append(_naive_conversion(campaign, work / "naive_conversion"))
    print(f"\nnights in fresh processes, jobs {', '.join(map(str, worker_counts))} "
          f"interleaved, {repeat} each (min median max; load average now "
          f"{os.getloadavg()[0]:.1f})")
    print(f"{'':27s} {'wall [s]':>20s} {'CPU all [s]':>20s} {'CPU driver':>20s} "
          f"{'first result':>20s} {'runs window':>20s}")
    for (tree, jobs), rows in nights.items():
        first = [r["marks"]["first_result"] for r in rows]
        window = [r["marks"]["last_result"] - r["marks"]["first_result"] for r in rows]
        print(f"{tree:18s} jobs {jobs}:  {_range([r['wall'] for r in rows])}  "
              f"{_range([r['cpu'] for r in rows])}  {_range([r['driver_cpu'] for r in rows])}  "
              f"{_range(first)}  {_range(window)}")
        steps = {k: statistics.median(r["steps"].get(k, 0.0) for r in rows)
                 for k in ("tables", "stats", "report")}
        done = rows[0]["done"]
        print(f"{'':27s} {done} runs done, {rows[0]['failed']} not ok; median steps: "
              + ", ".join(f"{k} {v:.1f} s" for k, v in steps.items())
              + f" (where: {rows[0]['steps_worker'] or 'driver'})")
        roles = {k: statistics.median(r["role_cpu"][k] for r in rows)
                 for k in rows[0]["role_cpu"]}
        print(f"{'':27s} median CPU by process role [s]: "
              + ", ".join(f"{k} {v:.2f}" for k, v in roles.items() if abs(v) >= 0.005))
    if naive:
        n_runs = next(iter(nights.values()))[0]["done"]
        per_naive = [r["cpu"] / n_runs * 1e3 for r in naive]
        print(f"{'naive conversion':27s}  {_range([r['wall'] for r in naive])}  "
              f"{_range([r['cpu'] for r in naive])}  (asammdf export, pandas read_csv, python-can "
              "+ cantools frame by frame; one fresh process)")
        print(f"\nCPU per run [ms] (a night's CPU over every process / its {n_runs} runs; the "
              "naive conversion's the same way), min median max:")
        print(f"  {'naive conversion':24s} {_range(per_naive)}")
        for (tree, jobs), rows in nights.items():
            per = [r["cpu"] / n_runs * 1e3 for r in rows]
            print(f"  {tree + f', jobs {jobs}':24s} {_range(per)}   "
                  f"{statistics.median(per) / statistics.median(per_naive):.2f}x the naive "
                  "conversion's (medians; goal: at most 2x)")
    if set(worker_counts) >= {1, 2}:
        _scaling(nights, trees)
    if n_campaigns > 1 or not details:
        return  # the budget and the naive metrics are of one campaign
    _budget_memory_naive(work, root, campaign, trees, nights, samples, total)


def _scaling(nights: dict[tuple[str, int], list[dict[str, object]]],
             trees: dict[str, dict[str, str]]) -> None:
    print("\nscaling 1 -> 2 workers, end to end:")
    for tree in trees:
        one, two = nights[(tree, 1)], nights[(tree, 2)]
        med = statistics.median(r["wall"] for r in one) / statistics.median(
            r["wall"] for r in two)
        best = min(r["wall"] for r in one) / min(r["wall"] for r in two)
        cpu2 = statistics.median(r["cpu"] for r in two)
        bound = min(r["wall"] for r in one) / (cpu2 / 2)
        print(f"  {tree:18s}: {med:.2f}x (medians), {best:.2f}x (best of each); jobs 2 needs "
              f"at least its CPU / 2 cores = {cpu2 / 2:.1f} s, so at most {bound:.2f}x against "
              "the best jobs-1 night")
    if len(trees) > 1:
        base = next(t for t in trees if t != "this tree")
        for jobs in (1, 2):
            ratio = statistics.median(r["wall"] for r in nights[(base, jobs)]) / \
                statistics.median(r["wall"] for r in nights[("this tree", jobs)])
            cpu = statistics.median(r["cpu"] for r in nights[(base, jobs)]) / \
                statistics.median(r["cpu"] for r in nights[("this tree", jobs)])
            print(f"  jobs {jobs}: {base} / this tree = {ratio:.2f}x wall, {cpu:.2f}x CPU "
                  "(medians)")


def _budget_memory_naive(work: Path, root: Path, campaign: Path,
                         trees: dict[str, dict[str, str]],
                         nights: dict[tuple[str, int], list[dict[str, object]]],
                         samples: dict[str, int], total: int) -> None:
    print("\nCPU budget of a night's parts, each process role in a fresh process (this tree; "
          "the driver's prepare runs beside the fork server, the step worker's imports "
          "beside the runs):")
    budget = cpu_budget(campaign, work / "budget_wh", trees["this tree"])
    for role, parts in budget.items():
        for name, cpu in parts.items():
            print(f"  {role + ': ' + name:62s} {cpu:6.2f} s")
    drv, runs_cpu = budget["driver"], budget["runs"]["ingest and process, every run"]
    steps = budget["step worker"]
    serial = (drv["import of the nightly"] + drv["plan (hashes, keys)"]
              + max(drv["prepare (campaign context: the ingest code)"],
                    budget["fork server"]["import of the per-run code and warm-up"])
              + steps["statistics"] + steps["report"])
    all_cpu = sum(sum(parts.values()) for parts in budget.values())
    print(f"  on the critical path without the runs: about {serial:.1f} s of CPU; the runs "
          f"{runs_cpu:.1f} s of {all_cpu:.1f} s in all. Even with the runs exactly twice as "
          f"fast on two workers, 1 -> 2 workers gives at most "
          f"{(serial + runs_cpu) / (serial + runs_cpu / 2):.2f}x; idle-machine estimates: "
          f"jobs 1 {serial + runs_cpu:.1f} s, jobs 2 {serial + runs_cpu / 2:.1f} s")

    print("\nmemory of a night with 2 workers, sampled every 0.2 s (peak per process role; PSS "
          "shares a page among the processes that map it, USS is what a process alone holds):")
    print(f"  {'':18s} {'role':16s} {'RSS':>7s} {'PSS':>7s} {'USS':>7s}  [MiB]")
    for tree, env in trees.items():
        night = _fresh_night(root, work / f"mem-{tree[:4]}", 2, env, sample_memory=True)
        mem = night["memory"]
        for role in ("driver", "fork server", "run worker", "step worker"):
            if role in mem["roles"]:
                r = mem["roles"][role]
                print(f"  {tree:18s} {role:16s} {r['rss'] / 1024:7.0f} {r['pss'] / 1024:7.0f} "
                      f"{r['uss'] / 1024:7.0f}")
        print(f"  {tree:18s} {'the whole night':16s} {'':7s} {mem['night_pss_kib'] / 1024:7.0f}"
              "          (peak of the summed PSS)")

    base_wall, metrics = naive_baseline(campaign, work / "naive")
    n = len(metrics)
    jobs = max(j for t, j in nights if t == "this tree")
    best = min(r["wall"] for r in nights[("this tree", jobs)])
    print(f"\nnaive metrics:     {base_wall:7.1f} s  {samples['autobox'] / base_wall / 1e6:6.2f} M "
          f"Autobox values/s  {base_wall / n * 1e3:6.0f} ms/run  (asammdf export + pandas "
          f"metrics, Autobox file only, one process); the nightly with {jobs} worker(s): "
          f"{best:.1f} s at best, {total / best / 1e6:.2f} M values/s")
    from brake_campaign import open_warehouse

    ours = open_warehouse(work / f"wh-this-{jobs}-0").runs.set_index("run_id")
    both = metrics.set_index("run_id").join(
        ours[["braking_distance_m"]].rename(columns=lambda c: f"{c}_nightly"))
    diff = (both["braking_distance_m"] - both["braking_distance_m_nightly"]).abs()
    print(f"braking distance, naive metrics vs nightly: median |difference| {diff.median():.3f} m "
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
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--source", choices=("sim", "analytic"), default="sim")
    parser.add_argument("--campaigns", type=int, default=1,
                        help="split the runs over this many campaigns (default: 1)")
    parser.add_argument("--noop-runs", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=3,
                        help="nights per worker count and tree (default: 3)")
    parser.add_argument("--baseline-rev", default="main",
                        help="revision to time beside this tree ('none': skip)")
    parser.add_argument("--jobs", default="1,2",
                        help="worker counts of the nights, comma-separated (default: 1,2)")
    parser.add_argument("--skip-details", action="store_true",
                        help="no CPU budget by role, memory or naive metrics after the nights")
    parser.add_argument("--skip-throughput", action="store_true")
    parser.add_argument("--skip-noop", action="store_true")
    args = parser.parse_args()
    print(f"cpus available: {len(os.sched_getaffinity(0))}, load average "
          f"{os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="bench_nightly_") as tmp:
        work = Path(tmp)
        if not args.skip_throughput:
            throughput(work, args.runs, args.source, args.repeat, args.baseline_rev,
                       args.campaigns, tuple(int(j) for j in args.jobs.split(",")),
                       details=not args.skip_details)
        if not args.skip_noop and args.noop_runs > 0:   # --noop-runs 0 skips it too
            noop(work, args.noop_runs)


if __name__ == "__main__":
    main()
