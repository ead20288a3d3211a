"""The vehicle's figures (brake_campaign.campaign.vehicle): documented keys, strict
vehicle.toml, the damper lines."""


import numpy as np
import pytest

from brake_campaign.campaign.vehicle import (
    VehicleConfig,
    default_vehicle,
    load_vehicle_config,
    parse_vehicle_config,
    vehicle_registry,
)
from brake_campaign.errors import ConfigError


def test_every_vehicle_key_is_documented_with_unit_and_default():
    reg = vehicle_registry()
    fields = set(VehicleConfig.model_fields)
    assert set(reg) == fields
    v = default_vehicle().model_dump()
    for key, spec in reg.items():
        assert spec["unit"] and spec["source"] and spec["description"]
        # a calibration input without a source for a default has none: None, and says so
        assert v[key] == spec.get("default"), key
        assert "default" in spec or "optional" in spec["source"], key


def test_vehicle_toml_unknown_key_is_an_error_with_a_hint(tmp_path):
    path = tmp_path / "vehicle.toml"
    path.write_text("mass_kg = 1650\nspring_rate_frnt_npm = 1.0\n")
    with pytest.raises(ConfigError, match=r"vehicle.toml.*spring_rate_frnt_npm: unknown key; "
                                          r"did you mean 'spring_rate_front_npm'"):
        load_vehicle_config(path)
    with pytest.raises(ConfigError, match="mass_kg"):
        parse_vehicle_config({"mass_kg": -3.0}, file="vehicle.toml")
    assert parse_vehicle_config({"mass_kg": 1650}, file="v").mass_kg == 1650.0


def test_damper_lines_reproduce_the_simulator_and_interpolate_in_the_current():
    from brake_campaign.synthetic.physical.damper import DamperParams, damper_force_n

    d = DamperParams()
    lines = default_vehicle().damper_front
    v = np.linspace(-2.0, 2.0, 41)
    for current in (0.0, 0.4, 1.6):
        sim = [damper_force_n(x, current, d.c_compression_hard_front_nspm,
                              d.rebound_compression_ratio, d.hard_soft_spread,
                              d.knee_velocity_mps, d.degressive_ratio, d.current_soft_a)
               for x in v]
        ours = lines.force_n(v, current / 1.6)
        np.testing.assert_allclose(ours, sim, atol=1e-3)


def test_the_relaxation_length_lies_within_its_range():
    v = default_vehicle()
    assert (v.tire_relaxation_length_lo_m <= v.tire_relaxation_length_m
            <= v.tire_relaxation_length_hi_m)
    with pytest.raises(ConfigError, match="tire_relaxation_length_m lies within its range"):
        parse_vehicle_config({"tire_relaxation_length_m": 0.4}, file="vehicle.toml")
    one = parse_vehicle_config({"tire_relaxation_length_lo_m": 0.15,
                                "tire_relaxation_length_hi_m": 0.15}, file="vehicle.toml")
    assert one.tire_relaxation_length_hi_m == one.tire_relaxation_length_m
