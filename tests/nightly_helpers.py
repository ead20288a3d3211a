"""Shared by the nightly tests: warehouse snapshots without wall-clock columns, raw-folder
hashes, and campaigns with bad runs of every kind."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from brake_campaign.core.channel_map import load_channel_map
from brake_campaign.nightly.state import VOLATILE_COLUMNS
from brake_campaign.synthetic.example_campaign import autobox_signals, write_example_campaign
from brake_campaign.synthetic.writers.mdf4 import write_autobox_mdf4

#: Tables compared file by file; the logs are compared by each run's last attempt.
SNAPSHOT_TABLES = ("signals", "derived", "runs", "events", "campaign_qc", "comparisons",
                   "nightly_state", "nightly_steps", "nightly_files")
#: JSON keys inside nightly_state.fields_json that hold wall-clock facts
VOLATILE_FIELDS = ("ingest_seconds", "process_seconds")


def _frame(path: Path, table: str) -> pd.DataFrame:
    df = pq.read_table(path).to_pandas()
    drop = [c for c in VOLATILE_COLUMNS.get(table, ()) if c in df.columns]
    if table == "nightly_steps":
        drop += ["detail_json"]  # the report's info: its generation time and size
    if table == "nightly_files":
        drop += ["mtime_ns"]  # copies of a campaign folder differ in mtime only
    df = df.drop(columns=drop)
    if table == "nightly_state":
        df["fields_json"] = [json.dumps({k: v for k, v in json.loads(t).items()
                                         if k not in VOLATILE_FIELDS}) for t in df["fields_json"]]
    return df.reset_index(drop=True)


def snapshot(warehouse: Path) -> dict[str, object]:
    """Every table of the warehouse as frames without the volatile columns."""
    out: dict[str, object] = {}
    for table in SNAPSHOT_TABLES:
        for path in sorted((warehouse / table).rglob("*.parquet")):
            out[str(path.relative_to(warehouse))] = _frame(path, table)
    for table in ("ingest_log", "nightly_log"):
        # Each part's categories are the values it holds, so parts appended in another
        # order (as the workers finish) concatenate to another dtype: compare the text.
        parts = [pq.read_table(p).to_pandas().assign(part=p.parent.name)
                 .pipe(lambda f: f.astype({c: "string" for c in f.columns
                                           if isinstance(f[c].dtype, pd.CategoricalDtype)}))
                 for p in sorted((warehouse / table).rglob("*.parquet"))]
        if parts:
            log = pd.concat(parts, ignore_index=True)
            last = log.groupby(["part", "run_id"]).tail(1)
            cols = [c for c in ("part", "run_id", "status", "error", "file") if c in last]
            out[table] = last[cols].sort_values(["part", "run_id"]).reset_index(drop=True)
    reports = warehouse / "reports"
    out["reports"] = sorted(p.name for p in reports.glob("*.html")) if reports.is_dir() else []
    return out


def assert_same_warehouse(a: Path, b: Path) -> None:
    sa, sb = snapshot(a), snapshot(b)
    assert sorted(sa) == sorted(sb), (sorted(set(sa) - set(sb)), sorted(set(sb) - set(sa)))
    for key in sa:
        if isinstance(sa[key], pd.DataFrame):
            pd.testing.assert_frame_equal(sa[key], sb[key], obj=key)
        else:
            assert sa[key] == sb[key], key


def raw_hashes(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def example_root(out: Path, *, n_runs: int = 4, seed: int = 3,
                 campaign_id: str = "example_campaign") -> Path:
    """A root folder with one analytic campaign; returns the root."""
    write_example_campaign(out, n_runs=n_runs, duration_s=7.0, seed=seed,
                           campaign_id=campaign_id)
    return out


def copy_root(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def make_bad_campaign(out: Path) -> tuple[Path, dict[str, str]]:
    """An 8-run campaign whose runs r002 ... r006 and one more row are bad in a known way.

    Returns the campaign folder and run id -> what is wrong (the good runs: r001, r007 (its
    remark holds a script tag), r008).
    """
    root, truth = write_example_campaign(out, n_runs=8, duration_s=7.0, seed=11,
                                         campaign_id="bad_campaign")
    runs = root / "runs"
    mf4 = runs / "r002" / "autobox.mf4"
    mf4.write_bytes(mf4.read_bytes()[: mf4.stat().st_size // 2])
    (runs / "r003" / "rim.csv").write_text("garbage;\n1;2\n", encoding="utf-8")
    # r004: the light barrier never sees a reflector
    fs = 2000.0
    t = np.arange(int(7.0 * fs)) / fs
    sig = autobox_signals(truth[3], t, np.random.default_rng(4), 5.0)
    sig["light_barrier_v"] = np.full(t.size, 0.2)
    start = pd.Timestamp("2026-06-03T09:18:00Z").to_pydatetime()
    write_autobox_mdf4(runs / "r004" / "autobox.mf4", t, sig, load_channel_map("default"),
                       start_time_utc=start)
    sheet = pd.read_csv(root / "runsheet.csv", dtype=str, keep_default_na=False)
    sheet.loc[sheet.run_id == "r005", "strategy"] = "turbo"
    sheet.loc[sheet.run_id == "r007", "remarks"] = '<script>alert("x")</script> & more'
    dup = sheet[sheet.run_id == "r006"].copy()
    dotted = sheet[sheet.run_id == "r008"].copy()
    dotted["run_id"] = "r..9"
    sheet = pd.concat([sheet, dup, dotted], ignore_index=True)
    sheet.to_csv(root / "runsheet.csv", index=False)
    bad = {"r002": "truncated MDF4", "r003": "garbage rim CSV", "r004": "missing reflector",
           "r005": "unknown strategy", "r006": "duplicate run id", "r..9": "'..' in run id"}
    return root, bad
