import hashlib
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from brake_campaign.campaign.runsheet import RUNSHEET_COLUMNS
from brake_campaign.campaign.weather import WEATHER_COLUMNS
from brake_campaign.core.channel_map import load_channel_map
from brake_campaign.errors import ConfigError
from brake_campaign.ingest.can.asc import read_asc_frames
from brake_campaign.ingest.mdf.reader import read_mdf4
from brake_campaign.ingest.rim_csv.reader import read_rim_csv
from brake_campaign.pipeline.validate import validate_campaign
from brake_campaign.process.wheels.rim_transfer import DEFAULT_MODEL, read_frf_csv
from brake_campaign.synthetic.physical.campaign import (
    BAD_KINDS,
    SCRIPT_REMARK,
    UNKNOWN_STRATEGY,
    read_true_signals,
    read_truth,
    simulate_campaign,
)
from brake_campaign.synthetic.physical.realistic import SensorRanges
from brake_campaign.synthetic.physical.rim_dynamics import TwoMassRimDynamics
from helpers import REPO_ROOT

CMAP = load_channel_map("default")
RUN_FILES = {"autobox.mf4", "rim.csv", "can.asc"}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """Eight runs: the six bad kinds, one held-constant violation, one clean run."""
    out = tmp_path_factory.mktemp("sim")
    truth = simulate_campaign(out, n_runs=8, seed=11, bad_run_share=0.75,
                              violation_share=0.125)
    return out, truth


@pytest.fixture(scope="module")
def ideal_campaign(tmp_path_factory):
    """Two clean runs with the sensors as the estimators assume them."""
    out = tmp_path_factory.mktemp("sim_ideal")
    truth = simulate_campaign(out, n_runs=2, seed=11, violation_share=0.0, ideal_sensors=True)
    return out, truth


