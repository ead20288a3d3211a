"""process_run end to end on analytic runs with known answers (brake_campaign.process.run)."""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import numpy as np
import pandas as pd
import pytest

from brake_campaign.errors import ProcessingError
from brake_campaign.process import EVENT_KINDS, RUN_COLUMNS, ProcessOptions, process_run
from brake_campaign.process.columns import PASSTHROUGH_COLUMNS, columns_toml
from brake_campaign.process.qc import QC_CODES
from brake_campaign.process.wheels.rim_transfer import DEFAULT_MODEL, write_frf_csv
from brake_campaign.synthetic.analytic_run import AnalyticRunSpec, analytic_run
from brake_campaign.synthetic.truth import (
    accuracy_failures,
    accuracy_summary,
    band_rms_error,
    metric_errors,
)

ROW = {"run_id": "r001", "strategy": "hard", "gear": "N", "tire_pressure_bar": "2.30",
       "tire_temp_degc": "30", "road_condition": "dry", "road_type": "asphalt",
       "pavement_temp_degc": "25", "slope_pct": "0.1"}
WEATHER = {"wind_speed_mps": 3.0, "wind_dir_deg": 40.0, "air_temp_degc": 20.0,
           "air_pressure_hpa": 1005.0, "rel_humidity_pct": 60.0}
HELD = {"tire_pressure_bar": [2.25, 2.35], "disc_temp_start_degc": [60.0, 120.0],
        "gear": ["N"], "initial_speed_kmh": [98.0, 104.0]}
V_NOM = 100 / 3.6


def run(spec: AnalyticRunSpec | None = None, *, row=None, df=None, **kw):
    """process_run on an analytic run, with the options of the ideal sensors it has (logistic
    edges, a Correvit without latency or height dependence, a rim made with the 45 Hz model):
    ProcessOptions.for_ideal_sensors(); the realistic defaults are tested on the simulator."""
    spec = spec or AnalyticRunSpec()
    if df is None:
        df, _ = analytic_run(spec)
    args = dict(reflector_gap_m=spec.reflector_gap_m, nominal_speed_mps=V_NOM,
                runsheet_row=row or ROW, weather=WEATHER, held_constant=HELD,
                track_heading_deg=72.0, options=ProcessOptions.for_ideal_sensors())
    args.update(kw)
    return process_run(df, **args)


def codes(result):
    return [f.split(":")[0] for f in result.qc_flags]


def truth_row(truth):
    d = {k: v for k, v in asdict(truth).items() if np.ndim(v) == 0}
    d.update(t_first_reflector_s=truth.reflector_edge_1_s, t_trigger_s=truth.reflector_edge_2_s)
    return d


@pytest.fixture(scope="module")
def clean():
    spec = AnalyticRunSpec()
    df, truth = analytic_run(spec)
    return df, truth, run(spec, df=df)


def test_clean_run_recovers_the_analytic_truth(clean):
    df, truth, r = clean
    m = r.metrics
    # the one note: the default vehicle gives no rear anti-roll rate (Table 3.1 gives none)
    assert codes(r) == ["anti_roll_unknown"] and "rear" in r.qc_flags[0]
    assert m["qc_status"] == "ok" and m["abort_reason"] == ""
    assert m["calibration_factor"] == pytest.approx(truth.calibration_factor, rel=1e-8)
    assert m["reflector_edge_1_s"] == pytest.approx(truth.reflector_edge_1_s, abs=1e-6)
    assert m["reflector_edge_2_s"] == pytest.approx(truth.reflector_edge_2_s, abs=1e-6)
    assert m["initial_speed_mps"] == pytest.approx(truth.initial_speed_mps, rel=1e-6)
    assert m["braking_distance_m"] == pytest.approx(truth.braking_distance_m, abs=1e-4)
    assert m["mfdd_mps2"] == pytest.approx(truth.mfdd_mps2, rel=1e-6)
    assert m["velocity_integral_m2ps"] == pytest.approx(truth.velocity_integral_m2ps, rel=1e-6)
    assert m["stopping_time_s"] == pytest.approx(truth.stopping_time_s, abs=1e-5)
    assert m["delay_to_deceleration_s"] == pytest.approx(truth.delay_to_deceleration_s, abs=1e-5)
    assert m["delay_to_pressure_s"] == pytest.approx(truth.delay_to_pressure_s, abs=1e-6)
    assert m["pressure_gradient_start_barps"] == pytest.approx(
        truth.pressure_gradient_start_barps, rel=1e-9)
    v0, s, t_d = m["initial_speed_mps"], m["braking_distance_m"], m["delay_to_deceleration_s"]
    assert m["braking_distance_corrected_m"] == pytest.approx(s * (V_NOM / v0) ** 2)
    assert m["braking_distance_corrected_delay_m"] == pytest.approx(
        V_NOM * t_d + V_NOM**2 / (2 * truth.mfdd_mps2), abs=1e-4)
    assert m["initial_speed_kmh"] == pytest.approx(3.6 * v0)
    for w in ("fl", "fr", "rl", "rr"):
        assert m[f"abs_cycles_{w}"] == truth.abs_cycles
        assert m[f"abs_cycle_frequency_{w}_hz"] == pytest.approx(8.0, rel=1e-3)
    assert m["strategy_detected"] == "hard"
    assert m["friction_use_fl_mean"] == pytest.approx(0.9, abs=0.01)
    assert 0 < m["braking_distance_uncertainty_m"] < 0.05
    assert r.transfer_function_used == DEFAULT_MODEL.name == m["transfer_function"]


