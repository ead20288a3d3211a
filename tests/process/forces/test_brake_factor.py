"""Brake factors calibrated per run (brake_campaign.process.forces.brake_factor) on cases with
a known answer."""

import math

import numpy as np
import pytest

from brake_campaign.process.forces.brake_factor import (
    block_length,
    front_factor_from_rim,
    rear_factor_from_balance,
    slope_with_jackknife,
)

DT = 2e-3


def _abs_pressure(t, rng):
    """A wheel-brake pressure with ABS swings at about 7 Hz [bar]."""
    return 70 + 35 * np.sin(2 * np.pi * 7 * t) + 10 * np.sin(2 * np.pi * 2.1 * t + 1) \
        + rng.normal(0, 0.2, t.size)


def test_the_slope_goes_through_the_origin_and_its_jackknife_sees_the_noise():
    rng = np.random.default_rng(1)
    x = rng.uniform(20, 120, 4000)
    y = 23.0 * x + rng.normal(0, 40.0, x.size)
    b, u, k = slope_with_jackknife(x, y, 200)
    assert k == 20 and b == pytest.approx(23.0, abs=4 * u)
    # white noise: the jackknife agrees with the textbook standard error of the slope
    assert u == pytest.approx(40.0 / math.sqrt(float(x @ x)), rel=0.5)
    assert math.isnan(slope_with_jackknife(x[:100], y[:100], 60)[1])   # one block: no u


def test_the_front_factor_comes_back_from_the_rim_torque():
    rng = np.random.default_rng(2)
    t = np.arange(0, 1.6, DT)
    p = _abs_pressure(t, rng)
    k_true, j_in, j_out, r = 21.7, 0.3, 1.0, 0.3055
    om_dot = -80 * np.sin(2 * np.pi * 7 * t + 0.6) - 30.0       # the wheel's ABS swings
    fz = 6000 + 300 * np.sin(2 * np.pi * 1.3 * t)
    roll = 0.011 * fz * r
    # the tire's torque balances brake, inertia and rolling: F r = M_B + J dw/dt + f_R F_z r
    tire_torque = k_true * p + (j_in + j_out) * om_dot + roll
    my = -tire_torque + j_out * om_dot + rng.normal(0, 2.0, t.size)
    sel = np.ones(t.size, bool)
    block = block_length(t.size, (1 / 7) / DT, cycles=1)
    k, u, n = front_factor_from_rim(my, p, om_dot, sel, inboard_inertia_kgm2=j_in,
                                    rolling_torque_nm=roll, block_samples=block)
    assert n >= 3 and k == pytest.approx(k_true, rel=1e-3) and abs(k - k_true) < 4 * u + 1e-3
    # the inertia inboard of the sensor matters: the ABS correlates dw/dt with the pressure
    k0, _, _ = front_factor_from_rim(my, p, om_dot, sel, inboard_inertia_kgm2=0.0,
                                     rolling_torque_nm=roll, block_samples=block)
    assert abs(k0 / k_true - 1) > 0.005
    # and while the clutch is coupled, the engine's share through the differential
    engine = 0.9 * (om_dot + om_dot)
    k_e, _, _ = front_factor_from_rim(my - engine, p, om_dot, sel, inboard_inertia_kgm2=j_in,
                                      engine_torque_nm=engine, rolling_torque_nm=roll,
                                      block_samples=block)
    assert k_e == pytest.approx(k_true, rel=1e-3)


def test_the_rear_factor_closes_the_balance():
    rng = np.random.default_rng(3)
    t = np.arange(0, 2.0, DT)
    p_rear = 2 * (40 + 15 * np.sin(2 * np.pi * 6 * t)) + rng.normal(0, 0.3, t.size)
    k_rear, r = 9.3, 0.3055
    front = 11000 + 800 * np.sin(2 * np.pi * 6.5 * t)
    rest = 30 + 20 * np.sin(2 * np.pi * 6 * t + 1)
    target = front + rest + k_rear * p_rear / r + rng.normal(0, 50, t.size)
    k, u, n = rear_factor_from_balance(target, front, rest, p_rear, r_eff_m=r,
                                       block_samples=200)
    assert n == 5 and k == pytest.approx(k_rear, rel=2e-3) and u < 0.05 * k_rear
    # a front force 1 % high takes about 3 % from the rear: the front's share is large
    k_hi, _, _ = rear_factor_from_balance(target, 1.01 * front, rest, p_rear, r_eff_m=r,
                                          block_samples=200)
    assert k_hi / k - 1 == pytest.approx(-0.01 * np.mean(front) * r / (k * np.mean(p_rear)),
                                         rel=0.05)
