"""The simulator's sensors from a TOML file (synthetic.physical.sensor_file, simulate
--sensors)."""

import dataclasses

import pytest

from brake_campaign.cli import main
from brake_campaign.errors import ConfigError
from brake_campaign.synthetic.physical.realistic import SensorRanges, draw_campaign_sensors
from brake_campaign.synthetic.physical.sensor_file import (
    load_sensor_ranges,
    sensor_ranges_toml,
)


def test_every_range_round_trips_through_a_file(tmp_path):
    changed = dataclasses.replace(SensorRanges(), correvit_height_per_m=(-0.02, -0.02),
                                  correvit_latency_s=(0.008, 0.008), can_jitter_s=2e-3)
    path = tmp_path / "sensors.toml"
    path.write_text(sensor_ranges_toml(changed))
    assert load_sensor_ranges(path) == changed
    assert {line.split(" = ")[0] for line in sensor_ranges_toml().splitlines()} == {
        f.name for f in dataclasses.fields(SensorRanges)}


def test_a_key_left_out_keeps_its_default_and_a_fixed_range_fixes_the_draw(tmp_path):
    import numpy as np

    path = tmp_path / "sensors.toml"
    path.write_text("correvit_height_per_m = [0.0, 0.0]\nlb_beam_width_m = [0.04, 0.04]\n")
    ranges = load_sensor_ranges(path)
    assert ranges.correvit_latency_s == SensorRanges().correvit_latency_s
    drawn = draw_campaign_sensors(np.random.default_rng(1), ranges)
    assert drawn.correvit_height_per_m == 0.0 and drawn.lb_beam_width_m == 0.04


@pytest.mark.parametrize("text, match", [
    ("correvit_latncy_s = [0.001, 0.002]\n", r"unknown key; did you mean 'correvit_latency_s'"),
    ("lb_tau_s = [3e-4, 1e-4]\n", r"lb_tau_s: the range's ends are reversed"),
    ("lb_tau_s = 2e-4\n", r"lb_tau_s: expected a range \[lo, hi\]"),
    ("can_jitter_s = [0.0, 1e-3]\n", r"can_jitter_s: expected one finite number"),
    ("can_latency_s = [-0.001, 0.002]\n", r"can_latency_s: expected values >= 0"),
])
def test_a_bad_file_is_refused_naming_the_file_and_the_key(tmp_path, text, match):
    path = tmp_path / "sensors.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as err:
        load_sensor_ranges(path)
    assert "sensors.toml" in str(err.value)


def test_a_negative_height_sensitivity_is_allowed(tmp_path):
    path = tmp_path / "sensors.toml"
    path.write_text("correvit_height_per_m = [-0.1, 0.1]\n")
    assert load_sensor_ranges(path).correvit_height_per_m == (-0.1, 0.1)


def test_the_command_refuses_an_unknown_key_with_status_2(tmp_path, capsys):
    path = tmp_path / "sensors.toml"
    path.write_text("beam_width = [0.01, 0.02]\n")
    status = main(["simulate", str(tmp_path / "out"), "--runs", "1", "--sensors", str(path)])
    assert status == 2
    assert "beam_width: unknown key" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
