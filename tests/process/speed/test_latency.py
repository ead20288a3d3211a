"""The Correvit's latency from the accelerometer (brake_campaign.process.speed.latency)."""

import numpy as np
import pytest

from brake_campaign.process.speed.latency import ar1_coefficient, estimate_latency
from brake_campaign.synthetic.analytic_run import AnalyticRunSpec, analytic_run
from brake_campaign.synthetic.physical.realistic import coloured_noise

FS = 2000.0


def _run(latency_s, *, noise_mps=0.03, seed=0):
    """An analytic braking whose Correvit is ``latency_s`` late, with AR(1) noise (10 ms),
    and a band-limited accelerometer (a real one is no ideal step)."""
    spec = AnalyticRunSpec(correvit_scale=1.0, abs_frequency_hz=8.0)
    df, truth = analytic_run(spec)
    t = df["time_s"].to_numpy()
    v = np.interp(t - latency_s, t, df["speed_correvit_mps"].to_numpy())
    rng = np.random.default_rng(seed)
    v = v + coloured_noise(t.size, FS, noise_mps, 0.010, rng)
    # ABS ripple in the deceleration makes the estimate sharper; on both signals
    braking = (t > spec.trigger_s + spec.delay_s) & (t < truth.t_standstill_s)
    ripple = np.where(braking, 1.5 * np.sin(2 * np.pi * 7.0 * t), 0.0)
    a = df["a_x_body_mps2"].to_numpy() + ripple
    v = v + np.interp(t - latency_s, t, np.cumsum(ripple) / FS)
    a = a + 0.05 * rng.standard_normal(t.size)
    onset = spec.trigger_s + spec.delay_s
    return t, v, a, onset, truth.t_standstill_s


def test_the_lag_one_autocorrelation_of_first_order_noise_is_found():
    t = np.arange(0, 2.0, 1 / FS)
    x = 27.0 + 0.2 * t + coloured_noise(t.size, FS, 0.03, 0.010, np.random.default_rng(1))
    assert ar1_coefficient(t, x, 0.0, 2.0) == pytest.approx(np.exp(-0.5 / 10), abs=0.02)


@pytest.mark.parametrize("latency_s", [0.0, 0.002, -0.0015])
def test_a_known_latency_is_found_within_its_uncertainty(latency_s):
    t, v, a, onset, stop = _run(latency_s)
    rho = ar1_coefficient(t, v, onset - 2.0, onset - 0.2)
    est = estimate_latency(t, v, a, t_from_s=onset - 0.3, t_to_s=stop - 0.2, ar1=rho)
    assert est.problem == ""
    assert 0 < est.latency_u_s < 1e-3
    assert abs(est.latency_s - latency_s) <= 3 * est.latency_u_s + 0.3e-3   # sampled step


def test_the_stated_uncertainty_matches_the_scatter():
    errors, us = [], []
    for seed in range(12):
        t, v, a, onset, stop = _run(0.002, seed=seed)
        rho = ar1_coefficient(t, v, onset - 2.0, onset - 0.2)
        est = estimate_latency(t, v, a, t_from_s=onset - 0.3, t_to_s=stop - 0.2, ar1=rho)
        errors.append(est.latency_s - 0.002)
        us.append(est.latency_u_s)
    ratio = np.std(errors) / np.median(us)
    assert 0.5 < ratio < 2.0


def test_no_window_or_no_minimum_is_said():
    t, v, a, onset, stop = _run(0.0)
    assert "no braking window" in estimate_latency(t, v, a, t_from_s=onset, t_to_s=onset + 0.1,
                                                   ar1=0.9).problem
    late = np.interp(t - 0.05, t, v)          # 50 ms late, searched within 10 ms
    est = estimate_latency(t, late, a, t_from_s=onset - 0.3, t_to_s=stop - 0.2, ar1=0.9)
    assert "no minimum" in est.problem and np.isnan(est.latency_s)


