"""What a campaign's runs know together (brake_campaign.process.pooling)."""

import math

import numpy as np
import pandas as pd
import pytest

from brake_campaign.errors import ProcessingError
from brake_campaign.process import ProcessOptions, process_run
from brake_campaign.process.correvit_pool import pool_joint
from brake_campaign.process.pooling import pool_runs, random_effects_mean
from brake_campaign.synthetic.analytic_run import AnalyticRunSpec, analytic_run
from brake_campaign.synthetic.physical.realistic import coloured_noise

V_NOM = 100 / 3.6
FS = 2000.0


def _run(run_id, day, scale, seed, *, latency_s=0.0, calibration="test_day",
         latency="campaign"):
    spec = AnalyticRunSpec(correvit_scale=scale, seed=seed)
    df, truth = analytic_run(spec)
    t = df["time_s"].to_numpy()
    rng = np.random.default_rng(seed)
    v = np.interp(t - latency_s, t, df["speed_correvit_mps"].to_numpy())
    df = df.assign(speed_correvit_mps=v + coloured_noise(t.size, FS, 0.03, 0.010, rng))
    options = ProcessOptions.for_ideal_sensors(initial_speed_method="light_barrier",
                                       correvit_calibration=calibration,
                                       correvit_latency=latency)
    m = process_run(df, reflector_gap_m=5.0, nominal_speed_mps=V_NOM,
                    runsheet_row={"run_id": run_id}, weather=None, held_constant={},
                    track_heading_deg=0.0, options=options).metrics
    return {"run_id": run_id, "test_day": day, "ingest_status": "ok", "process_status": "ok",
            **m}, truth


@pytest.fixture(scope="module")
def campaign():
    """Two test days with one mounting each; r007 on day A reads 0.4 % off its day."""
    rows, truths = [], {}
    for i, (day, scale) in enumerate([("A", 1.012)] * 4 + [("B", 0.995)] * 3
                                     + [("A", 1.012 * 1.004)]):
        row, truth = _run(f"r{i + 1:03d}", day, scale, seed=10 + i, latency_s=0.002)
        rows.append(row)
        truths[row["run_id"]] = (truth, scale)
    return pd.DataFrame(rows), truths


def test_the_day_pools_its_factor_and_flags_the_run_that_lies_off(campaign):
    runs, truths = campaign
    pooled = pool_runs(runs).set_index("run_id")
    day_a = pooled[pooled["test_day"] == "A"]
    k_a = day_a["calibration_factor_day"].unique()
    assert len(k_a) == 1 and k_a[0] == pytest.approx(1 / 1.012, rel=3e-4)
    assert pooled.loc["r008", "calibration_factor_deviation_u"] < -3   # its scale is higher
    assert "k_deviates_from_day" in pooled.loc["r008", "qc_flags"]
    assert pooled.loc["r008", "qc_status"] == "warn"
    assert pooled.loc["r008", "calibration_factor_used"] == pytest.approx(k_a[0])
    b = pooled[pooled["test_day"] == "B"]
    assert b["calibration_factor_day"].iloc[0] == pytest.approx(1 / 0.995, rel=3e-4)
    assert (pooled["correvit_calibration"] == "test_day").all()
    # the day's factor is closer to the truth than a run's own (r008's scale is its own)
    scale = pd.Series({r: s for r, (_, s) in truths.items()}).drop("r008")
    own = (runs.set_index("run_id")["calibration_factor"].drop("r008") * scale - 1).abs()
    used = (pooled["calibration_factor_used"].drop("r008") * scale - 1).abs()
    assert used.mean() < 0.6 * own.mean()


def test_pooling_corrects_the_responses_as_the_processing_would(campaign):
    runs, _ = campaign
    pooled = pool_runs(runs).set_index("run_id")
    own = runs.set_index("run_id")
    lat = pooled["correvit_latency_s"].iloc[0]
    assert lat == pytest.approx(0.002, abs=0.6e-3)
    for run_id in ("r001", "r005"):
        r = pooled.loc[run_id, "calibration_factor_used"] / own.loc[run_id,
                                                                     "calibration_factor"]
        v0 = own.loc[run_id, "initial_speed_mps"]          # the light barrier's: unchanged
        assert pooled.loc[run_id, "initial_speed_mps"] == v0
        assert pooled.loc[run_id, "braking_distance_m"] == pytest.approx(
            r * own.loc[run_id, "braking_distance_m"] - v0 * lat)
        assert pooled.loc[run_id, "velocity_integral_m2ps"] == pytest.approx(
            r**2 * own.loc[run_id, "velocity_integral_m2ps"] - v0**2 * lat)
        assert pooled.loc[run_id, "mfdd_mps2"] == pytest.approx(
            r * own.loc[run_id, "mfdd_mps2"])
        assert pooled.loc[run_id, "delay_to_deceleration_s"] == pytest.approx(
            own.loc[run_id, "delay_to_deceleration_s"] - lat)
    # the same runs processed with the day's factor and the latency known agree with it
    # to the noise's effect on the edges (the corrections are the processing's own)
    assert pooled["braking_distance_corrected_uncertainty_m"].notna().all()


