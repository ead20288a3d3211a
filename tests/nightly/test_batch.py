"""The nightly batch end to end: incremental, quarantining bad runs, plain Parquet."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from brake_campaign import open_warehouse
from brake_campaign.cli import main
from brake_campaign.nightly.batch import run_nightly
from helpers import REPO_ROOT
from nightly_helpers import (
    copy_root,
    example_root,
    make_bad_campaign,
    raw_hashes,
)


def _done(result, campaign_id=None):
    return sorted(r.run_id for r in result.runs if r.action == "done"
                  and (campaign_id is None or r.campaign_id == campaign_id))


def _files(warehouse: Path) -> dict[str, int]:
    """Every file below the warehouse with its mtime, but the night's summary and log."""
    return {str(p.relative_to(warehouse)): p.stat().st_mtime_ns
            for p in warehouse.rglob("*") if p.is_file() and "summaries" not in p.parts
            and "logs" not in p.parts and p.name != "last-summary.json"}


@pytest.fixture(scope="module")
def two_campaigns(tmp_path_factory):
    root = tmp_path_factory.mktemp("root")
    example_root(root, n_runs=4, seed=3, campaign_id="camp_a")
    example_root(root, n_runs=4, seed=5, campaign_id="camp_b")
    return root


@pytest.fixture(scope="module")
def no_report(tmp_path_factory):
    """A pipeline without the report step (the report has tests of its own; it is slow)."""
    path = tmp_path_factory.mktemp("pipeline") / "nightly.toml"
    text = (REPO_ROOT / "pipelines" / "nightly.toml").read_text(encoding="utf-8")
    path.write_text(text.replace('steps = ["ingest", "process", "stats", "report"]',
                                 'steps = ["ingest", "process", "stats"]'), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def first_night(two_campaigns, tmp_path_factory, no_report):
    """The two campaigns after one night, kept as a template for the tests to copy."""
    base = tmp_path_factory.mktemp("night1")
    root = copy_root(two_campaigns, base / "root")
    result = run_nightly(root, base / "wh", jobs=2, pipeline=no_report)
    return base, result


@pytest.fixture
def night(first_night, tmp_path, no_report):
    base, _ = first_night
    shutil.copytree(base, tmp_path, dirs_exist_ok=True)

    def again(**kwargs):
        return run_nightly(tmp_path / "root", tmp_path / "wh", pipeline=no_report, **kwargs)

    return tmp_path / "root", tmp_path / "wh", again


@pytest.mark.slow
def test_first_night_does_every_run_and_writes_every_table(first_night):
    base, result = first_night
    assert result.exit_status == 0
    assert _done(result) == ["r001", "r001", "r002", "r002", "r003", "r003", "r004", "r004"]
    wh = open_warehouse(base / "wh")
    assert wh.campaigns == ["camp_a", "camp_b"]
    runs = wh.runs
    assert (runs["ingest_status"] == "ok").all() and (runs["process_status"] == "ok").all()
    assert len(wh.signals("r001", campaign_id="camp_a")) == 14000
    summary = json.loads((base / "wh" / "_nightly" / "last-summary.json").read_text())
    assert summary["exit_status"] == 0 and summary["counts"]["done_ok"] == 8
    log = pd.read_parquet(base / "wh" / "nightly_log")
    assert set(log["status"]) == {"ok"} and (log["duration_s"] > 0).all()


@pytest.mark.slow
def test_second_night_with_nothing_new_writes_nothing(night):
    root, wh, again = night
    before = _files(wh)
    result = again(jobs=2)
    assert result.exit_status == 0
    assert _done(result) == []
    assert {r.action for r in result.runs} == {"unchanged"}
    assert result.executor.startswith("none")
    assert _files(wh) == before
    assert all(set(c.steps.values()) == {"unchanged", "off"} for c in result.campaigns)


@pytest.mark.slow
def test_a_touched_file_is_hashed_again_but_not_redone(night):
    root, wh, again = night
    path = root / "camp_a" / "runs" / "r002" / "rim.csv"
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))
    result = again(jobs=1)
    assert _done(result) == []
    again = again(jobs=1)  # the memo holds the new mtime now
    assert _done(again) == []