def _pitching(t, a, onset):
    """A height change that follows the deceleration through a damped 1.3 Hz body mode (the
    rear rises ~7 cm at 10 m/s²), zero before the onset, as the suspension travels give it."""
    from scipy.signal import lfilter

    w, zeta, dt = 2 * np.pi * 1.3, 0.4, 1 / FS
    decel = np.where(t > onset - 0.05, -a, 0.0)
    # a second-order low-pass by the bilinear transform
    k = 2 / dt
    b = np.array([w * w, 2 * w * w, w * w])
    den = np.array([k * k + 2 * zeta * w * k + w * w, 2 * w * w - 2 * k * k,
                    k * k - 2 * zeta * w * k + w * w])
    return 0.007 * lfilter(b / den[0], den / den[0], decel)


@pytest.mark.parametrize("c", [0.0, 0.10, -0.05])
def test_latency_and_height_sensitivity_are_found_together(c):
    """The speed read ``L`` late with a scale ``1 − c Δh``: the joint fit finds both within
    their uncertainties, and its height estimate tells no sensitivity from 0.1 % per cm."""
    latency = 0.002
    found = []
    for seed in range(4):
        t, v_late, a, onset, stop = _run(latency, seed=seed)
        dh = _pitching(t, a, onset)
        v = v_late * (1 - c * np.interp(t - latency, t, dh))
        rho = ar1_coefficient(t, v, onset - 2.0, onset - 0.2)
        est = estimate_latency(t, v, a, t_from_s=onset - 0.3, t_to_s=stop - 0.2, ar1=rho,
                               height_change_m=dh)
        assert est.problem == "" and est.joint
        assert -1 < est.correlation < 1
        assert abs(est.height_per_m - c) <= 3 * est.height_u_per_m + 1e-3, seed
        assert abs(est.latency_s - latency) <= 3 * est.latency_u_s + 0.3e-3, seed
        found.append((est.height_per_m, est.height_u_per_m))
    mean = np.mean([f[0] for f in found])
    u = np.median([f[1] for f in found]) / 2
    assert abs(mean - c) < 3 * u
    assert 0.1 / u > 10          # 0.1 per metre is more than ten of its uncertainties


def test_the_speed_in_the_height_regressor_is_the_smoothed_one():
    """The raw speed's noise in the regressor would bias the sensitivity towards zero; the
    smoothed speed does not (the fit recovers 0.1 per metre within 5 % on average)."""
    ests, raw = [], []
    for seed in range(6):
        t, v_late, a, onset, stop = _run(0.0, seed=20 + seed)
        dh = _pitching(t, a, onset)
        v = v_late * (1 - 0.10 * dh)
        rho = ar1_coefficient(t, v, onset - 2.0, onset - 0.2)
        for out, hz in ((ests, 10.0), (raw, 1000.0)):     # 1 kHz: the raw speed, unfiltered
            out.append(estimate_latency(t, v, a, t_from_s=onset - 0.3, t_to_s=stop - 0.2,
                                        ar1=rho, height_change_m=dh,
                                        smoothing_hz=hz).height_per_m)
    assert np.mean(ests) == pytest.approx(0.10, rel=0.05)
    assert np.mean(raw) < 0.09


def test_dropouts_are_left_out_of_the_fit():
    t, v, a, onset, stop = _run(0.002, seed=3)
    valid = np.ones(t.size, dtype=bool)
    gap = (t > onset + 0.2) & (t < onset + 0.5)
    valid[gap] = False
    broken = v.copy()
    broken[gap] = np.interp(t[gap], t[~gap], v[~gap])     # a linear bridge across a braking
    rho = ar1_coefficient(t, v, onset - 2.0, onset - 0.2)
    est = estimate_latency(t, broken, a, t_from_s=onset - 0.3, t_to_s=stop - 0.2, ar1=rho,
                           valid=valid)
    assert abs(est.latency_s - 0.002) <= 3 * est.latency_u_s + 0.3e-3
