"""CPU time of the nightly's report step for this tree and a baseline revision, same warehouse.

A simulated campaign (the physical simulator, 3 strategies, as ``bench_nightly.py``) is ingested
and processed once; then the step worker's part of the night runs in a fresh process for each
tree in turn, ``--repeat`` times (the trees alternating, so that load from other users of the
machine falls on both): the import of the statistics and report code, the statistics step and
the report step, each timed with ``time.process_time`` (user + system CPU of the process).
Printed: the median and the minimum of each part per tree, and this tree's change.

Beside the time, the two trees' pages are compared: the embedded figures, the run specs and
the run series (decoded from the page's data blocks and compared as parsed JSON and bytes),
and the page's HTML outside those blocks (the generation time and the version masked). Any
difference is listed.

    python benchmarks/bench_report_cpu.py [--runs 40] [--repeat 5] [--baseline-rev main]
                                          [--work DIR]

``--work DIR`` keeps the campaign and the warehouse in DIR and reuses them on the next call.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from baseline_rev import extract_baseline  # benchmarks/, beside this script
from bench_nightly import BUDGET  # a night's part in a fresh process: the step worker's here

PARTS = ("import of statistics and report", "statistics", "report")
BLOCK = re.compile(r'<script type="application/octet-stream" id="(payload-\w+)" '
                   r'data-encoding="deflate-raw\+(base85|base64)"([^>]*)>([^<]*)</script>')
#: what differs between two builds of one page: the time, the version (a baseline extracted
#: with git archive has none)
GENERATED = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC|brake_campaign [0-9][^<\"]*")


def make_campaign(work: Path, n_runs: int) -> tuple[Path, Path]:
    """The simulated campaign and its warehouse below ``work`` (made once, then reused)."""
    done = work / "made.json"
    if done.exists():
        made = json.loads(done.read_text())
        return Path(made["campaign"]), Path(made["warehouse"])
    from brake_campaign.pipeline.campaign import run_campaign
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    truth = simulate_campaign(work / "campaigns", n_runs=n_runs,
                              strategies=("hard", "soft", "wlc"), seed=7)
    warehouse = work / "warehouse"
    run_campaign(truth.campaign_dir, warehouse)
    done.write_text(json.dumps({"campaign": str(truth.campaign_dir),
                                "warehouse": str(warehouse)}))
    return Path(truth.campaign_dir), warehouse


def step_once(campaign: Path, warehouse: Path, reports: Path, env: dict[str, str]
              ) -> dict[str, Any]:
    """One step worker's night in a fresh process: CPU seconds per part and the page."""
    res = subprocess.run([sys.executable, "-c", BUDGET, "step worker", str(campaign),
                          str(warehouse), str(reports)], env=env, capture_output=True,
                         text=True, check=True)
    lines = res.stdout.splitlines()
    cpu = json.loads(next(x for x in lines if x.startswith("BUDGET "))[7:])
    return {"cpu_s": cpu, "page": next(x for x in lines if x.startswith("PAGE "))[5:]}


def page_content(path: Path) -> dict[str, Any]:
    """What a page shows: its figures and run specs (parsed), its series (bytes), its HTML
    outside the data blocks (the generation time and the version masked)."""
    from brake_campaign.report.codec import decode

    html = path.read_text(encoding="utf-8")
    blocks = {m.group(1): decode(m.group(4), m.group(2)) for m in BLOCK.finditer(html)}
    return {"data": json.loads(blocks["payload-data"]), "series": blocks["payload-series"],
            "plotly": blocks["payload-plotly"],
            "html": GENERATED.sub("(time)", BLOCK.sub("(block)", html))}


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Where two parsed JSON values differ (key order aside)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}.{k}: only in one" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{path}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        out = [f"{path}: {len(a)} against {len(b)} items"] if len(a) != len(b) else []
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            out += differences(x, y, f"{path}[{i}]")
        return out
    return [] if a == b and type(a) is type(b) else [f"{path}: {a!r:.60} against {b!r:.60}"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline-rev", default="main")
    ap.add_argument("--work", type=Path, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        campaign, warehouse = make_campaign(work, args.runs)
        trees = {"this tree": dict(os.environ)}
        src = extract_baseline(args.baseline_rev, Path(tmp))
        if src is not None:
            trees[f"baseline {args.baseline_rev}"] = {
                **os.environ, "PYTHONPATH": os.pathsep.join([str(src),
                                                             os.environ.get("PYTHONPATH", "")])}
        cpu: dict[str, dict[str, list[float]]] = {t: {p: [] for p in PARTS} for t in trees}
        pages: dict[str, Path] = {}
        for _ in range(args.repeat):
            for k, (tree, env) in enumerate(trees.items()):
                got = step_once(campaign, warehouse, Path(tmp) / f"reports-{k}", env)
                for name in PARTS:
                    cpu[tree][name].append(got["cpu_s"][name])
                pages[tree] = Path(got["page"])
        print(f"{args.runs}-run simulated campaign, step worker in a fresh process, "
              f"{args.repeat} times per tree, trees alternating; CPU s (process_time), "
              f"median (min); load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores\n")
        print(f"{'part':34s}" + "".join(f"{t:>22s}" for t in trees))
        for name in (*PARTS, "total"):
            row = []
            for tree in trees:
                values = ([sum(v) for v in zip(*cpu[tree].values(), strict=True)]
                          if name == "total" else cpu[tree][name])
                row.append(f"{statistics.median(values):12.3f} ({min(values):6.3f})")
            print(f"{name:34s}" + "".join(f"{r:>22s}" for r in row))
        if len(trees) < 2:
            return
        base_name = next(t for t in trees if t != "this tree")
        mine = statistics.median(cpu["this tree"]["report"])
        base = statistics.median(cpu[base_name]["report"])
        print(f"\nreport step: {mine:.3f} s against {base:.3f} s ({mine / base:.2f}x)")
        a, b = page_content(pages[base_name]), page_content(pages["this tree"])
        found = differences(a["data"], b["data"], "data")
        found += [f"{k} block differs" for k in ("series", "plotly") if a[k] != b[k]]
        found += [f"page HTML: {line[:100]}" for line in difflib.unified_diff(
            a["html"].splitlines(), b["html"].splitlines(), n=0, lineterm="")
            if line[:1] in "+-" and line[:3] not in ("+++", "---")]
        print("pages: " + ("identical figures, run specs, series and HTML" if not found
                           else f"{len(found)} differences:\n  " + "\n  ".join(found[:40])))


if __name__ == "__main__":
    main()
