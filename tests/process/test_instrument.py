"""The campaign's Correvit constants in the runs table (process.pooling): the sensitivity
estimated, calibrated or bounded, the latency's prior, the QC findings, the budgets' shared and
own parts and each contrast's systematic term (process.budget.contrasts)."""

import math

import numpy as np
import pandas as pd
import pytest

from brake_campaign.campaign.vehicle import parse_vehicle_config
from brake_campaign.process import ProcessOptions, process_run
from brake_campaign.process.budget.contrasts import contrast_systematic, contrast_systematics
from brake_campaign.process.campaign_qc import findings_of
from brake_campaign.process.constants import constants_table
from brake_campaign.process.pooling import pool_runs
from brake_campaign.synthetic.analytic_run import AnalyticRunSpec, analytic_run

V_NOM = 100 / 3.6
# the analytic run's light barrier is the ideal logistic edge: no front end to fit
OPTIONS = ProcessOptions(correvit_calibration="run", rim_default="second_order_model",
                         light_barrier_frontend="none")
CALIBRATION = {"correvit_height_calibration": {
    "height_per_m": 0.0, "height_per_m_u": 0.002, "date": "2026-05-12",
    "procedure": "5 m calibration at three ride heights"}}


def _rows(n=8, vehicle=None, options=OPTIONS):
    rows = []
    for i in range(n):
        df, _ = analytic_run(AnalyticRunSpec(seed=40 + i))
        m = process_run(df, reflector_gap_m=5.0, nominal_speed_mps=V_NOM,
                        runsheet_row={"run_id": f"r{i:03d}", "strategy": "hard"},
                        weather=None, held_constant={}, track_heading_deg=0.0,
                        options=options, vehicle=vehicle).metrics
        rows.append({"run_id": f"r{i:03d}", "test_day": "A", "strategy": ["hard", "soft"][i % 2],
                     "ingest_status": "ok", "process_status": "ok", **m})
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def runs():
    return _rows()


def _estimates(runs, c, u_c=0.005, lat=0.002, u_l=0.0015, rho=0.5, spread=1.0, seed=0):
    """The runs with their joint estimates replaced by draws about (lat, c)."""
    rng = np.random.default_rng(seed)
    out = runs.copy()
    n = len(out)
    cov = np.array([[u_l**2, rho * u_l * u_c], [rho * u_l * u_c, u_c**2]])
    x = rng.multivariate_normal([lat, c], cov * spread**2, n)
    out["correvit_latency_run_s"], out["correvit_height_run_per_m"] = x[:, 0], x[:, 1]
    out["correvit_latency_run_u_s"], out["correvit_height_run_u_per_m"] = u_l, u_c
    out["correvit_latency_height_corr_run"] = rho
    out["correvit_latency_run_at_bound"] = 0
    return out


def test_the_campaign_estimates_the_sensitivity_and_corrects_with_it(runs):
    est = _estimates(runs, c=0.05)
    pooled = pool_runs(est).set_index("run_id")
    own = est.set_index("run_id")
    c = pooled["correvit_height_per_m"].iloc[0]
    lat = pooled["correvit_latency_s"].iloc[0]
    assert c == pytest.approx(0.05, abs=3 * pooled["correvit_height_u_per_m"].iloc[0])
    assert "estimated from the campaign" in pooled["correvit_height_source"].iloc[0]
    for r in ("r000", "r003"):
        e_s = own.loc[r, "braking_distance_height_sensitivity_m"]
        assert e_s != 0
        assert pooled.loc[r, "braking_distance_m"] == pytest.approx(
            own.loc[r, "braking_distance_m"] + c * e_s
            - own.loc[r, "initial_speed_mps"] * lat, rel=1e-9)
        assert pooled.loc[r, "braking_distance_height_correction_m"] == pytest.approx(c * e_s)
    assert findings_of(pooled.reset_index()) == []


def test_a_calibration_is_used_and_a_campaign_that_contradicts_it_is_a_finding():
    vehicle = parse_vehicle_config(CALIBRATION, file="vehicle.toml")
    runs = _rows(vehicle=vehicle)
    assert (runs["correvit_height_cal_u_per_m"] == 0.002).all()
    pooled = pool_runs(_estimates(runs, c=0.05))
    assert (pooled["correvit_height_per_m"] == 0.0).all()
    assert pooled["correvit_height_u_per_m"].iloc[0] == pytest.approx(0.002)
    assert "vehicle.toml calibration of 2026-05-12" in pooled["correvit_height_source"].iloc[0]
    codes = [f.code for f in findings_of(pooled)]
    assert codes == ["height_calibration_disagrees"]
    agree = pool_runs(_estimates(runs, c=0.001))
    assert findings_of(agree) == []