def test_every_column_every_time_and_well_formed_events(clean):
    df, _, r = clean
    assert set(RUN_COLUMNS) <= set(r.metrics)
    assert set(PASSTHROUGH_COLUMNS) <= set(r.metrics)
    assert {e["kind"] for e in r.events} <= set(EVENT_KINDS)
    kinds = [e["kind"] for e in r.events]
    assert kinds.index("reflector_edge_1") < kinds.index("reflector_edge_2") < kinds.index(
        "standstill")
    assert r.derived["time_s"].equals(df["time_s"])
    assert len(r.derived) == len(df)
    for col in ("speed_calibrated_mps", "distance_m", "deceleration_mps2", "slip_fl", "p_abs_rr",
                "v_damper_fl_mps", "fz_contact_fl_n", "fx_contact_fl_n", "friction_use_fl"):
        assert col in r.derived
    assert r.derived["distance_m"].iloc[-1] == pytest.approx(r.metrics["braking_distance_m"],
                                                             abs=1e-3)
    assert r.nuisance["tire_pressure_bar"].time_class == "long"
    assert 'dtype = "float64"' in columns_toml()


def test_contact_patch_estimate_beats_the_raw_rim(clean):
    df, truth, r = clean
    fs = 2000.0
    raw = band_rms_error(df["fz_rim_fl_n"].to_numpy(), truth.fz_contact_fl_n, fs)
    est = band_rms_error(r.derived["fz_contact_fl_n"].to_numpy(), truth.fz_contact_fl_n, fs)
    assert est <= 0.5 * raw
    assert est < 0.05 * raw


def test_simulated_campaign_of_40_runs_with_dropouts_and_noise_meets_the_targets():
    rng = np.random.default_rng(2024)
    errors = []
    for i in range(40):
        v0 = rng.uniform(98, 104) / 3.6
        t_trig = 6.0 + rng.uniform(0, 1)
        drops = [(float(rng.uniform(1, 12)), float(rng.lognormal(np.log(0.006), 0.6)),
                  bool(rng.uniform() < 0.5)) for _ in range(int(rng.poisson(5)))]
        if i % 4 == 0:   # a long dropout across the brake onset
            drops.append((t_trig + 0.15 - 0.2, float(rng.uniform(0.15, 0.45)), False))
        spec = AnalyticRunSpec(
            duration_s=14.0, initial_speed_mps=v0, deceleration_mps2=rng.uniform(8.5, 10.5),
            trigger_s=t_trig, delay_s=rng.uniform(0.1, 0.3),
            correvit_scale=rng.uniform(0.97, 1.03), correvit_noise_mps=0.03,
            dropouts=tuple(drops), light_barrier_noise_v=0.02,
            light_barrier_low_v=0.2 + 0.02 * rng.standard_normal(),
            light_barrier_high_v=4.5 + 0.02 * rng.standard_normal(),
            reflector_width_m=rng.uniform(0.035, 0.05), pressure_noise_bar=0.2,
            rim_noise_n=8.0, accel_noise_mps2=0.05, seed=i)
        df, truth = analytic_run(spec)
        r = run(spec, df=df)
        assert r.metrics["qc_status"] != "fail", r.qc_flags
        errors.append(metric_errors(r.metrics, truth_row(truth)))
    summary = accuracy_summary(errors)
    assert accuracy_failures(summary) == []
    assert summary["braking_distance_m"]["n"] == 40


