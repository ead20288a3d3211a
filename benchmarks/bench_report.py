"""Size and Chromium load time of the campaign report for a 40-run and a 200-run campaign.

Builds each report from a warehouse, then opens it in headless Debian Chromium (Playwright)
and times, from navigation to the ``load`` event, until every top-level figure is drawn.
The reference in the same run is a page holding only plotly.js, whose parsing is the floor
of any self-contained plotly page. Targets (issue 6): under 15 MB and under 5 s for 200 runs.

    python benchmarks/bench_report.py [--runs 40 200] [--source sim|fake] [--repeat 3]

``--source sim`` (default) simulates the campaigns with the physical model and runs the
real ingest and processing; ``--source fake`` writes a fake warehouse of the same shape
(``tests/report_fakes.py``), much faster to make.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import plotly.offline

from brake_campaign.report import build_campaign_report

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ALL_DRAWN = """() => { const m = document.getElementById('report');
  if (!m) return true;
  const n = Array.from(document.querySelectorAll('.plotly-graph-div'))
    .filter(d => !d.closest('details.run') && d.querySelector('svg.main-svg')).length;
  return n >= +m.dataset.figureCount; }"""
SIZE_TARGET_MB = 15.0
LOAD_TARGET_S = 5.0


def make_warehouse(root: Path, n_runs: int, source: str, seed: int) -> str:
    """Write a campaign of ``n_runs`` into the warehouse at ``root``; return its id."""
    if source == "fake":
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from report_fakes import write_fake_campaign

        return write_fake_campaign(root, f"fake-{n_runs}", n_runs=n_runs, seed=seed,
                                   duration_s=12.0).campaign_id
    from brake_campaign.pipeline.campaign import run_campaign
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    truth = simulate_campaign(root.parent / f"campaigns-{n_runs}", n_runs=n_runs, seed=seed,
                              bad_run_share=0.05, days=2 if n_runs > 100 else 1)
    return run_campaign(truth.campaign_dir, root).campaign_id


def load_times(browser, path: Path, repeat: int) -> list[float]:
    """Seconds from navigation until load and every top-level figure drawn, per repetition."""
    out = []
    for _ in range(repeat):
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda e, errors=errors: errors.append(str(e)))
        t0 = time.perf_counter()
        page.goto(path.as_uri(), wait_until="load", timeout=120_000)
        page.wait_for_function(ALL_DRAWN, timeout=120_000)
        out.append(time.perf_counter() - t0)
        if errors:
            raise RuntimeError(f"{path}: page errors {errors}")
        page.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, nargs="+", default=[40, 200])
    ap.add_argument("--source", choices=("sim", "fake"), default="sim")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--keep", type=Path, default=None, help="copy the reports to this folder")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        tmp_path = Path(tmp)
        ref = tmp_path / "plotly_only.html"
        ref.write_text("<!DOCTYPE html><html><head><script>" + plotly.offline.get_plotlyjs()
                       + "</script></head><body>reference</body></html>", encoding="utf-8")
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        load_times(browser, ref, 1)  # warm the browser up
        rows = []
        for n in args.runs:
            wh = tmp_path / f"wh-{n}"
            t0 = time.perf_counter()
            campaign_id = make_warehouse(wh, n, args.source, args.seed)
            t1 = time.perf_counter()
            out = (args.keep or tmp_path) / f"report-{n}.html"
            info = build_campaign_report(wh, campaign_id, out)
            t2 = time.perf_counter()
            ref_s = statistics.median(load_times(browser, ref, args.repeat))
            rep_s = load_times(browser, info.path, args.repeat)
            rows.append((n, info, t1 - t0, t2 - t1, ref_s, rep_s))
        browser.close()
    print(f"source: {args.source}; Chromium {CHROMIUM}; {args.repeat} loads each "
          f"(median, max)\n")
    print(f"{'runs':>5s} {'size MB':>8s} {'figures':>8s} {'run figs':>8s} {'warehouse s':>11s} "
          f"{'build s':>8s} {'plotly.js only s':>16s} {'report load s':>18s}  targets")
    for n, info, make_s, build_s, ref_s, rep_s in rows:
        mb = info.size_bytes / 1e6
        med, worst = statistics.median(rep_s), max(rep_s)
        ok = "ok" if mb < SIZE_TARGET_MB and worst < LOAD_TARGET_S else "MISSED"
        print(f"{n:5d} {mb:8.2f} {info.figure_count:8d} {info.run_figure_count:8d} "
              f"{make_s:11.1f} {build_s:8.1f} {ref_s:16.2f} {med:9.2f} ({worst:5.2f})  "
              f"< {SIZE_TARGET_MB:g} MB, < {LOAD_TARGET_S:g} s: {ok}")


if __name__ == "__main__":
    main()