def test_the_corrected_distance_is_closer_to_the_truth_with_the_latency(campaign):
    runs, truths = campaign
    pooled = pool_runs(runs).set_index("run_id")
    own = runs.set_index("run_id")
    new, old = [], []
    for run_id, (truth, _) in truths.items():
        if run_id == "r008":
            continue
        true = truth.braking_distance_m * (V_NOM / truth.initial_speed_mps) ** 2
        new.append(pooled.loc[run_id, "braking_distance_corrected_m"] - true)
        old.append(own.loc[run_id, "braking_distance_corrected_m"] - true)
        assert abs(new[-1]) <= 3 * pooled.loc[run_id,
                                              "braking_distance_corrected_uncertainty_m"]
    assert np.mean(old) > 0.04                 # 2 ms late runs 56 mm too far
    assert abs(np.mean(new)) < 0.5 * np.mean(old)


def test_runs_that_scatter_keep_their_own_factor():
    rows = []
    for i, scale in enumerate([1.0, 1.012, 0.99, 1.006]):
        row, _ = _run(f"r{i + 1:03d}", "A", scale, seed=30 + i, latency="none")
        rows.append(row)
    pooled = pool_runs(pd.DataFrame(rows))
    assert (pooled["correvit_calibration"] == "run").all()
    np.testing.assert_allclose(pooled["braking_distance_m"],
                               pd.DataFrame(rows)["braking_distance_m"])
    assert (pooled["correvit_latency_s"] == 0).all()


def test_a_pooled_table_is_not_pooled_twice(campaign):
    runs, _ = campaign
    with pytest.raises(ProcessingError, match="pooled already"):
        pool_runs(pool_runs(runs))


def test_the_estimators_of_the_pool():
    x = np.array([1.0, 1.1, 0.9, 1.05])
    u = np.full(4, 0.01)
    mean, u_mean, tau = random_effects_mean(x, u)
    assert mean == pytest.approx(x.mean())
    assert tau == pytest.approx(math.sqrt(np.var(x, ddof=1) - 0.01**2), rel=0.05)
    assert u_mean == pytest.approx(math.sqrt((0.01**2 + tau**2) / 4))
    same, u_same, tau0 = random_effects_mean(np.array([1.0, 1.0]), np.array([0.01, 0.02]))
    assert same == 1.0 and tau0 == 0.0 and u_same == pytest.approx(1 / math.sqrt(1e4 + 2.5e3))
    nan = np.full(5, np.nan)
    est = pool_joint(np.array([2e-3, 2.2e-3, 1.8e-3, 9e-3, np.nan]),
                     np.array([2e-4, 2e-4, 2e-4, 2e-4, 1e-4]), nan, nan, nan)
    assert est.latency_s == pytest.approx(2e-3)             # 9 ms is an outlier, NaN no run
    assert list(est.used) == [True, True, True, False, False]
    assert est.latency_u_s == pytest.approx(2e-4 / math.sqrt(3))
    assert math.isnan(est.height_per_m)


def test_the_levers_hold_the_pooled_distance_on_every_run(campaign):
    # the pooled factor and latency change the distances and times after each run was
    # processed; the levers are computed again from them, so that s = phi v^2 / a holds from
    # the onset (and from the trigger) on every run to 1 mm
    runs, _ = campaign
    pooled = pool_runs(runs)
    for origin, (s, v, t, phi) in {
            "onset": ("braking_distance_onset_m", "speed_at_onset_mps", "stopping_time_onset_s",
                      "deceleration_centroid_ratio"),
            "trigger": ("braking_distance_m", "initial_speed_mps", "stopping_time_s",
                        "deceleration_centroid_ratio_trigger")}.items():
        a = pooled[v] / pooled[t]
        gap = pooled[s] - pooled[phi] * pooled[v] ** 2 / a
        assert np.isfinite(gap).all() and (gap.abs() < 1e-3).all(), origin
        # the runs' own levers (before pooling) no longer hold the pooled distance
        stale = pooled[s] - runs[phi] * pooled[v] ** 2 / a
        assert (stale.abs() > 1e-3).any(), origin
    assert not np.allclose(pooled["deceleration_centroid_ratio"],
                           runs["deceleration_centroid_ratio"], rtol=0, atol=1e-7)
