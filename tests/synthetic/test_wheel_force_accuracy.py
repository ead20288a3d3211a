"""The wheel-force analysis against the physical simulator's truth, in two tire worlds.

Six simulated runs (seed 11, the simulator's realistic sensors: the CAN's own latency and
jitter, the Correvit's latency, coloured noise and height) processed again with 5 ms of CAN
latency added to the wheel speeds, each run's pad friction ±15 % per axle, anti-roll rates drawn
for the campaign (the rear's given in ``vehicle.toml`` as a lab would measure it, 10 % off with
10 % as its uncertainty; the front's estimated from the rim), in two worlds alike but for the
tire (``benchmarks/accuracy_wheel_load.py`` prints every figure):

**The estimators' own world** (Burckhardt's curve, the first-order relaxation) holds issue 15's
goals where the quantity is identifiable (wheel loads, their sum, μ_max, the force balance, the
CAN latency), the pads' friction within 3 %, and the stated intervals cover: μ_max 0.92, the
peak slip 0.91 (most intervals a bound only: the ABS phase rarely brackets the peak), the lags'
profile limits 1.0. The campaign's test of rise = fall rejects (truth: 9 ms against 0).

**The simulator's default world** (a Magic Formula set with its carcass's force dynamics, a
tire neither fit assumes) holds the wheel-load and brake-factor goals; μ_max misses 5 % (worst
10 %: Burckhardt's curve on a Magic Formula tire), and the intervals of μ_max and the peak slip,
which span the relaxation lengths the data cannot decide (``vehicle.toml``'s range), hold the
truth (at the nominal length alone μ_max's held it for about half the wheels); the
lag is off by up to 11 ms (the carcass's lag is not the fit's model), its profile limits still
hold the truth (most of them open above: a bound only, with no uncertainty), and the test of
rise = fall does not reject (truth: none).
"""

import numpy as np
import pytest

from brake_campaign.campaign.vehicle import load_vehicle_config
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.physical.campaign import read_truth, simulate_campaign
from brake_campaign.synthetic.physical.tire import TireParams
from brake_campaign.synthetic.wheel_force_accuracy import (
    GOALS,
    coverage,
    summary,
    wheel_force_errors,
)

pytestmark = pytest.mark.slow  # simulated campaigns, ingested and processed twice


def _pooled(out, gear="N", **world):
    sim = simulate_campaign(out / "campaigns", n_runs=6, seed=11, bad_run_share=0.0,
                            violation_share=0.0, write_frf=True, gear=gear, **world)
    rear = float(read_truth(out / "campaigns", sim.campaign_id)["anti_roll_rate_rear_npm"]
                 .iloc[0])
    measured = rear * (1 + 0.1 * np.random.default_rng(11).standard_normal())
    toml = sim.campaign_dir / "vehicle.toml"
    toml.write_text(f"anti_roll_rate_rear_npm = {measured:.1f}\n"
                    f"anti_roll_rate_rear_u_npm = {0.1 * measured:.1f}\n")
    run_campaign(sim.campaign_dir, out / "wh")
    return wheel_force_errors(out / "campaigns", out / "wh", sim.campaign_id, latency_s=0.005,
                              vehicle=load_vehicle_config(toml))


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    """The estimators' own world."""
    return _pooled(tmp_path_factory.mktemp("sim_forces"),
                   tire=TireParams(curve="burckhardt", transient="relaxation"))


@pytest.fixture(scope="module")
def default(tmp_path_factory):
    """The simulator's default world."""
    return _pooled(tmp_path_factory.mktemp("sim_forces_mf"))


def _abs(pooled, key):
    a = np.abs(np.asarray(pooled[key], dtype=float))
    assert np.isfinite(a).all(), key
    return a


def _coverage(pooled):
    return coverage(pooled).set_index("interval")["coverage"]


@pytest.mark.parametrize("figure", ["fz_dyn_rel", "steady_sum_rel", "mu_max_rel",
                                    "force_balance_rel", "can_latency_err_s", "bf_front_rel",
                                    "bf_rear_rel"])
def test_the_goals_met_at_every_run_and_wheel(own, figure):
    assert _abs(own, figure).max() <= GOALS[figure]


@pytest.mark.parametrize("figure", ["fz_dyn_rel", "steady_sum_rel", "can_latency_err_s",
                                    "bf_front_rel", "bf_rear_rel"])
def test_in_the_default_world_the_loads_and_the_pads_keep_their_goals(default, figure):
    assert _abs(default, figure).max() <= GOALS[figure]


def test_the_pads_friction_is_recovered_within_3_percent_in_both_worlds(own, default):
    # each run's pads are off Table 3.1's by up to 15 % per axle; the calibrated factors
    # against those the wheels had (disc temperature with it)
    for pooled in (own, default):
        assert _abs(pooled, "bf_front_rel").max() < 0.01
        assert _abs(pooled, "bf_rear_rel").max() < 0.03
        assert _abs(pooled, "sum_fb_rel").max() < 0.01
    assert _coverage(own)["bf_rear"] >= 0.9