def test_missing_rim_and_can_are_flagged_not_fatal():
    spec = AnalyticRunSpec(drop_channels=(
        "fz_rim_fl_n", "fx_rim_fl_n", "my_rim_fl_nm", "damper_mode",
        *[f"speed_wheel_{w}_mps" for w in ("fl", "fr", "rl", "rr")],
        *[f"i_damper_{w}_a" for w in ("fl", "fr", "rl", "rr")]))
    r = run(spec)
    assert {"rim_missing", "wheel_speed_missing", "damper_can_missing"} <= set(codes(r))
    assert r.metrics["qc_status"] == "warn"
    assert math.isnan(r.metrics["fz_contact_fl_mean_n"])
    assert math.isnan(r.metrics["slip_mean_fl"])
    assert r.metrics["strategy_detected"] == ""
    assert r.transfer_function_used.startswith("none")
    assert math.isfinite(r.metrics["braking_distance_m"])


def test_nan_channels_count_as_absent():
    df, _ = analytic_run(AnalyticRunSpec())
    df["p_bmc_bar"] = np.nan
    r = run(df=df)
    assert "pressure_missing" in codes(r)
    assert math.isnan(r.metrics["delay_to_pressure_s"])
    assert "held_constant_unknown" not in codes(r)


def test_strategy_mismatch_fails_the_run():
    r = run(AnalyticRunSpec(strategy="wlc"), row={**ROW, "strategy": "soft"})
    assert "strategy_mismatch" in codes(r)
    assert r.metrics["strategy_detected"] == "wlc"
    assert r.metrics["qc_status"] == r.qc_status == "fail"


def test_held_constant_violation_is_a_flag():
    r = run(row={**ROW, "tire_pressure_bar": "2.45"})
    assert any(f.startswith("held_constant_violation: tire_pressure_bar = 2.45") for f in
               r.qc_flags)
    assert r.metrics["tire_pressure_bar"] == pytest.approx(2.45)


@pytest.mark.parametrize("spec_change, reason", [
    ({"pressure_release_s": 7.5}, "brake_released"),
    ({"abs_first_release_after_onset_s": 100.0}, "abs_never_engaged"),
    ({"duration_s": 8.0}, "no_standstill"),
])
def test_abort_reasons_end_to_end(spec_change, reason):
    r = run(replace(AnalyticRunSpec(), **spec_change))
    assert reason in r.metrics["abort_reason"].split("; ")


def test_missing_first_reflector_is_a_named_failure():
    df, truth = analytic_run(AnalyticRunSpec())
    lb = df["light_barrier_v"].to_numpy().copy()
    lb[df["time_s"].to_numpy() < truth.reflector_edge_2_s - 0.05] = 0.2
    df["light_barrier_v"] = lb
    r = run(df=df)
    assert r.qc_flags[0].startswith("pulse_count: expected 2 reflector pulses, found 1")
    assert r.metrics["qc_status"] == "fail"
    assert math.isnan(r.metrics["braking_distance_m"])
    assert math.isnan(r.metrics["calibration_factor"])


def test_three_pulses_and_a_gap_mismatch():
    r = run(AnalyticRunSpec(extra_reflectors_s=(3.0,)))
    assert codes(r)[0] == "pulse_count"
    r = run(AnalyticRunSpec(correvit_scale=1.3))
    assert "reflector_gap_mismatch" in codes(r)


def test_measured_transfer_function_is_used_and_named(tmp_path):
    f = np.arange(0.5, 200.0, 0.5)
    path = tmp_path / "rim_fz_frf.csv"
    write_frf_csv(path, f, DEFAULT_MODEL.frf(f))
    r = run(rim_frf=path)
    assert r.transfer_function_used == f"measured: {path}"


def test_options_change_the_result():
    r = run(options=ProcessOptions.for_ideal_sensors(k_bound_fraction=0.005))
    assert "k_out_of_bounds" in codes(r)


