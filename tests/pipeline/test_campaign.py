"""End to end: an analytic example campaign through ingestion into the warehouse."""

import hashlib
import threading

import numpy as np
import pandas as pd
import pytest

from brake_campaign import open_warehouse
from brake_campaign.cli import main
from brake_campaign.errors import RunFailure
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.pipeline.context import load_context
from brake_campaign.pipeline.ingest_run import ingest_run, sha256_file
from brake_campaign.synthetic.example_campaign import speed_profile, write_example_campaign


def _hashes(root):
    return {p.relative_to(root): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaigns")
    return write_example_campaign(out, n_runs=4, duration_s=8.0, seed=3)


def test_every_channel_lands_on_the_2khz_grid_with_its_truth(example, tmp_path):
    root, truth = example
    result = run_campaign(root, tmp_path / "wh", process=False)
    assert [o.status for o in result.outcomes] == ["ok"] * 4
    wh = open_warehouse(tmp_path / "wh")
    runs = wh.runs.set_index("run_id")
    for run in truth:
        row = runs.loc[run.run_id]
        assert row["ingest_status"] == "ok"
        assert row["rim_clock_offset_s"] == pytest.approx(run.rim_offset_s, abs=0.2e-3)
        sig = wh.signals(run.run_id)
        t = sig.index.to_numpy()
        assert np.allclose(np.diff(t), 0.5e-3)
        # Correvit: scale x truth; CAN wheel speed: truth quantised to 0.01 km/h at 100 Hz
        v = speed_profile(t, run)
        steady = t < run.t_trigger_s
        ratio = sig["speed_correvit_mps"].to_numpy()[steady].mean() / v[steady].mean()
        assert ratio == pytest.approx(run.correvit_scale, rel=1e-3)
        wheel = sig["speed_wheel_fl_mps"].to_numpy()
        ok = np.isfinite(wheel)
        assert np.max(np.abs(wheel[ok] - v[ok])[20:]) < 0.3  # 10 ms hold at 10 m/s^2
        # the rim's Fz, aligned through the sync pulses: its 12 Hz phase follows Autobox time
        fz = sig["fz_rim_fl_n"].to_numpy()
        calm = np.isfinite(fz) & steady & (t > 0.5)
        model = 4700.0 + 150 * np.sin(2 * np.pi * 12 * t[calm])
        assert np.sqrt(np.mean((fz[calm] - model) ** 2)) < 5.0  # 0.1 ms at 12 Hz is 1.1 N
    assert wh.units("r001")["speed_correvit_mps"] == "m/s"
    assert runs["test_day"].nunique() == 1
    assert sorted(runs["run_order"]) == [0, 1, 2, 3]
    assert runs["air_density_kgpm3"].between(1.1, 1.3).all()


def test_bad_runs_are_recorded_and_the_others_go_on(example, tmp_path):
    import shutil

    src, _ = example
    root = tmp_path / src.name
    shutil.copytree(src, root)
    mf4 = root / "runs" / "r002" / "autobox.mf4"
    mf4.write_bytes(mf4.read_bytes()[: mf4.stat().st_size // 2])          # truncated MDF4
    (root / "runs" / "r003" / "rim.csv").write_text("garbage;\n1;2\n")     # garbage rim CSV
    sheet = pd.read_csv(root / "runsheet.csv", dtype=str, keep_default_na=False)
    sheet.loc[3, "strategy"] = "turbo"                                      # unknown strategy
    sheet.to_csv(root / "runsheet.csv", index=False)
    for p in root.rglob("*"):
        if p.is_file():
            p.chmod(0o444)
    before = _hashes(root)
    result = run_campaign(root, tmp_path / "wh", process=False)
    assert _hashes(root) == before
    status = {o.run_id: o.status for o in result.outcomes}
    assert status == {"r001": "ok", "r002": "failed", "r003": "failed", "r004": "failed"}
    errors = {o.run_id: o.error for o in result.outcomes}
    assert "autobox.mf4" in errors["r002"] and "r002" in errors["r002"]
    assert "rim.csv" in errors["r003"]
    assert "turbo" in errors["r004"]
    wh = open_warehouse(tmp_path / "wh")
    assert set(wh.runs["run_id"]) == {"r001", "r002", "r003", "r004"}
    log = wh.ingest_log
    failed = log[log["status"] == "failed"].set_index("run_id")
    assert failed.loc["r002", "file"] == "runs/r002/autobox.mf4"
    assert failed.loc["r003", "file"] == "runs/r003/rim.csv"
    with pytest.raises(Exception, match="no signals"):
        wh.signals("r002")


def test_ingest_command_exits_1_and_names_failed_runs(example, tmp_path, capsys):
    import shutil

    src, _ = example
    root = tmp_path / src.name
    shutil.copytree(src, root)
    (root / "runs" / "r001" / "can.asc").write_bytes(b"")
    code = main(["ingest", str(root), "--warehouse", str(tmp_path / "wh")])
    out = capsys.readouterr().out
    assert code == 1
    assert "FAILED r001" in out and "can.asc" in out
    assert "3 of 4 runs ingested" in out


@pytest.mark.parametrize("size", [0, 999, 1000, 2501])
def test_content_hash_read_in_chunks(tmp_path, size):
    path = tmp_path / "file.bin"
    path.write_bytes(np.random.default_rng(size).integers(0, 256, size, dtype=np.uint8).tobytes())
    expected = hashlib.sha256(path.read_bytes()).hexdigest()
    assert sha256_file(path, chunk_bytes=1000) == sha256_file(path) == expected


def test_failures_are_reported_in_the_order_autobox_rim_can(example, tmp_path):
    import shutil

    src, _ = example
    root = tmp_path / src.name
    shutil.copytree(src, root)
    run = root / "runs" / "r001"
    ctx = load_context(root)

    def failing_file():
        with pytest.raises(RunFailure) as failure:
            ingest_run(ctx, "r001")
        return failure.value.file

    (run / "can.asc").write_bytes(b"")
    assert failing_file() == "runs/r001/can.asc"
    (run / "rim.csv").write_text("garbage;\n1;2\n")
    assert failing_file() == "runs/r001/rim.csv"
    mf4 = run / "autobox.mf4"
    mf4.write_bytes(mf4.read_bytes()[: mf4.stat().st_size // 2])
    assert failing_file() == "runs/r001/autobox.mf4"


def test_an_autobox_recording_cut_short_fails_at_the_autobox_not_the_rim(example, tmp_path):
    import shutil

    from asammdf import MDF

    src, _ = example
    root = tmp_path / src.name
    shutil.copytree(src, root)
    mf4 = root / "runs" / "r002" / "autobox.mf4"
    with MDF(src / "runs" / "r002" / "autobox.mf4") as mdf:  # a recorder stopped after 1 s
        start = float(mdf.get_master(0)[0])
        with mdf.cut(stop=start + 1.0) as short:
            short.save(mf4, overwrite=True)
    with pytest.raises(RunFailure, match=rf"{mf4} \(run r002\): Autobox sync_out: 0 sync "
                                         "pulse edge") as failure:
        ingest_run(load_context(root), "r002")
    assert failure.value.file == "runs/r002/autobox.mf4"  # was runs/r002/rim.csv


def test_a_store_that_fails_fails_its_run_and_the_others_go_on(example, tmp_path, monkeypatch):
    # the signals are stored in a thread while the next run is read: a failed write must
    # still fail its own run, leave none of its data, and not stop the others
    from brake_campaign.errors import WarehouseError
    from brake_campaign.warehouse.writer import WarehouseWriter

    root, _ = example
    write = WarehouseWriter.write_signals
    stored_in = []

    def flaky(self, campaign_id, run_id, time_s, channels):
        stored_in.append(threading.current_thread().name)
        if run_id == "r002":
            raise WarehouseError("disk full (test)")
        return write(self, campaign_id, run_id, time_s, channels)

    monkeypatch.setattr(WarehouseWriter, "write_signals", flaky)
    progress = []
    result = run_campaign(root, tmp_path / "wh", process=True,
                          progress=lambda run_id, status, done, total:
                          progress.append((run_id, status, done, total)))
    assert all(name.startswith("brake-campaign-store") for name in stored_in)
    assert [o.run_id for o in result.outcomes] == ["r001", "r002", "r003", "r004"]
    assert progress == [("r001", "ok", 1, 4), ("r002", "failed", 2, 4), ("r003", "ok", 3, 4),
                        ("r004", "ok", 4, 4)]
    assert "disk full (test)" in result.outcomes[1].error
    wh = open_warehouse(tmp_path / "wh")
    runs = wh.runs.set_index("run_id")
    assert runs.loc["r002", "ingest_status"] == "failed"
    assert (runs.loc[["r001", "r003", "r004"], "ingest_status"] == "ok").all()
    # the processed runs carry their file hashes (computed beside the parse) and the
    # ingest row of the log comes before the process row
    assert runs.loc["r003", "autobox_sha256"] == sha256_file(root / "runs/r003/autobox.mf4")
    log = wh.ingest_log
    assert list(log[log["run_id"] == "r003"]["step"]) == ["ingest", "process"]
    with pytest.raises(Exception, match="no signals"):
        wh.signals("r002")
    writer = WarehouseWriter(tmp_path / "wh")
    assert not writer.derived_path(result.campaign_id, "r002").exists()
    assert len(wh.signals("r004")) > 0


def test_do_run_returns_once_the_signals_are_on_disk(example, tmp_path):
    from brake_campaign.pipeline.campaign import do_run
    from brake_campaign.warehouse.writer import WarehouseWriter

    root, _ = example
    writer = WarehouseWriter(tmp_path / "wh")
    ctx = load_context(root)
    outcome = do_run(ctx, "r001", writer, process=False)
    assert outcome.status == "ok" and [r["step"] for r in outcome.log] == ["ingest"]
    assert writer.signals_path(ctx.campaign_id, "r001").is_file()
    assert outcome.fields["rim_sha256"] == sha256_file(root / "runs/r001/rim.csv")
    assert outcome.log[0]["duration_s"] > 0


def test_a_run_is_read_and_processed_on_one_blas_thread(example, tmp_path, monkeypatch):
    from threadpoolctl import threadpool_info, threadpool_limits

    from brake_campaign.pipeline import process_step, runs

    seen = {}

    def blas_threads(step):
        seen[step] = {lib["num_threads"] for lib in threadpool_info()
                      if lib["user_api"] == "blas"}

    ingest, process = runs.ingest_run, process_step.process_run
    monkeypatch.setattr(runs, "ingest_run",
                        lambda *a, **k: (blas_threads("ingest"), ingest(*a, **k))[1])
    monkeypatch.setattr(process_step, "process_run",
                        lambda *a, **k: (blas_threads("process"), process(*a, **k))[1])
    root, _ = example
    with threadpool_limits(limits=2, user_api="blas"):
        result = run_campaign(root, tmp_path / "wh")
        after = {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}
    assert not result.failed
    assert seen == {"ingest": {1}, "process": {1}}
    assert after == {2}


def test_example_with_sensor_noise_has_no_constant_channel_and_the_same_truth(tmp_path):
    plain_root, plain = write_example_campaign(tmp_path / "plain", n_runs=2, duration_s=6.0,
                                               seed=9)
    noisy_root, noisy = write_example_campaign(tmp_path / "noisy", n_runs=2, duration_s=6.0,
                                               seed=9, sensor_noise=True)
    assert noisy == plain  # the noise has a generator of its own
    result = run_campaign(noisy_root, tmp_path / "wh", process=False)
    assert not result.failed, [o.error for o in result.failed]
    signals = open_warehouse(tmp_path / "wh").signals("r002")
    floats = [c for c in signals.columns if signals[c].dtype.kind == "f"]
    assert [c for c in floats if signals[c].std() == 0] == []
    # the rim turns with the wheel: about distance / 0.305 m of angle by the end of the run
    angle = signals["angle_rim_fl_rad"].dropna()
    assert angle.iloc[-1] - angle.iloc[0] > 100.0
    # the same Correvit and light barrier: the Autobox files differ only in the disc temperature
    plain_result = run_campaign(plain_root, tmp_path / "wh_plain", process=False)
    assert not plain_result.failed
    quiet = open_warehouse(tmp_path / "wh_plain").signals("r002")
    np.testing.assert_array_equal(quiet["speed_correvit_mps"], signals["speed_correvit_mps"])
    assert not np.array_equal(quiet["fy_rim_fl_n"], signals["fy_rim_fl_n"])


def test_finish_run_removes_the_data_of_a_failed_store_only(example, tmp_path):
    from concurrent.futures import Future

    from brake_campaign.errors import WarehouseError
    from brake_campaign.pipeline.runs import RunInFlight, RunOutcome, finish_run
    from brake_campaign.warehouse.writer import WarehouseWriter

    writer = WarehouseWriter(tmp_path / "wh")
    path = writer.signals_path("c1", "r001")

    def in_flight(stored):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"a run's signals")
        return RunInFlight("c1", RunOutcome("r001", "ok", {}), None, stored, 0.0)

    class Interrupted(Future):  # the wait is interrupted (Ctrl-C) while the store still runs
        def result(self, timeout=None):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        finish_run(in_flight(Interrupted()), writer)
    assert path.is_file()  # the store finishes on its own and keeps its file
    failed = Future()
    failed.set_exception(WarehouseError("disk full (test)"))
    with pytest.raises(WarehouseError, match="disk full"):
        finish_run(in_flight(failed), writer)
    assert not path.exists()


def test_low_memory_mode_stores_each_run_before_the_next_is_read(example, tmp_path,
                                                                 monkeypatch):
    """--low-memory: one thread, one run's data at a time, the same warehouse bytes, and a
    store that fails still fails only its run."""
    from brake_campaign.errors import WarehouseError
    from brake_campaign.pipeline import runs as pipeline_runs
    from brake_campaign.warehouse.writer import WarehouseWriter

    root, _ = example
    assert main(["process", str(root), "--warehouse", str(tmp_path / "default"), "-q"]) == 0
    events = []
    read, write = pipeline_runs.ingest_run, WarehouseWriter.write_signals

    def reading(ctx, run_id):
        events.append(("read", run_id, threading.current_thread().name))
        return read(ctx, run_id)

    def storing(self, campaign_id, run_id, time_s, channels):
        events.append(("store", run_id, threading.current_thread().name))
        return write(self, campaign_id, run_id, time_s, channels)

    monkeypatch.setattr(pipeline_runs, "ingest_run", reading)
    monkeypatch.setattr(WarehouseWriter, "write_signals", storing)
    assert main(["process", str(root), "--warehouse", str(tmp_path / "low"), "--low-memory",
                 "-q"]) == 0
    main_thread = threading.main_thread().name
    assert events == [(what, f"r00{i}", main_thread) for i in range(1, 5)
                      for what in ("read", "store")]

    def tables(wh):
        # the ingest log's timings and the origin record's time differ by nature
        return {k: v for k, v in _hashes(wh).items()
                if k.parts[0] not in ("ingest_log", "_campaigns")}

    assert tables(tmp_path / "low") == tables(tmp_path / "default")

    def flaky(self, campaign_id, run_id, time_s, channels):
        if run_id == "r002":
            raise WarehouseError("disk full (test)")
        return write(self, campaign_id, run_id, time_s, channels)

    monkeypatch.setattr(WarehouseWriter, "write_signals", flaky)
    result = run_campaign(root, tmp_path / "flaky", low_memory=True)
    assert [o.status for o in result.outcomes] == ["ok", "failed", "ok", "ok"]
    assert "disk full (test)" in result.outcomes[1].error
    assert not WarehouseWriter(tmp_path / "flaky").signals_path(result.campaign_id,
                                                                "r002").exists()


def test_the_campaign_folder_as_warehouse_is_refused_before_a_byte_is_written(example, tmp_path,
                                                                            capsys):
    import shutil

    src, _ = example
    root = shutil.copytree(src, tmp_path / src.name)
    before = _hashes(root)
    # the tables went into the raw runs/ folder (runs/campaign_id=.../part-0.parquet)
    for warehouse in (root, root / "runs", root / "wh"):
        assert main(["ingest", str(root), "--warehouse", str(warehouse), "-q"]) == 2
        assert "the warehouse is the campaign folder or lies inside it" in capsys.readouterr().err
    assert _hashes(root) == before and not (root / "wh").exists()


def test_ingest_removes_what_a_killed_writer_left(example, tmp_path):
    import os
    import shutil
    import time

    src, _ = example
    root = shutil.copytree(src, tmp_path / src.name)
    wh = tmp_path / "wh"
    assert main(["ingest", str(root), "--warehouse", str(wh), "-q"]) == 0
    part = next(wh.glob("runs/campaign_id=*"))
    stale, fresh = part / ".part-0.parquet.k1ll3d.tmp", part / ".part-0.parquet.wr1t1ng.tmp"
    for path in (stale, fresh):
        path.write_bytes(b"half a table")
    old = time.time() - 3600
    os.utime(stale, (old, old))
    # only the nightly removed them; a warehouse written by ingest and process kept them
    assert main(["ingest", str(root), "--warehouse", str(wh), "-q"]) == 0
    assert not stale.exists() and fresh.exists()  # a young one may be another writer's


def test_samples_outside_the_valid_range_are_flagged_or_fail_the_run(example, tmp_path):
    import shutil

    from brake_campaign.core import schema
    from brake_campaign.errors import SignalError
    from brake_campaign.pipeline.ingest_run import outside_valid_range

    spec = schema.channels()["a_x_body_mps2"]
    # one sample of 1.4e37 gave an infinite corrected onset distance with the run ok
    spike = np.full(2000, -9.0, np.float32)
    spike[700] = 1.4e37
    cleaned, note = outside_valid_range(spike, spec, run_id="r01")
    assert np.isnan(cleaned[700]) and np.isfinite(np.delete(cleaned, 700)).all()
    assert "a_x_body_mps2: 1 of 2000 samples outside its valid range [-30, 30] m/s^2" in note
    same, none = outside_valid_range(np.delete(spike, 700), spec)
    assert none == "" and np.isfinite(same).all()
    # a rim units row in kN: every load 1000 times too large, 6.4e6 N; the run fails at the rim
    src, _ = example
    root = shutil.copytree(src, tmp_path / src.name)
    rim = root / "runs" / "r002" / "rim.csv"
    rim.write_text(rim.read_text(encoding="utf-8").replace("s;N;N;N;", "s;N;N;kN;", 1),
                   encoding="utf-8")
    with pytest.raises(RunFailure, match=r"rim.csv \(run r002, channel fz_rim_fl_n\): "
                                         r"fz_rim_fl_n: \d+ of \d+ samples outside its valid "
                                         r"range .*another unit") as failure:
        ingest_run(load_context(root), "r002")
    assert failure.value.file == "runs/r002/rim.csv"
    with pytest.raises(SignalError):
        outside_valid_range(np.full(10, 6.4e6), schema.channels()["fz_rim_fl_n"])


def test_a_run_sheet_start_hours_off_the_recording_is_flagged(example, tmp_path):
    # a local-time entry 2 h off took the wrong weather without a word
    import shutil

    src, _ = example
    root = shutil.copytree(src, tmp_path / src.name)
    sheet = pd.read_csv(root / "runsheet.csv", dtype=str, keep_default_na=False)
    sheet.loc[1, "start_utc"] = (pd.Timestamp(sheet.loc[1, "start_utc"]) + pd.Timedelta(hours=2)
                                 ).strftime("%Y-%m-%dT%H:%M:%SZ")
    sheet.to_csv(root / "runsheet.csv", index=False)
    ctx = load_context(root)
    shifted = ingest_run(ctx, sheet.loc[1, "run_id"])
    assert [f for f in shifted.qc_flags if f.startswith("start_mismatch")], shifted.qc_flags
    assert any("-2.00 h from the Autobox recording's start" in w for w in shifted.warnings)
    assert not any(f.startswith("start_mismatch") for f in ingest_run(ctx, "r001").qc_flags)