@pytest.mark.slow
def test_a_changed_input_file_redoes_exactly_that_run(night, tmp_path):
    root, wh, again = night
    other = example_root(tmp_path / "other", n_runs=2, seed=99, campaign_id="camp_a")
    target = root / "camp_a" / "runs" / "r002" / "can.asc"
    shutil.copyfile(other / "camp_a" / "runs" / "r002" / "can.asc", target)
    signals = wh / "signals" / "campaign_id=camp_a" / "run_id=r001" / "part-0.parquet"
    untouched = signals.stat().st_mtime_ns
    result = again(jobs=1)
    assert _done(result) == ["r002"]
    assert result.exit_status == 0
    assert signals.stat().st_mtime_ns == untouched
    steps = {c.campaign_id: c.steps for c in result.campaigns}
    assert steps["camp_a"]["tables"] == "done" and steps["camp_b"]["tables"] == "unchanged"
    row = open_warehouse(wh).runs_of("camp_a").set_index("run_id").loc["r002"]
    from brake_campaign.nightly.cache import sha256_file

    assert row["can_sha256"] == sha256_file(target)


@pytest.mark.slow
def test_a_changed_campaign_toml_redoes_that_campaign_only(night):
    root, wh, again = night
    toml = root / "camp_b" / "campaign.toml"
    text = toml.read_text(encoding="utf-8")
    toml.write_text(text.replace('site = "Example track"', 'site = "Example track 2"'),
                    encoding="utf-8")
    result = again(jobs=2)
    assert _done(result, "camp_b") == ["r001", "r002", "r003", "r004"]
    assert _done(result, "camp_a") == []


@pytest.mark.slow
def test_a_changed_stats_option_redoes_the_stats_but_no_run(night):
    root, wh, again = night
    (root / "camp_a" / "pipeline.toml").write_text(
        '[stats]\nresponses = ["braking_distance_m"]\n', encoding="utf-8")
    result = again(jobs=1)
    assert _done(result) == []
    steps = {c.campaign_id: c.steps for c in result.campaigns}
    assert steps["camp_a"]["tables"] == "unchanged"
    assert steps["camp_a"]["stats"].startswith("done")
    assert steps["camp_a"]["report"] == "off"  # (this test's pipeline has no report)
    assert set(steps["camp_b"].values()) == {"unchanged", "off"}
    comparisons = pd.read_parquet(wh / "comparisons" / "campaign_id=camp_a")
    assert set(comparisons["response"]) == {"braking_distance_m"}


@pytest.mark.slow
def test_a_changed_per_run_step_redoes_the_runs(night):
    root, wh, again = night
    (root / "camp_b" / "pipeline.toml").write_text('steps = ["ingest"]\n', encoding="utf-8")
    result = again(jobs=2)
    assert _done(result, "camp_b") == ["r001", "r002", "r003", "r004"]
    assert _done(result, "camp_a") == []
    runs = open_warehouse(wh).runs_of("camp_b")
    assert runs["braking_distance_m"].isna().all()  # the column is in the schema, empty
    assert not (wh / "derived" / "campaign_id=camp_b" / "run_id=r001").joinpath(
        "part-0.parquet").exists()
    assert not (wh / "comparisons" / "campaign_id=camp_b").joinpath("part-0.parquet").exists()
    assert {c.campaign_id: c.steps["stats"] for c in result.campaigns}["camp_b"] == "off"


@pytest.mark.slow
def test_a_removed_run_leaves_no_data_behind(night):
    root, wh, again = night
    shutil.rmtree(root / "camp_a" / "runs" / "r004")
    sheet = root / "camp_a" / "runsheet.csv"
    lines = sheet.read_text(encoding="utf-8").splitlines(keepends=True)
    sheet.write_text("".join(line for line in lines if not line.startswith("r004,")),
                     encoding="utf-8")
    result = again(jobs=1)
    assert result.exit_status == 0
    assert _done(result) == []
    assert sorted(open_warehouse(wh).runs_of("camp_a")["run_id"]) == ["r001", "r002", "r003"]
    assert not (wh / "signals" / "campaign_id=camp_a" / "run_id=r004").joinpath(
        "part-0.parquet").exists()