def test_latencies_at_the_bound_in_most_runs_and_a_latency_no_run_gave(runs):
    est = _estimates(runs, c=0.0)
    est.loc[1:, ["correvit_latency_run_s", "correvit_height_run_per_m"]] = np.nan
    est.loc[1:, "correvit_latency_run_at_bound"] = 1
    pooled = pool_runs(est)
    found = {f.code: f for f in findings_of(pooled)}
    assert "latency_at_bound" in found and "7 of 8 runs" in found["latency_at_bound"].seen
    none = _estimates(runs, c=0.0)
    none[["correvit_latency_run_s", "correvit_height_run_per_m"]] = np.nan
    pooled = pool_runs(none)
    # never zero: the search's prior range, ±10 ms uniform
    assert pooled["correvit_latency_u_s"].iloc[0] == pytest.approx(0.010 / math.sqrt(3))
    assert (pooled["braking_distance_u_latency_m"] > 0.1).all()
    assert "latency_not_estimated" in {f.code for f in findings_of(pooled)}


def test_runs_that_scatter_widen_the_campaign_interval_with_a_finding(runs):
    tight = pool_runs(_estimates(runs, c=0.02, seed=3))
    wide = pool_runs(_estimates(runs, c=0.02, spread=3.0, seed=3))
    b = wide["correvit_latency_birge"].iloc[0]
    assert b > 2
    # the statistical part widened by the Birge ratio, the model error added beside it
    floor = OPTIONS.correvit_height_model_u_per_m
    stat = [math.sqrt(p["correvit_height_u_per_m"].iloc[0] ** 2 - floor**2) for p in (tight, wide)]
    n = [p["correvit_latency_runs_used"].iloc[0] for p in (tight, wide)]
    b_tight = max(1.0, tight["correvit_latency_birge"].iloc[0])
    assert stat[1] / stat[0] == pytest.approx(b / b_tight * math.sqrt(n[0] / n[1]), rel=1e-6)
    f = {f.code: f for f in findings_of(wide)}["latency_height_scatter"]
    assert f"{b:.1f}" in f.action and "height model" in f.cause


def test_an_edge_fit_that_fails_in_most_runs_is_a_finding(runs):
    est = _estimates(runs, c=0.0)
    est["qc_flags"] = "edge_fit_failed: front-end model does not fit the pulses"
    f = {f.code: f for f in findings_of(pool_runs(est))}["edge_fit_failed"]
    assert "8 of 8 runs" in f.seen and "light_barrier_calibration" in f.cause


def test_shared_and_own_make_up_the_total(runs):
    pooled = pool_runs(_estimates(runs, c=0.02))
    for name, unit in (("braking_distance_corrected", "m"), ("mfdd", "mps2")):
        total = pooled[f"{name}_uncertainty_{unit}"]
        parts = np.hypot(pooled[f"{name}_u_shared_{unit}"], pooled[f"{name}_u_own_{unit}"])
        np.testing.assert_allclose(parts, total, rtol=1e-9)
        assert (pooled[f"{name}_u_shared_{unit}"] > 0).all()


def test_the_correction_off_carries_the_data_sheet_bound_and_keeps_the_pitch():
    sheet = {"correvit_datasheet": {"title": "a data sheet", "figure": "table 2",
                                    "accuracy_rel": 0.002, "working_distance_m": [0.2, 0.4]}}
    vehicle = parse_vehicle_config(sheet, file="vehicle.toml")
    off = ProcessOptions(**{**OPTIONS.to_dict(), "correvit_height_correction": False})
    runs = _rows(n=3, vehicle=vehicle, options=off)
    assert runs["correvit_latency_run_s"].notna().all()
    assert (runs["correvit_height_per_m_applied"] == 0).all()
    pooled = pool_runs(runs)
    assert (pooled["correvit_height_per_m"] == 0).all()               # not corrected
    assert pooled["correvit_height_u_per_m"].iloc[0] == pytest.approx(0.02 / math.sqrt(3))
    # the braking distance is the runs' own but for the latency's correction
    own, lat = runs["braking_distance_m"], pooled["correvit_latency_s"].iloc[0]
    np.testing.assert_allclose(pooled["braking_distance_m"],
                               own - runs["initial_speed_mps"] * lat, rtol=1e-9)
    assert "data sheet" in pooled["correvit_height_source"].iloc[0]
    table = constants_table(pooled)
    assert "data sheet" in table.set_index("constant").loc["Correvit height sensitivity c",
                                                            "source"]


