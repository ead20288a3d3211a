"""
Read a foreign MDF4 with a channel map
======================================

Another vehicle, another Autobox model: the raw channel names and units differ from the test
vehicle's. Nothing in the code knows raw names; a *channel map* (a small TOML file) says which
raw channel becomes which canonical channel, and in which unit it was recorded. Here we write
such a file with :func:`brake_campaign.synthetic.writers.mdf4.write_mdf4` (the same writer
the simulator uses), look at it as ``brake-campaign inspect`` would, and read it with
``brake_campaign.read_recording``, which reads any supported file (MDF4, rim CSV, CAN logs)
through a channel map.
"""

# %%
# A file with names of its own
# ----------------------------
from datetime import UTC, datetime
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import brake_campaign
from brake_campaign.core.channel_map import load_channel_map
from brake_campaign.ingest.inspection import inspect_file
from brake_campaign.synthetic.writers.mdf4 import write_mdf4

folder = Path("_gallery_data") / "foreign"
folder.mkdir(parents=True, exist_ok=True)

t_s = np.arange(0.0, 8.0, 1 / 1000)                                 # a 1 kHz raster
v_kmh = np.clip(100.0 - 36.0 * np.clip(t_s - 2.0, 0, None), 0, None)  # 10 m/s^2 from t = 2 s
signals = {
    "Model Root/Vehicle/v_x_optical": v_kmh.astype(np.float32),
    "Model Root/Brake/p_master": np.where(v_kmh < 100, 110.0, 0.0).astype(np.float32),
    "Model Root/Body/acc_x": np.where((v_kmh < 100) & (v_kmh > 0), -1.02, 0.0),  # in g
}
units = {"Model Root/Vehicle/v_x_optical": "km/h", "Model Root/Brake/p_master": "bar",
         "Model Root/Body/acc_x": "g"}
path = write_mdf4(folder / "other_vehicle.mf4", t_s, signals, units,
                  start_time_utc=datetime(2026, 6, 3, 9, 14, 2, tzinfo=UTC))
print(inspect_file(path).to_text())

# %%
# The channel map
# ---------------
# One line per raw channel: its canonical name (``data_schema/channels.toml``) and the unit
# the instrument writes. The conversion to the canonical SI unit comes from
# ``data_schema/units.toml`` (km/h to m/s, g to m/s², ...). A campaign names its map in
# ``campaign.toml`` (``channel_map = "other_vehicle.toml"``); ``read_recording`` takes the
# file's path, a shipped map's name or a loaded map.

map_file = folder / "other_vehicle.toml"
map_file.write_text('''
name = "other_vehicle"
description = "an Autobox with the model's own signal paths"

[autobox]
"Model Root/Vehicle/v_x_optical" = { canonical = "speed_correvit_mps", unit = "km/h" }
"Model Root/Brake/p_master" = { canonical = "p_bmc_bar", unit = "bar" }
"Model Root/Body/acc_x" = { canonical = "a_x_body_mps2", unit = "g" }
''', encoding="utf-8")
channel_map = load_channel_map(map_file)  # checked: canonical names, units, conversions
for raw_name, mapping in channel_map.for_instrument("autobox").items():
    print(f"{raw_name!r} [{mapping.raw_unit}] -> {mapping.canonical}")

# %%
# Reading it
# ----------
# The reader returns a :class:`~brake_campaign.core.recording.Recording` of canonical channels
# in SI units, each on its own time base [s since the recording start].

recording = brake_campaign.read_recording(path, channel_map)
print(recording)
for name, channel in recording.channels.items():
    print(f"{name:20s} [{channel.unit:6s}] from {channel.raw_name!r}, "
          f"{channel.values.size} samples, max {np.nanmax(np.abs(channel.values)):.2f}")

# %%
# Read with the test vehicle's default map instead, the file lacks every channel that map
# requires; the error names the file, the channels and what the file does hold:

from brake_campaign.errors import MissingChannelError  # noqa: E402

try:
    brake_campaign.read_recording(path, "default")
except MissingChannelError as err:
    print(err)

# %%
# Put on a common grid, the canonical channels plot together:

grid_s = np.arange(0.0, 8.0, 1 / 2000)
on_grid = recording.resample(grid_s)
fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
ax.plot(grid_s, on_grid["speed_correvit_mps"], label="speed_correvit_mps [m/s]")
ax.plot(grid_s, on_grid["a_x_body_mps2"], label="a_x_body_mps2 [m/s²]")
ax.set_xlabel("time since the recording start [s]")
ax.legend()
plt.show()

# %%
# Real files
# ----------
# The same reader is tested on files written by dSPACE ControlDesk (float and integer types,
# linear and value-to-text conversions, two rasters with ``Model Root/...`` names, capture
# and bookmark events), Vector CANape, ETAS and a CANedge CAN logger. With a real file the
# first step is always the same:
#
# .. code-block:: bash
#
#    brake-campaign inspect dSPACE_CaptureBlocks.mf4
#
# which lists every channel's raw name, unit, raster and sample count: the left-hand sides
# of the channel map.
