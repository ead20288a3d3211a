"""Wheel-load dynamics per band (brake_campaign.process.forces.load_dynamics)."""

import math

import numpy as np
import pytest

from brake_campaign.process.forces.load_dynamics import band_std, load_dynamics, load_transfer_n

FS = 2000.0


def test_load_transfer_removal_is_exact_on_a_ramp():
    t = np.arange(0, 2, 1 / FS)
    decel = np.clip(t / 0.5, 0, 1) * 9.0
    transfer = load_transfer_n(decel, mass_kg=1700, cg_height_m=0.52, wheelbase_m=2.61,
                               front=True)
    assert transfer[-1] == pytest.approx(1700 * 0.52 * 9.0 / (2 * 2.61), rel=1e-12)
    fz = 4700.0 + transfer
    dyn = load_dynamics(fz, FS, 4700.0, transfer)
    assert dyn.dynamic_std_n == pytest.approx(0.0, abs=1e-9)
    assert all(x == pytest.approx(0.0, abs=1e-9) for x in dyn.band_std_n.values())
    # a 5 Hz load swing of 300 N amplitude lands in the ABS band; the segment's linear
    # detrend takes ~2 % of a sine's power over ten periods, the mirror a little leakage
    fz2 = fz + 300.0 * np.sin(2 * np.pi * 5.0 * t)
    dyn2 = load_dynamics(fz2, FS, 4700.0, transfer)
    assert dyn2.band_std_n["abs"] == pytest.approx(300 / math.sqrt(2), rel=0.03)
    assert dyn2.band_std_n["body"] < 0.2 * dyn2.band_std_n["abs"]   # the ends leak a little
    assert dyn2.band_std_n["hop"] < 0.1 * dyn2.band_std_n["abs"]
    assert dyn2.dlc == pytest.approx(dyn2.dynamic_std_n / 4700, rel=1e-12)
    assert band_std(fz2 - transfer, FS, 0.5, 20) == pytest.approx(dyn2.dynamic_std_n, rel=1e-9)


def test_the_pitch_mode_of_the_processing_is_the_simulators():
    from brake_campaign.campaign.vehicle import default_vehicle
    from brake_campaign.process.forces.load_dynamics import body_pitch_frequency_hz
    from brake_campaign.synthetic.physical.vehicle import modal_analysis

    sim = next(m.frequency_hz for m in modal_analysis() if m.kind == "pitch")
    assert body_pitch_frequency_hz(default_vehicle()) == pytest.approx(sim, rel=0.05)


def test_the_load_transfer_is_removed_below_the_pitch_mode_only():
    # a deceleration with ABS swings: the body passes on its mean, not its 7 Hz swings; the
    # instantaneous transfer put them into the ABS band of a wheel load that never had them
    from brake_campaign.campaign.vehicle import default_vehicle
    from brake_campaign.process._signal import lowpass
    from brake_campaign.process.forces.load_dynamics import body_pitch_frequency_hz

    fs = 2000.0
    t = np.arange(0, 3.0, 1 / fs)
    decel = 9.0 + 1.5 * np.sin(2 * np.pi * 7 * t)
    veh = default_vehicle()
    passed = lowpass(decel, fs, body_pitch_frequency_hz(veh))
    kw = dict(mass_kg=veh.mass_kg, cg_height_m=veh.cg_height_m, wheelbase_m=veh.wheelbase_m,
              front=True)
    fz = 4700 + load_transfer_n(passed, **kw) + 200 * np.sin(2 * np.pi * 5 * t + 1)
    instantaneous = band_std(fz - load_transfer_n(decel, **kw), fs, 3.0, 8.0)
    low_passed = band_std(fz - load_transfer_n(passed, **kw), fs, 3.0, 8.0)
    assert low_passed == pytest.approx(200 / math.sqrt(2), rel=0.02)
    assert instantaneous > 1.5 * low_passed
