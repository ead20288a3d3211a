"""Reflector edges through the light barrier's front end
(brake_campaign.process.speed.edge_frontend)."""

import numpy as np
import pytest
from scipy import signal

from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.speed.edge_frontend import fit_edges, ramp_response
from brake_campaign.process.speed.events import find_pulses
from brake_campaign.synthetic.physical import realistic

FS = 2000.0


def test_ramp_response_is_the_first_order_filter_of_a_ramp():
    """The closed form against a fine numerical first-order filter of the ramp."""
    fs_fine = 2e6
    t = np.arange(0, 3e-3, 1 / fs_fine)
    ramp = np.clip((t - 1e-3) / 0.2e-3, 0, 1)
    b, a = signal.bilinear([1.0], [0.15e-3, 1.0], fs=fs_fine)
    numeric = signal.lfilter(b, a, ramp)
    np.testing.assert_allclose(ramp_response(t, 1e-3, 0.2e-3, 0.15e-3), numeric, atol=2e-4)
    # limits: no filter gives the ramp, no ramp the step response
    np.testing.assert_allclose(ramp_response(t, 1e-3, 0.2e-3, 0.0), ramp)
    step = ramp_response(t, 1e-3, 0.0, 0.15e-3)
    assert step[t < 1e-3].max() == 0 and step[-1] == pytest.approx(1 - np.exp(-2e-3 / 0.15e-3))


def _runs(n, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(0, 3.0, 1 / FS)
    for _ in range(n):
        v = rng.uniform(26.5, 29.0)
        tau, beam = rng.uniform(0.1e-3, 0.3e-3), rng.uniform(0.003, 0.008)
        t1 = rng.uniform(1.0, 1.1)
        t2 = t1 + 5.0 / v
        w1, w2 = rng.uniform(0.035, 0.05, 2)
        x, _ = realistic.light_barrier_v(
            t, [(t1, t1 + w1 / v), (t2, t2 + w2 / v)], [v, v], rng,
            low_v=0.2 + 0.02 * rng.standard_normal(), high_v=4.5 + 0.02 * rng.standard_normal(),
            tau_s=tau, beam_width_m=beam, noise_sd_v=0.02, sunlight_max_v=0.3,
            sunlight_period_s=(2.0, 20.0))
        yield t, x, v, np.array([t1, t2])


def test_front_end_edges_are_within_a_tenth_of_a_millisecond_where_midpoints_are_late():
    o = ProcessOptions()
    fit_err, mid_err, within = [], [], []
    for t, x, v, true in _runs(60, seed=3):
        pulses = find_pulses(t, x, o)
        assert len(pulses) == 2
        fit = fit_edges(t, x, pulses, ramp_s=o.light_barrier_beam_width_m / v,
                        ramp_u_s=o.light_barrier_beam_width_u_m / v,
                        tau_prior_s=o.light_barrier_tau_s, tau_prior_u_s=o.light_barrier_tau_u_s)
        assert fit.problem == ""
        err = np.array(fit.edge_times_s) - true
        fit_err.append(err)
        mid_err.append(np.array([p.edge_time_s for p in pulses]) - true)
        within.append(np.abs(err) <= 1.96 * np.array(fit.edge_uncertainties_s))
        assert 0.05e-3 < fit.tau_s < 0.4e-3
    fit_err, mid_err = np.array(fit_err), np.array(mid_err)
    assert np.abs(fit_err).max() <= 1e-4
    assert abs(fit_err.mean()) < 10e-6
    assert mid_err.mean() > 1e-4              # the front end delays the midpoint crossing
    assert 0.8 <= np.mean(within) <= 1.0      # the stated uncertainties are of the right size


@pytest.mark.parametrize("free_ramp", [True, False])
def test_the_residuals_of_all_pulses_at_once_fit_as_the_loop_over_them_to_the_bit(
        free_ramp, monkeypatch):
    from brake_campaign.process.speed import edge_frontend

    o = ProcessOptions()
    runs = list(_runs(8, seed=5))
    prior = dict(tau_prior_s=o.light_barrier_tau_s, tau_prior_u_s=o.light_barrier_tau_u_s)
    # a held ramp where the pulses have it: the one a fit with a free ramp finds
    ramps = [fit_edges(t, x, find_pulses(t, x, o), ramp_s=o.light_barrier_beam_width_m / v,
                       ramp_u_s=o.light_barrier_beam_width_u_m / v, **prior).ramp_s
             for t, x, v, _ in runs]
    fits = {}
    for at_once in (True, False):
        monkeypatch.setattr(edge_frontend, "_AT_ONCE", at_once)
        fits[at_once] = [fit_edges(
            t, x, find_pulses(t, x, o),
            ramp_s=o.light_barrier_beam_width_m / v if free_ramp else ramp,
            ramp_u_s=o.light_barrier_beam_width_u_m / v if free_ramp else 0.0, **prior)
            for (t, x, v, _), ramp in zip(runs, ramps, strict=True)]
    assert all(f.problem == "" for f in fits[True])
    assert repr(fits[True]) == repr(fits[False])  # every float to its last bit


def test_a_pulse_with_missing_samples_is_not_fitted():
    o = ProcessOptions()
    t, x, v, _ = next(_runs(1, seed=4))
    pulses = find_pulses(t, x, o)
    x = x.copy()
    x[pulses[1].fall_index + 1] = np.nan
    fit = fit_edges(t, x, pulses, ramp_s=0.2e-3, tau_prior_s=0.2e-3, tau_prior_u_s=0.06e-3)
    assert "missing samples" in fit.problem and fit.edge_times_s == ()