def test_every_flag_code_is_registered(clean):
    r = run(AnalyticRunSpec(abs_impossible_at_s=7.0, dropouts=((6.5, 0.3, True),)))
    assert {"abs_impossible_state", "correvit_dropout_long"} <= set(codes(r))
    assert set(codes(r)) <= set(QC_CODES)


def test_unusable_time_base_raises():
    df, _ = analytic_run(AnalyticRunSpec(duration_s=2.0))
    with pytest.raises(ProcessingError, match="run r001, channel time_s.*no time base"):
        run(df=df.drop(columns=["time_s"]))
    bad = df.copy()
    bad.loc[100, "time_s"] = bad.loc[99, "time_s"]
    with pytest.raises(ProcessingError, match="not strictly increasing.*sample 99"):
        run(df=bad)
    with pytest.raises(ProcessingError, match="too short"):
        run(df=pd.DataFrame({"time_s": np.arange(10) / 2000.0}))


def test_registry_dtypes_and_nullable_integers_are_read(clean):
    df, truth, r_ref = clean
    typed = df.copy()
    for name in typed.columns:
        if name.startswith(("speed_", "light_", "p_", "s_susp", "a_", "fz_", "fx_", "i_")):
            typed[name] = typed[name].astype(np.float32)
    typed["correvit_valid"] = typed["correvit_valid"].astype(np.uint8)
    mode = pd.array(typed["damper_mode"].to_numpy(), dtype="Int16")
    mode[:100] = pd.NA   # CAN not yet received at the start
    typed["damper_mode"] = mode
    r = run(df=typed)
    assert r.metrics["qc_status"] == "ok", r.qc_flags
    assert r.metrics["strategy_detected"] == "hard"
    # float32 storage costs a few millimetres at most
    assert r.metrics["braking_distance_m"] == pytest.approx(truth.braking_distance_m, abs=5e-3)


def test_a_weather_log_that_does_not_cover_the_run_is_flagged(clean):
    # NaN weather (the log ends before the run) passed without a flag
    df, _, covered = clean
    uncovered = {key: float("nan") for key in WEATHER}
    result = run(df=df, weather=uncovered)
    assert "weather_missing" in codes(result)
    assert any("does not cover it" in f for f in result.qc_flags)
    assert "weather_missing" not in codes(covered)


def test_a_rim_export_that_ends_inside_the_braking_is_flagged(clean):
    # NaN loads from the rim's end on, without rim_gaps
    df, _, covered = clean
    cut = df.copy()
    rim = [c for c in cut.columns if "_rim_" in c]
    assert rim
    trigger = covered.metrics["reflector_edge_2_s"]
    cut.loc[cut["time_s"] > trigger + 1.0, rim] = np.nan
    result = run(df=cut)
    gaps = [f for f in result.qc_flags if f.startswith("rim_gaps")]
    assert gaps and "no rim data: the rim export is shorter than the recording" in gaps[0]
    assert not any(f.startswith("rim_gaps") for f in covered.qc_flags)


def test_a_correvit_invalid_throughout_fails_as_an_absent_one(clean):
    # an all-invalid Correvit was a warning while an all-NaN one failed
    df, _, _ = clean
    invalid = df.copy()
    invalid["correvit_valid"] = 0
    nan = df.copy()
    nan["speed_correvit_mps"] = np.nan
    for frame in (invalid, nan):
        result = run(df=frame)
        assert "correvit_missing" in codes(result) and result.metrics["qc_status"] == "fail"


@pytest.mark.parametrize("dead_value", [0.0, 27.7])
def test_a_dead_wheel_speed_sensor_is_left_out_and_flagged(clean, dead_value):
    # all zero (or a DBC scale of 0) gave slip 1.0 and a negative CAN latency with the run ok
    df, _, covered = clean
    dead = df.copy()
    dead["speed_wheel_rl_mps"] = dead_value
    result = run(df=dead)
    flags = [f for f in result.qc_flags if f.startswith("wheel_speed_dead")]
    assert flags and f"speed_wheel_rl_mps constant at {dead_value:g} m/s" in flags[0]
    assert "wheel_speed_missing" in codes(result)  # slip and the rest: as for an absent wheel
    assert np.isnan(result.metrics["slip_mean_rl"])
    assert not np.isnan(result.metrics["slip_mean_fl"])
    assert "wheel_speed_dead" not in codes(covered)