@pytest.mark.slow
def test_duckdb_reads_the_warehouse_as_hive_partitioned_parquet(first_night):
    base, _ = first_night
    wh = (base / "wh").as_posix()
    query = f"""
        SELECT campaign_id, strategy, count(*) AS runs,
               avg(braking_distance_corrected_m) AS mean_distance_m
        FROM read_parquet('{wh}/runs/*/*.parquet', hive_partitioning = true)
        WHERE process_status = 'ok' AND qc_status <> 'fail' AND valid
        GROUP BY campaign_id, strategy ORDER BY campaign_id, strategy"""
    got = duckdb.sql(query).df()
    runs = open_warehouse(base / "wh").runs
    want = (runs.groupby(["campaign_id", "strategy"])["braking_distance_corrected_m"]
            .agg(["count", "mean"]).reset_index())
    assert got["runs"].tolist() == want["count"].tolist()
    assert got["mean_distance_m"].to_numpy() == pytest.approx(want["mean"].to_numpy())
    peak = duckdb.sql(f"""
        SELECT campaign_id, run_id, max(speed_correvit_mps) AS peak_mps
        FROM read_parquet('{wh}/signals/*/*/*.parquet', hive_partitioning = true)
        GROUP BY ALL ORDER BY ALL""").df()
    assert len(peak) == 8 and peak["peak_mps"].between(26.0, 30.0).all()
    state = duckdb.sql(f"""SELECT status, count(*) AS n FROM read_parquet(
        '{wh}/nightly_state/*/*.parquet', hive_partitioning = true) GROUP BY status""").df()
    assert state.to_dict("records") == [{"status": "ok", "n": 8}]


@pytest.fixture(scope="module")
def bad_night(tmp_path_factory):
    base = tmp_path_factory.mktemp("bad")
    campaign, bad = make_bad_campaign(base / "root")
    for p in campaign.rglob("*"):
        if p.is_file():
            p.chmod(0o444)
    before = raw_hashes(base / "root")
    code = main(["nightly", str(base / "root"), "--warehouse", str(base / "wh"), "--jobs", "2"])
    return base, bad, before, code


@pytest.mark.slow
def test_bad_runs_are_quarantined_with_their_reason_and_the_rest_is_done(bad_night, capsys):
    base, bad, before, code = bad_night
    assert code == 1
    assert raw_hashes(base / "root") == before
    wh = open_warehouse(base / "wh")
    runs = wh.runs_of("bad_campaign").set_index("run_id")
    good = ["r001", "r007", "r008"]
    assert (runs.loc[good, "process_status"] == "ok").all()
    assert (runs.loc[good, "qc_status"] != "fail").all()
    state = pd.read_parquet(base / "wh" / "nightly_state").set_index("run_id")
    assert set(state.index) == set(good) | set(bad)
    assert (state.loc[good, "status"] == "ok").all()
    assert (state.loc[list(bad), "status"] == "quarantined").all()
    reasons = state["error"]
    assert "autobox.mf4" in reasons["r002"] and "truncated" in reasons["r002"]
    assert "rim.csv" in reasons["r003"] and "Kistler" in reasons["r003"]
    assert "reflector pulses" in reasons["r004"] and "QC failed" in reasons["r004"]
    assert "turbo" in reasons["r005"] and "campaign.toml" in reasons["r005"]
    assert "already used" in reasons["r006"]
    assert "'..'" in reasons["r..9"]
    for run_id in ("r002", "r003"):  # a run that could not be read keeps no data
        with pytest.raises(Exception, match="no signals"):
            wh.signals(run_id, campaign_id="bad_campaign")
    assert len(wh.signals("r004", campaign_id="bad_campaign"))  # kept for inspection
    assert runs.loc["r007", "remarks"] == '<script>alert("x")</script> & more'
    html = (base / "wh" / "reports" / "bad_campaign.html").read_text(encoding="utf-8")
    assert '<script>alert("x")</script>' not in html


@pytest.mark.slow
def test_every_failed_run_is_named_on_the_console(bad_night, capsys):
    base, bad, before, _ = bad_night
    code = main(["nightly", str(base / "root"), "--warehouse", str(base / "wh"), "--jobs", "1"])
    out = capsys.readouterr().out
    # the quarantined runs are still there, but none failed tonight: a known bad run alerts
    # once (this night exited 1 again, every morning)
    assert code == 0
    for run_id in bad:
        assert f"QUARANTINED bad_campaign/{run_id} (inputs unchanged since" in out
    assert "0 run(s) done" in out and f"{len(bad)} not ok (0 new)" in out
    summary = json.loads(sorted((base / "wh" / "_nightly" / "summaries").glob("*.json"))[-1]
                         .read_text(encoding="utf-8"))
    assert (summary["new_failures"], summary["known_failures"]) == (0, len(bad))
    assert main(["nightly", str(base / "root"), "--warehouse", str(base / "wh"), "--jobs", "1",
                 "--strict"]) == 1
    assert raw_hashes(base / "root") == before


