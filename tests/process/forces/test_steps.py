"""The wheel-force steps on an analytic run (brake_campaign.process.forces.steps)."""


import numpy as np
import pytest

from brake_campaign.process import ProcessOptions, process_run
from brake_campaign.synthetic.analytic_run import AnalyticRunSpec, analytic_run


@pytest.mark.parametrize("delay_s", [0.0, 0.2])
def test_analytic_run_gives_the_levers_and_balanced_forces(delay_s):
    spec = AnalyticRunSpec(delay_s=delay_s)
    df, truth = analytic_run(spec)
    r = process_run(df, reflector_gap_m=spec.reflector_gap_m,
                    nominal_speed_mps=spec.initial_speed_mps, runsheet_row={"run_id": "a"},
                    weather=None, held_constant={}, track_heading_deg=0.0,
                    options=ProcessOptions.for_ideal_sensors())  # an analytic run's sensors
    m = r.metrics
    t_c = delay_s + (truth.stopping_time_s - delay_s) / 2
    # the pipeline's distance and stopping time are exact to ~1e-7 relative here
    assert m["deceleration_centroid_trigger_s"] == pytest.approx(t_c, rel=1e-6)
    assert m["deceleration_centroid_ratio_trigger"] == pytest.approx(
        t_c / truth.stopping_time_s, rel=1e-6)
    # from the onset (the pressure rise), whose delay to the deceleration is what is left of
    # the trigger's
    t_on = next(e["time_s"] for e in r.events if e["kind"] == "pressure_rise")
    lag = spec.trigger_s + delay_s - t_on
    t_stop = m["stopping_time_onset_s"]
    if lag >= 0:
        assert m["deceleration_centroid_s"] == pytest.approx(lag + (t_stop - lag) / 2,
                                                             rel=1e-4)
    assert m["braking_distance_onset_m"] == pytest.approx(
        m["deceleration_centroid_ratio"] * m["speed_at_onset_mps"] ** 2
        / m["mean_deceleration_onset_mps2"], abs=1e-9)
    assert abs(m["braking_force_balance_rel"]) < 0.05
    for w in ("fl", "fr", "rl", "rr"):
        assert np.isfinite(r.derived[f"fz_{w}_n"]).all()


def test_phi_is_one_half_for_a_constant_deceleration_from_the_onset():
    # the pressure rises at the instant the constant deceleration starts: from that onset
    # phi = (s / v) / T = (v / 2a) / (v / a) = 1/2, whatever the trigger's delay
    spec = AnalyticRunSpec(delay_s=0.2, pressure_delay_s=0.2, pressure_gradient_barps=1e6)
    df, _ = analytic_run(spec)
    r = process_run(df, reflector_gap_m=spec.reflector_gap_m,
                    nominal_speed_mps=spec.initial_speed_mps, runsheet_row={"run_id": "a"},
                    weather=None, held_constant={}, track_heading_deg=0.0,
                    options=ProcessOptions.for_ideal_sensors())
    m = r.metrics
    assert m["deceleration_centroid_ratio"] == pytest.approx(0.5, abs=1e-4)
    assert m["mean_deceleration_onset_mps2"] == pytest.approx(spec.deceleration_mps2, rel=1e-3)
    # from the trigger the braking machine's 0.2 s push it above
    assert m["deceleration_centroid_ratio_trigger"] > 0.52


def test_the_relaxation_lengths_profiles_give_the_union_of_their_intervals():
    from brake_campaign.process.forces.peak_profile import PeakProfile
    from brake_campaign.process.forces.steps import _union_profile

    nominal = PeakProfile(0.12, 0.20, 1.00, 1.04, (0.0, 2.0, 9.0), 5.0)
    low = PeakProfile(0.10, 0.18, 0.97, 1.01, (1.0, 0.5, 4.0), 6.0)
    high = PeakProfile(0.13, np.nan, 1.02, 1.08, (3.0, 0.0, 12.0), 4.0)
    u = _union_profile([nominal, low, high])
    assert (u.slip_lo, u.mu_lo, u.mu_hi) == (0.10, 0.97, 1.08)
    assert np.isnan(u.slip_hi) and not u.bracketed       # open at any σ: open
    assert u.dchi2 == (0.0, 0.0, 4.0) and u.tau == 5.0    # the envelope; the nominal's τ
    assert _union_profile([nominal]) == nominal