def test_a_missing_bound_is_said_not_hidden():
    off = ProcessOptions(**{**OPTIONS.to_dict(), "correvit_height_correction": False})
    runs = _rows(n=2, options=off)
    assert runs["qc_flags"].str.contains("correvit_height_unbounded").all()
    pooled = pool_runs(runs)
    assert pooled["braking_distance_corrected_uncertainty_m"].isna().all()
    assert "height_unbounded" in {f.code for f in findings_of(pooled)}


def test_a_contrast_carries_what_of_the_shared_terms_depends_on_the_strategy():
    u = contrast_systematic(0.0, 2.0, 0.0, 1e-3, 0.01, 0.0)
    assert u == pytest.approx(0.02)                 # E_R 2 m² apart, c known to 0.01 /m
    runs = pd.DataFrame({
        "strategy": ["hard"] * 3 + ["soft"] * 3, "process_status": "ok",
        "braking_distance_corrected_m": 40.0,
        "braking_distance_corrected_height_sensitivity_m": [2.0] * 3 + [2.5] * 3,
        "braking_distance_corrected_latency_sensitivity_m": -27.8,
        "braking_distance_corrected_u_gap_m": 0.02,
        "correvit_latency_u_s": 5e-4, "correvit_height_u_per_m": 0.004,
        "correvit_latency_height_corr": 0.5})
    table = contrast_systematics(runs, "braking_distance_corrected_m", "hard")
    row = table.set_index("strategy").loc["soft"]
    assert row["systematic_u"] == pytest.approx(0.5 * 0.004)
    assert row["latency_part"] == 0 and row["gap_part"] == 0


def _pitching_run(latency_s, seed):
    """An analytic braking whose body pitches with the deceleration (the travels say so) and
    whose accelerometer reads gravity along the pitched body; its Correvit ``latency_s`` late."""
    from scipy.signal import lfilter

    from brake_campaign.synthetic.physical.realistic import coloured_noise

    df, _ = analytic_run(AnalyticRunSpec(seed=seed))
    t = df["time_s"].to_numpy()
    a = df["a_x_body_mps2"].to_numpy()
    # nose down by 2° at 10 m/s², a 100 ms lag behind the deceleration
    theta = 0.0035 * lfilter([0.005], [1.0, -0.995], np.clip(-a, 0, None))
    wheelbase = 2.61
    out = df.assign(**{f"s_susp_{w}_m": (1 if w[0] == "f" else -1) * wheelbase * theta / 2
                       for w in ("fl", "fr", "rl", "rr")})
    out["a_x_body_mps2"] = a - 9.80665 * theta
    v = np.interp(t - latency_s, t, df["speed_correvit_mps"].to_numpy())
    out["speed_correvit_mps"] = v + coloured_noise(t.size, 2000.0, 0.01, 0.010,
                                                   np.random.default_rng(seed))
    return out


def test_switching_the_height_correction_off_keeps_the_pitch_correction():
    off = ProcessOptions(**{**OPTIONS.to_dict(), "correvit_height_correction": False})
    errs, errs_blind = [], []
    for seed in range(3):
        df = _pitching_run(0.002, seed)
        kw = dict(reflector_gap_m=5.0, nominal_speed_mps=V_NOM, runsheet_row={"run_id": "r"},
                  weather=None, held_constant={}, track_heading_deg=0.0, options=off)
        m = process_run(df, **kw).metrics
        errs.append(abs(m["correvit_latency_run_s"] - 0.002) / m["correvit_latency_run_u_s"])
        blind = df.assign(**{f"s_susp_{w}_m": np.nan for w in ("fl", "fr", "rl", "rr")})
        m_blind = process_run(blind, **kw).metrics        # no travels: no pitch known
        errs_blind.append(abs(m_blind["correvit_latency_run_s"] - 0.002))
    assert max(errs) < 3
    assert np.median(errs_blind) > 1e-3          # gravity of the pitch looks like a latency


def test_a_vbox_beside_the_correvit_joins_the_estimate_and_is_checked(runs):
    est = _estimates(runs, c=0.02, seed=4)
    alone = pool_runs(est)
    gnss = est.assign(correvit_scale_vs_gnss=1.0, correvit_scale_vs_gnss_u=1e-3,
                      correvit_latency_vs_gnss_s=0.002, correvit_latency_vs_gnss_u_s=3e-4,
                      correvit_height_vs_gnss_per_m=0.02, correvit_height_vs_gnss_per_m_u=0.004)
    both = pool_runs(gnss)
    assert both["correvit_latency_u_s"].iloc[0] < alone["correvit_latency_u_s"].iloc[0]
    assert "with a VBOX" in both["correvit_latency_source"].iloc[0]
    assert findings_of(both) == []
    off = pool_runs(gnss.assign(correvit_latency_vs_gnss_s=0.012))       # 10 ms apart
    assert "vbox_disagrees" in {f.code for f in findings_of(off)}