@pytest.mark.slow
def test_a_fixed_quarantined_run_is_retried(bad_night, tmp_path):
    base, _, _, _ = bad_night
    shutil.copytree(base, tmp_path / "copy")
    root, wh = tmp_path / "copy" / "root", tmp_path / "copy" / "wh"
    for p in root.rglob("*"):
        if p.is_file():
            p.chmod(0o644)
    fresh = example_root(tmp_path / "fresh", n_runs=8, seed=11, campaign_id="bad_campaign")
    shutil.copyfile(fresh / "bad_campaign" / "runs" / "r003" / "rim.csv",
                    root / "bad_campaign" / "runs" / "r003" / "rim.csv")
    result = run_nightly(root, wh, jobs=1)
    assert _done(result) == ["r003"]
    assert [r.status for r in result.runs if r.run_id == "r003"] == ["ok"]
    assert result.exit_status == 0  # the other bad runs remain, known and unchanged
    result.strict = True
    assert result.exit_status == 1
    steps = result.campaigns[0].steps
    assert [steps[s].split(":")[0] for s in ("tables", "stats", "report")] == ["done"] * 3
    assert (wh / "reports" / "index.html").is_file()


@pytest.mark.slow
def test_a_campaign_gone_from_the_root_is_kept_in_the_warehouse(night, tmp_path):
    root, wh, again = night
    shutil.move(root / "camp_b", tmp_path / "elsewhere")
    result = again(jobs=1)
    assert result.exit_status == 0
    assert any("not below the root, kept as they are: camp_b" in n for n in result.notes)
    assert open_warehouse(wh).campaigns == ["camp_a", "camp_b"]


@pytest.mark.slow
def test_the_summary_names_every_failed_run_with_its_reason(bad_night):
    base, bad, _, _ = bad_night
    summaries = sorted((base / "wh" / "_nightly" / "summaries").glob("*.json"))
    first = json.loads(summaries[0].read_text())
    assert first["exit_status"] == 1
    failed = {r["run_id"]: r for r in first["runs"] if r["status"] != "ok"}
    assert set(failed) == set(bad)
    assert all(r["error"] and r["action"] == "done" for r in failed.values()), failed
    assert first["counts"]["done_quarantined"] == len(bad)
    assert first["campaigns"][0]["steps"]["tables"] == "done"


@pytest.mark.slow
def test_a_changed_process_option_redoes_exactly_that_campaigns_runs(night):
    root, wh, again = night
    (root / "camp_a" / "pipeline.toml").write_text("[process]\nk_bound_fraction = 0.05\n",
                                                   encoding="utf-8")
    result = again(jobs=2)
    assert _done(result, "camp_a") == ["r001", "r002", "r003", "r004"]
    assert _done(result, "camp_b") == []


def test_two_nights_in_the_same_second_keep_two_summaries():
    from brake_campaign.nightly.batch import _nightly_id

    ids = [_nightly_id() for _ in range(50)]  # well within one second, one process
    assert len(set(ids)) == len(ids)
    stamps = [i.split("Z-")[0] for i in ids]
    assert stamps == sorted(stamps)  # the names sort in the order the nights started


#: a night in a fresh process: the per-run libraries the driver loaded, and each campaign's
#: status and error
DRIVER_PROBE = """
import json, sys, warnings
warnings.simplefilter("ignore")
from brake_campaign.nightly.batch import run_nightly
result = run_nightly(sys.argv[1], sys.argv[2], jobs=1, pipeline=sys.argv[3])
print(json.dumps({
    "loaded": [m for m in ("asammdf", "cantools", "can", "numba", "brake_campaign.process.run",
                           "brake_campaign.ingest.mdf.reader") if m in sys.modules],
    "campaigns": {c.campaign_id: [c.status, c.error] for c in result.campaigns},
    "done": sorted(f"{r.campaign_id}/{r.run_id}" for r in result.runs if r.action == "done")}))
"""


def test_a_campaign_whose_dbc_cannot_be_read_fails_whole_and_the_driver_loads_no_reader(
        tmp_path, no_report):
    import subprocess
    import sys

    root = tmp_path / "root"
    example_root(root, n_runs=2, seed=3, campaign_id="good")
    example_root(root, n_runs=2, seed=5, campaign_id="bad_dbc")
    dbc = next((root / "bad_dbc" / "can").glob("*.dbc"))
    dbc.write_text("BO_ this is not a DBC\n", encoding="utf-8")
    out = subprocess.run([sys.executable, "-c", DRIVER_PROBE, str(root), str(tmp_path / "wh"),
                          str(no_report)], capture_output=True, text=True, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen["loaded"] == []  # the workers read the files; the driver only records
    assert seen["campaigns"]["good"] == ["ok", ""]
    status, error = seen["campaigns"]["bad_dbc"]
    assert status == "failed" and dbc.name in error
    assert seen["done"] == ["good/r001", "good/r002"]  # none of the bad campaign's runs sent
