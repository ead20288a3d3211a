"""The anti-roll coupling in the wheel-load model (brake_campaign.process.forces.anti_roll)."""

import numpy as np
import pytest

from brake_campaign.process.forces.anti_roll import anti_roll_loads_n, estimate_rate

FS = 2000.0


def test_the_rate_comes_back_from_a_residual_in_its_band():
    rng = np.random.default_rng(4)
    t = np.arange(0, 3.0, 1 / FS)
    diff = 0.004 * np.sin(2 * np.pi * 1.7 * t) + 0.002 * np.sin(2 * np.pi * 5.3 * t + 1)
    k = 12_000.0
    # the model's own slow error and a hop-band error the estimate must not take up
    residual = (k * diff + 80 * t + 150 * np.sin(2 * np.pi * 13 * t)
                + rng.normal(0, 20.0, t.size))
    est, u, dof = estimate_rate(residual, diff, FS)
    # 2 B T independent values of the 0.5-3 Hz band over 3 s
    assert dof == pytest.approx(15.0) and est == pytest.approx(k, rel=0.02)
    assert abs(est - k) < 4 * u
    # two windows, each band-limited on its own, that agree: no Birge inflation
    est2, u2, dof2 = estimate_rate(np.concatenate((residual, residual + 500)),
                                   np.concatenate((diff, diff)), FS,
                                   segments=[t.size, t.size])
    assert est2 == pytest.approx(est, rel=1e-6) and dof2 == pytest.approx(30.0)
    assert u2 == pytest.approx(u * np.sqrt(14 / 29), rel=1e-6)


def test_windows_that_disagree_widen_the_rate():
    # the model errs differently in two windows: one window's residual holds a part of the
    # travel difference the element does not cause; the windows' slopes scatter beyond their
    # uncertainties and the common one's is raised by their Birge ratio
    rng = np.random.default_rng(5)
    t = np.arange(0, 3.0, 1 / FS)
    diff = 0.004 * np.sin(2 * np.pi * 1.7 * t)
    noise = [rng.normal(0, 20.0, t.size) for _ in range(2)]
    alike = np.concatenate((12_000 * diff + noise[0], 12_000 * diff + noise[1]))
    apart = np.concatenate((12_000 * diff + noise[0], 9_000 * diff + noise[1]))
    both = np.concatenate((diff, diff))
    _, u_alike, _ = estimate_rate(alike, both, FS, segments=[t.size, t.size])
    est, u_apart, _ = estimate_rate(apart, both, FS, segments=[t.size, t.size])
    assert est == pytest.approx(10_500, rel=0.01)
    assert u_apart > 10 * u_alike and abs(est - 12_000) < 2 * u_apart


def test_the_loads_push_the_more_compressed_wheel_down():
    s = [np.array([0.01, 0.0]), np.array([0.0, 0.0]), np.array([0.0, 0.02]), None]
    fl, fr, rl, rr = anti_roll_loads_n(s, (10_000.0, 8_000.0))
    assert fl.tolist() == [100.0, 0.0] and fr.tolist() == [-100.0, -0.0]
    assert rl is None and rr is None        # no travel at RR: no term at either rear wheel
    assert all(x is None for x in anti_roll_loads_n(s, (float("nan"), float("nan"))))