def test_where_the_curve_is_the_fits_own_the_intervals_cover(own):
    cov = _coverage(own)
    assert cov["mu_max"] >= 0.9 and cov["slip_opt"] >= 0.85
    assert cov["lag_rise_profile"] >= 0.9 and cov["lag_fall_profile"] >= 0.9
    # most peak-slip intervals are bounds only: the ABS phase rarely brackets the peak
    assert np.mean(own["slip_opt_open"]) > 0.5
    table = summary(own).set_index("figure")
    assert not table.loc["slip_opt_abs", "met"]
    assert table.loc["slip_opt_abs", "median_abs"] <= GOALS["slip_opt_abs"]


def test_the_lags_asymmetry_is_tested_over_the_campaign(own, default):
    # the estimators' world: 9 ms for a rising load, none for a falling one
    assert own["lag_asymmetry_true_s"][0] > 5e-3 and own["lag_asymmetry_p"][0] < 0.01
    assert own["lag_asymmetry_s"][0] == pytest.approx(own["lag_asymmetry_true_s"][0], abs=3e-3)
    # the carcass's lag is the same both ways: the campaign does not reject rise = fall (with
    # six runs none may bound both lags, and there is then no test: p NaN, not a rejection)
    assert default["lag_asymmetry_true_s"][0] == 0.0
    assert not default["lag_asymmetry_p"][0] <= 0.05


def test_in_the_default_world_the_intervals_say_what_the_fit_cannot_know(default):
    # a Magic Formula tire: Burckhardt's peak misses by more than the goal, but the intervals
    # span the relaxation lengths the data cannot decide and hold the truth (at the nominal
    # σ alone they held it for about half the wheels); the lag's profile limits hold it too
    assert _abs(default, "mu_max_rel").max() > GOALS["mu_max_rel"]
    cov = _coverage(default)
    assert cov["mu_max"] >= 0.9 and cov["slip_opt"] >= 0.85
    assert cov["lag_rise_profile"] >= 0.8 and cov["lag_fall_profile"] >= 0.8


def test_the_abs_band_loses_the_swings_the_body_never_passed_on(own, default):
    # the load transfer low-passed at the pitch mode: the ABS band's std within a few % of the
    # true load's, where the instantaneous transfer put the deceleration's swings into it
    for pooled in (own, default):
        assert np.median(_abs(pooled, "fz_abs_std_rel")) < 0.02
        assert np.median(_abs(pooled, "fz_abs_std_instantaneous_rel")) > 3 * np.median(
            _abs(pooled, "fz_abs_std_rel"))


def test_the_steady_driving_load_coefficient_is_a_quarter_cars_and_measured_so(own):
    # a class B road at 100 km/h: about 0.1, not the 0.25 once reported (that is the std over
    # the whole moving record, the braking's load transfer in it)
    true = np.asarray(own["dlc_steady_true"])
    assert true.size == 24 and ((true > 0.05) & (true < 0.2)).all()
    assert _abs(own, "dlc_steady_abs").max() <= 0.01


def test_in_gear_the_engine_acts_on_the_front_wheels_until_the_clutch_opens(tmp_path):
    # runs in third gear, the clutch opening at a drawn time around the brake onset: the
    # front braking forces against the truth with the clutch's state, and with Table 3.1's
    # gear inertia on each wheel for the whole stop (as the processing did before)
    from brake_campaign.campaign.vehicle import VehicleConfig
    from brake_campaign.process import process_run
    from brake_campaign.synthetic.physical.campaign import read_true_signals
    from brake_campaign.warehouse import open_warehouse

    sim = simulate_campaign(tmp_path / "c", n_runs=3, seed=21, bad_run_share=0.0,
                            violation_share=0.0, gear="3")
    run_campaign(sim.campaign_dir, tmp_path / "wh")
    wh = open_warehouse(tmp_path / "wh")
    truth = read_truth(tmp_path / "c", sim.campaign_id).set_index("run_id")
    each_wheel = VehicleConfig(wheel_inertia_front_kgm2={"N": 3.1, "3": 3.1})
    for run_id, tr in truth.iterrows():
        sig = wh.signals(str(run_id), campaign_id=sim.campaign_id).reset_index()
        ts = read_true_signals(tmp_path / "c", sim.campaign_id, str(run_id))
        t = sig["time_s"].to_numpy()
        coupled = (t > tr["t_brake_onset_s"] + 0.05) & (t < tr["t_clutch_s"])
        after = (t > tr["t_clutch_s"] + 0.1) & (t < tr["t_clutch_s"] + 1.0)
        rms = []
        for veh in (None, each_wheel):
            d = process_run(sig, reflector_gap_m=float(tr["reflector_gap_m"]),
                            nominal_speed_mps=100 / 3.6,
                            runsheet_row={"run_id": run_id, "strategy": tr["strategy"],
                                          "gear": tr["gear"]}, weather=None,
                            held_constant={}, track_heading_deg=0.0, vehicle=veh).derived
            rms.append([float(np.sqrt(np.nanmean((d["fb_fl_n"].to_numpy()[m]
                                                  - ts["fx_contact_fl_n"].to_numpy()[m]) ** 2)))
                        for m in (coupled, after)])
        (new_c, new_a), (old_c, old_a) = rms
        assert new_c < 200 and new_a < 120                  # newtons, of some 6 kN
        assert new_c < old_c and new_a < 0.3 * old_a