def _digests(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _rising_crossings(t: np.ndarray, v: np.ndarray, level: float) -> np.ndarray:
    i = np.flatnonzero((v[:-1] < level) & (v[1:] >= level))
    return t[i] + (level - v[i]) / (v[i + 1] - v[i]) * (t[i + 1] - t[i])


def test_folder_is_exactly_the_contract(campaign):
    out, truth = campaign
    cdir = truth.campaign_dir
    assert cdir == out / truth.campaign_id
    assert truth.truth_dir == out / "_truth" / truth.campaign_id
    top = {p.relative_to(cdir).as_posix() for p in cdir.rglob("*") if p.is_file()}
    expected = {"campaign.toml", "runsheet.csv", "weather.csv", "can/vehicle.dbc",
                "transfer/rim_fz_frf.csv"}
    expected |= {f"runs/r{i:03d}/{f}" for i in range(1, 9) for f in RUN_FILES}
    assert top == expected
    sheet = pd.read_csv(cdir / "runsheet.csv", keep_default_na=False)
    assert tuple(sheet.columns) == RUNSHEET_COLUMNS
    assert sheet["run_id"].tolist() == [f"r{i:03d}" for i in range(1, 9)]
    weather = pd.read_csv(cdir / "weather.csv")
    assert tuple(weather.columns) == WEATHER_COLUMNS
    rim_head = (cdir / "runs/r001/rim.csv").read_text().splitlines()[:7]
    assert rim_head[0] == "# Kistler RoaDyn export"
    assert rim_head[3] == "# SampleRate_Hz: 2500"
    assert rim_head[5] == "Time;Fx;Fy;Fz;Mx;My;Mz;Angle;Sync"
    assert (cdir / "can/vehicle.dbc").read_bytes() == (
        REPO_ROOT / "data_schema/vehicle.dbc").read_bytes()
    assert not (out / truth.campaign_id / "_truth").exists()


def test_validator_finds_exactly_the_planted_faults(campaign):
    _, truth = campaign
    runs = truth.runs.set_index("bad_kind")
    problems = [p for p in validate_campaign(truth.campaign_dir, deep=True)
                if p.severity == "error"]
    by_run = {p.run_id: p.message for p in problems}
    assert set(by_run) == {runs.loc[k, "run_id"] for k in
                           ("truncated_mdf4", "garbage_rim_csv", "unknown_strategy")}
    assert "truncated" in by_run[runs.loc["truncated_mdf4", "run_id"]]
    assert UNKNOWN_STRATEGY in by_run[runs.loc["unknown_strategy", "run_id"]]


def test_bad_runs_are_bad_in_the_recorded_way(campaign):
    _, truth = campaign
    runs = truth.runs
    assert sorted(runs.loc[runs["bad"], "bad_kind"]) == sorted(BAD_KINDS)
    assert (runs["bad_detail"] != "").tolist() == runs["bad"].tolist()
    sheet = pd.read_csv(truth.campaign_dir / "runsheet.csv", keep_default_na=False)
    by_kind = runs.set_index("bad_kind")
    row = sheet.set_index("run_id")
    assert row.loc[by_kind.loc["script_remark", "run_id"], "remarks"] == SCRIPT_REMARK
    invalid = row.loc[by_kind.loc["invalid_with_remark", "run_id"]]
    assert invalid["valid"] == 0 and invalid["remarks"]
    assert (row["valid"] == 0).sum() == 1
    assert row.loc[by_kind.loc["unknown_strategy", "run_id"], "strategy"] == UNKNOWN_STRATEGY
    # a missing reflector leaves one light-barrier pulse, the others two
    for kind, pulses in [("missing_reflector", 1), ("script_remark", 2)]:
        rid = by_kind.loc[kind, "run_id"]
        rec = read_mdf4(truth.campaign_dir / "runs" / rid / "autobox.mf4", CMAP)
        lb = rec["light_barrier_v"]
        assert len(_rising_crossings(lb.time_s, lb.values, 2.35)) == pulses
        assert by_kind.loc[kind, "light_barrier_pulses"] == pulses


def test_violations_and_bad_runs_are_disjoint(campaign):
    _, truth = campaign
    runs = truth.runs
    assert runs["held_constant_violated"].sum() == 1
    assert not (runs["held_constant_violated"] & runs["bad"]).any()


def test_truth_table_holds_every_field(campaign):
    out, truth = campaign
    runs = read_truth(out, truth.campaign_id)
    pd.testing.assert_frame_equal(runs, truth.runs, check_dtype=False)
    for col in ["run_id", "strategy", "initial_speed_mps", "braking_distance_m",
                "correvit_scale", "rim_clock_offset_s", "rim_clock_drift_ppm",
                "t_first_reflector_s", "t_trigger_s", "tire_temp_degc", "tire_pressure_bar",
                "disc_temp_start_degc", "pavement_temp_degc", "slope_pct", "road_condition",
                "wind_speed_mps", "wind_dir_deg", "wind_along_track_mps", "air_temp_degc",
                "air_pressure_hpa", "rel_humidity_pct", "air_density_kgpm3", "mu_peak_scale",
                "pressure_gradient_barps", "held_constant_violated", "violated_keys",
                "bad", "bad_kind", "bad_detail", "strategy_sheet", "physics_seed"]:
        assert col in runs.columns, col
    assert runs["rim_clock_drift_ppm"].abs().max() <= 100.0
    assert runs["correvit_scale"].between(0.96, 1.04).all()
    sig = read_true_signals(out, truth.campaign_id, "r001")
    assert list(sig.columns[:6]) == ["time_s", "x_m", "speed_mps", "a_x_mps2",
                                     "fz_contact_fl_n", "fx_contact_fl_n"]
    assert {"slip_fl", "slip_rr"} <= set(sig.columns)
    assert np.diff(sig["time_s"]).min() == pytest.approx(5e-4)


def test_sensor_truths_are_recoverable_from_the_written_files(ideal_campaign):
    _, truth = ideal_campaign
    assert truth.runs["ideal_sensors"].all()
    clean = truth.runs[~truth.runs["bad"]].iloc[0]
    rid = clean["run_id"]
    rec = read_mdf4(truth.campaign_dir / "runs" / rid / "autobox.mf4", CMAP)
    assert rec.start_time_utc == clean["start_utc"].to_pydatetime()
    lb = rec["light_barrier_v"]
    mid = 0.5 * (clean["light_barrier_low_v"] + clean["light_barrier_high_v"])
    edges = _rising_crossings(lb.time_s, lb.values, mid)
    np.testing.assert_allclose(edges, [clean["t_first_reflector_s"], clean["t_trigger_s"]],
                               atol=1.5e-4)   # sampled at 2 kHz, the edge spans 0.3 ms
    # Correvit over the 5 m gap gives back its scale
    v = rec["speed_correvit_mps"]
    ok = rec["correvit_valid"].values == 1
    t0, t1 = clean["t_first_reflector_s"], clean["t_trigger_s"]
    sel = (v.time_s >= t0) & (v.time_s <= t1) & ok
    scale = v.values[sel].mean() * (t1 - t0) / (clean["x_trigger_m"]
                                                 - clean["x_first_reflector_m"])
    assert scale == pytest.approx(clean["correvit_scale"], abs=2e-3)
    # the rim's sync edges give back the drawn clock offset and drift
    rim = read_rim_csv(truth.campaign_dir / "runs" / rid / "rim.csv", CMAP)
    sync = rim["sync_rim_v"]
    rim_edges = _rising_crossings(sync.time_s, sync.values, 2.5)
    ab_edges = np.round(clean["rim_clock_offset_s"] + rim_edges)
    slope, intercept = np.polyfit(ab_edges, rim_edges, 1)
    assert -intercept / slope == pytest.approx(clean["rim_clock_offset_s"], abs=5e-5)
    assert (slope - 1) * 1e6 == pytest.approx(clean["rim_clock_drift_ppm"], abs=15.0)
    start_error = (rim.start_time_utc - rec.start_time_utc).total_seconds()
    assert start_error - clean["rim_clock_offset_s"] == pytest.approx(
        clean["rim_start_error_s"], abs=1e-3)


def test_realistic_sensors_lie_as_their_truth_says(campaign):
    """The default sensors: the light barrier's front end delays the midpoint crossing, the
    Correvit's scale over the gap is the day's at the body's height, the gap is the day's
    tape, the rim's Sync is late by its front end, the CAN log by its latency."""
    _, truth = campaign
    runs = truth.runs
    assert not runs["ideal_sensors"].any()
    ranges = SensorRanges()
    for key in ("lb_tau_s", "lb_beam_width_m", "correvit_latency_s", "can_latency_s",
                "rim_frontend_delay_s", "correvit_height_per_m"):
        lo, hi = getattr(ranges, key)
        col = f"sensor_{key}"
        assert runs[col].nunique() == 1 and lo <= runs[col].iloc[0] <= hi, col
    assert (runs["reflector_gap_true_m"] - 5.0).abs().max() <= 0.005
    assert runs.groupby("test_day")["reflector_gap_true_m"].nunique().eq(1).all()
    assert runs["trigger_delay_s"].std() > 1e-3          # the braking machine scatters
    # the bumper rises while braking, by centimetres
    assert runs["correvit_height_change_mean_m"].between(0.03, 0.12).all()
    clean = runs[~runs["bad"]].iloc[0]
    rid = clean["run_id"]
    rec = read_mdf4(truth.campaign_dir / "runs" / rid / "autobox.mf4", CMAP)
    lb = rec["light_barrier_v"]
    before = lb.values[(lb.time_s > clean["t_first_reflector_s"] - 0.05)
                       & (lb.time_s < clean["t_first_reflector_s"] - 0.002)]
    mid = 0.5 * (float(np.median(before)) + clean["light_barrier_high_v"])
    late = _rising_crossings(lb.time_s, lb.values, mid) - [clean["t_first_reflector_s"],
                                                           clean["t_trigger_s"]]
    assert ((late > 0.2 * clean["sensor_lb_tau_s"])
            & (late < clean["sensor_lb_tau_s"] + 0.1e-3)).all(), late
    v = rec["speed_correvit_mps"]
    ok = rec["correvit_valid"].values == 1
    t0, t1 = clean["t_first_reflector_s"], clean["t_trigger_s"]
    sel = (v.time_s >= t0) & (v.time_s <= t1) & ok
    scale = v.values[sel].mean() * (t1 - t0) / clean["reflector_gap_true_m"]
    assert scale == pytest.approx(clean["correvit_scale_gap"], abs=1e-3)
    rim = read_rim_csv(truth.campaign_dir / "runs" / rid / "rim.csv", CMAP)
    rim_edges = _rising_crossings(rim["sync_rim_v"].time_s, rim["sync_rim_v"].values, 2.5)
    ab_edges = np.round(clean["rim_clock_offset_s"] + rim_edges)
    slope, intercept = np.polyfit(ab_edges, rim_edges, 1)
    assert -intercept / slope == pytest.approx(
        clean["rim_clock_offset_s"] - clean["sensor_rim_frontend_delay_s"], abs=5e-5)
    frames = read_asc_frames(truth.campaign_dir / "runs" / rid / "can.asc")
    first = float(frames.timestamps_s.min()) - clean["can_first_frame_s"]
    assert clean["sensor_can_latency_s"] <= first <= clean["sensor_can_latency_s"] + 1.1e-3


def test_same_seed_gives_identical_bytes_whatever_the_wall_clock(tmp_path, monkeypatch):
    real_time = time.time
    for name, shift in [("a", 0.0), ("b", 86400.0 * 400)]:
        monkeypatch.setattr(time, "time", lambda shift=shift: real_time() + shift)
        simulate_campaign(tmp_path / name, n_runs=2, seed=5, bad_run_share=0.5)
    monkeypatch.setattr(time, "time", real_time)
    a, b = _digests(tmp_path / "a"), _digests(tmp_path / "b")
    assert any(k.endswith("autobox.mf4") for k in a)
    assert any(k.endswith(".parquet") for k in a)
    assert a == b
    simulate_campaign(tmp_path / "c", n_runs=2, seed=6)
    assert _digests(tmp_path / "c") != a


def test_existing_campaign_is_not_overwritten_unless_asked(tmp_path):
    first = simulate_campaign(tmp_path, n_runs=1, seed=2, campaign_id="c1", write_frf=False)
    assert not (first.campaign_dir / "transfer").exists()
    assert not read_truth(tmp_path, "c1")["rim_frf_written"].any()
    with pytest.raises(ConfigError, match="already exists"):
        simulate_campaign(tmp_path, n_runs=1, seed=2, campaign_id="c1")
    again = simulate_campaign(tmp_path, n_runs=1, seed=2, campaign_id="c1", overwrite=True)
    assert (again.campaign_dir / "transfer/rim_fz_frf.csv").is_file()


@pytest.mark.parametrize("kw, match", [
    ({"campaign_id": "../x"}, "bad campaign id"),
    ({"strategies": ("hard", "sport")}, "unknown strategy"),
    ({"bad_run_share": 1.5}, "bad-run share"),
])
def test_bad_arguments_are_named(tmp_path, kw, match):
    with pytest.raises(ConfigError, match=match):
        simulate_campaign(tmp_path, n_runs=1, seed=1, **kw)
    assert not any(tmp_path.iterdir())


def test_transfer_file_is_a_rig_measurement_of_the_rims_true_dynamics(campaign):
    out, truth = campaign
    runs = read_truth(out, truth.campaign_id)
    tf_cols = [c for c in runs.columns if c.startswith(("rim_tf_", "rim_frf_"))]
    assert (runs[tf_cols].nunique() == 1).all()          # one rim per campaign
    params = {c.removeprefix("rim_tf_"): runs.loc[0, c] for c in tf_cols
              if c.startswith("rim_tf_") and c not in ("rim_tf_outboard_mass_kg",
                                                       "rim_tf_resonance_hz")}
    dynamics = TwoMassRimDynamics(**params)
    assert truth.rim_model is not None and truth.rim_model.transfer == dynamics
    assert 35.0 <= runs.loc[0, "rim_tf_resonance_hz"] <= 70.0
    assert runs["rim_frf_written"].all()
    frf = read_frf_csv(truth.campaign_dir / "transfer/rim_fz_frf.csv")
    assert frf.frequency_hz[0] == 0.5 and frf.frequency_hz[-1] == 80.0
    h_meas = frf.gain * np.exp(1j * np.deg2rad(frf.phase_deg))
    err = np.abs(h_meas / dynamics.frf(frf.frequency_hz) - 1)
    assert 0.005 < np.median(err) < 0.05 and err.max() < 0.2    # measured, not the model
    assert np.median(np.abs(h_meas / DEFAULT_MODEL.frf(frf.frequency_hz) - 1)) > 0.15
    exact = read_frf_csv(truth.truth_dir / "rim_fz_frf_true.csv")
    np.testing.assert_allclose(exact.gain, np.abs(dynamics.frf(exact.frequency_hz)), rtol=1e-5)


def test_rim_forces_of_a_clean_run(campaign):
    _, truth = campaign
    clean = truth.runs[~truth.runs["bad"]].iloc[0]
    rim = read_rim_csv(truth.campaign_dir / "runs" / clean["run_id"] / "rim.csv", CMAP)
    t_ab = clean["rim_clock_offset_s"] + rim["fx_rim_fl_n"].time_s
    braking = (t_ab > clean["t_brake_onset_s"] + 0.5) & (t_ab < clean["t_standstill_s"] - 0.5)
    assert np.median(rim["fx_rim_fl_n"].values[braking]) < -2000.0
    assert np.median(rim["my_rim_fl_nm"].values[braking]) < -500.0
    steady = t_ab < clean["t_trigger_s"] - 0.2
    assert np.median(rim["fz_rim_fl_n"].values[steady]) == pytest.approx(4700.0, rel=0.1)


def test_cli_simulates_and_says_where(tmp_path, capsys):
    from brake_campaign.cli import main

    assert main(["simulate", str(tmp_path), "--runs", "1", "--seed", "3",
                 "--campaign-id", "cli1", "--road", "wet", "--no-frf"]) == 0
    out = capsys.readouterr().out.strip().splitlines()[-1]
    assert str(tmp_path / "cli1") in out and str(tmp_path / "_truth" / "cli1") in out
    assert read_truth(tmp_path, "cli1")["road_condition"].tolist() == ["wet"]
    assert not (tmp_path / "cli1" / "transfer").exists()
    assert main(["simulate", str(tmp_path), "--runs", "1", "--campaign-id", "cli1"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert not read_truth(tmp_path, "cli1")["ideal_sensors"].any()
    assert main(["simulate", str(tmp_path), "--runs", "1", "--seed", "3", "--campaign-id",
                 "cli2", "--ideal-sensors", "--no-frf"]) == 0
    ideal = read_truth(tmp_path, "cli2")
    assert ideal["ideal_sensors"].all() and "sensor_correvit_latency_s" not in ideal.columns
