"""The pipeline against the physical simulator's ground truth (issue 4's accuracy targets).

The simulated rim has dynamics of its own, not the default model the processing knows: with
the campaign's transfer function (a rig measurement of those dynamics) the contact-patch
target must be met; without it the processing falls back to the default model, says so in the
runs table, and is only measured, not held to the target.
"""

import pytest

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.process.rim_transfer import DEFAULT_MODEL
from brake_campaign.synthetic.accuracy import compare_with_truth
from brake_campaign.synthetic.physical.campaign import simulate_campaign

pytestmark = pytest.mark.slow  # every test needs the simulated campaign processed


def _compare(out, *, n_runs, write_frf):
    truth = simulate_campaign(out / "campaigns", n_runs=n_runs, seed=11, bad_run_share=0.0,
                              violation_share=0.0, write_frf=write_frf)
    result = run_campaign(truth.campaign_dir, out / "wh")
    return result, compare_with_truth(out / "wh", out / "campaigns", truth.campaign_id)


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    return _compare(tmp_path_factory.mktemp("sim"), n_runs=9, write_frf=True)


@pytest.fixture(scope="module")
def compared_without_frf(tmp_path_factory):
    return _compare(tmp_path_factory.mktemp("sim_nofrf"), n_runs=3, write_frf=False)


def test_every_simulated_run_is_processed(compared):
    result, comparison = compared
    assert [o.status for o in result.outcomes] == ["ok"] * 9
    assert len(comparison.errors) == 9


def test_accuracy_targets_are_met_against_ground_truth(compared):
    _, comparison = compared
    assert comparison.failures == []
    s = comparison.summary
    assert s["braking_distance_m"]["median_abs"] <= 0.05
    assert s["calibration_factor"]["max_abs"] <= 1e-3
    assert s["rim_clock_offset_s"]["max_abs"] <= 0.2e-3
    assert s["fz_error_ratio"]["value"] <= 0.5
    # a measured response of other dynamics than the inverted model: good, but not exact
    assert s["fz_error_ratio"]["value"] > 0.01


def test_runs_table_names_the_transfer_function_used(compared, compared_without_frf):
    for (result, comparison), expected in (
            (compared, "measured: transfer/rim_fz_frf.csv"),
            (compared_without_frf, DEFAULT_MODEL.name)):
        assert result.runs["transfer_function"].tolist() == [expected] * len(result.runs)
        assert comparison.errors["transfer_function"].eq(expected).all()
        assert comparison.transfer_functions == [expected]
    assert "default" in DEFAULT_MODEL.name


def test_without_the_measured_response_the_default_model_is_measured_not_trusted(
        compared, compared_without_frf):
    _, measured = compared
    _, fallback = compared_without_frf
    ratio = fallback.summary["fz_error_ratio"]["value"]
    assert ratio > 2 * measured.summary["fz_error_ratio"]["value"]
    # only the contact-patch target may be missed, and the miss names the default model
    assert all(f.startswith("contact-patch Fz (" + DEFAULT_MODEL.name) for f in fallback.failures)
    assert bool(fallback.failures) == (ratio > 0.5)
