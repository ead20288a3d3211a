"""The deceleration the wheel-force steps use, against the physical simulator's truth.

Four simulated runs (seed 12, the realistic sensors: a Correvit whose scale follows its height
above the road, the campaign's sensitivity drawn, here 0.084 per metre, and the body pitched
by 7-8 cm at the sensor while braking) in the estimators' own tire world. The campaign's
pooled sensitivity corrects the runs table after the runs are processed; the forces are
computed within a run, from the speed corrected with that run's own estimate. Uncorrected,
Σ F_B = m a came out 0.7-1.0 % low against the true contact forces and the rear brake factor
2-3 % low.
"""

import numpy as np
import pytest

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.physical.campaign import read_truth, simulate_campaign
from brake_campaign.synthetic.physical.tire import TireParams
from brake_campaign.synthetic.wheel_force_accuracy import wheel_force_errors

pytestmark = pytest.mark.slow  # a simulated campaign, ingested and processed twice


@pytest.fixture(scope="module")
def pitched(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim_decel")
    sim = simulate_campaign(out / "campaigns", n_runs=4, seed=12, bad_run_share=0.0,
                            violation_share=0.0, write_frf=True,
                            tire=TireParams(curve="burckhardt", transient="relaxation"))
    truth = read_truth(out / "campaigns", sim.campaign_id)
    run_campaign(sim.campaign_dir, out / "wh")
    return truth, wheel_force_errors(out / "campaigns", out / "wh", sim.campaign_id,
                                     latency_s=0.005)


def test_the_campaign_is_one_whose_correvit_reads_the_pitch(pitched):
    truth, _ = pitched
    # the uncorrected speed would be off by c dh: more than the forces' 0.5 % below
    c_dh = truth["sensor_correvit_height_per_m"] * truth["correvit_height_change_mean_m"]
    assert (np.abs(c_dh) > 0.005).all()


def test_the_braking_forces_sum_to_the_true_ones(pitched):
    _, pooled = pitched
    # the force balance's m a against the simulator's contact forces
    assert np.abs(pooled["sum_fb_rel"]).max() < 0.005
    assert np.abs(pooled["bf_rear_rel"]).max() < 0.03
    assert np.nanmean(pooled["covered_mu_max"]) >= 0.9
