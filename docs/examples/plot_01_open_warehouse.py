"""
Open the warehouse and plot a run
=================================

The warehouse is plain Parquet; :func:`brake_campaign.open_warehouse` reads it into pandas.
Here a simulated campaign stands in for a night's drop from the test track: the physical
model brakes an Opel Astra H twelve times from 100 km/h with three damper strategies and
writes the campaign folder exactly as the instruments would (Autobox MDF4, measuring-rim CSV,
CAN log, run sheet, weather); :func:`~brake_campaign.pipeline.campaign.run_campaign` ingests
and processes it, as ``brake-campaign process`` does.
"""

# %%
# A campaign and its warehouse
# ----------------------------
# The gallery's examples share this campaign; it is simulated only when it is not there yet.

from pathlib import Path

import matplotlib.pyplot as plt

import brake_campaign
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.physical.campaign import simulate_campaign

data = Path("_gallery_data")
warehouse = data / "warehouse"
if not (warehouse / "runs").is_dir():
    truth = simulate_campaign(data / "campaigns", n_runs=12, seed=11, overwrite=True)
    run_campaign(truth.campaign_dir, warehouse)

wh = brake_campaign.open_warehouse(warehouse)
wh.campaigns

# %%
# The runs table has one row per run: the run sheet, the weather at the run's start, the file
# hashes, the clock alignment, every metric and the QC verdict. Every column's unit is in its
# name.

runs = wh.runs
runs[["run_id", "strategy", "initial_speed_kmh", "braking_distance_m",
      "braking_distance_corrected_m", "mfdd_mps2", "qc_status"]]

# %%
# A run's signals
# ---------------
# ``signals`` holds the canonical channels on the run's 2 kHz Autobox grid, indexed by
# ``time_s`` [s since the Autobox recording start]; the measuring rim is already on that clock.
# ``derived`` holds what the processing made of them; ``units`` reads the unit of every column
# back from the Parquet field metadata.

run_id = "r001"
sig = wh.signals(run_id, ["speed_correvit_mps", "p_wbc_fl_bar", "fz_rim_fl_n"])
der = wh.derived(run_id, ["speed_calibrated_mps", "p_abs_fl", "fz_contact_fl_n"])
units = {**wh.units(run_id), **wh.units(run_id, table="derived")}
print({name: units[name] for name in [*sig.columns, *der.columns]})

# %%
# The events table says where the reflectors were seen and when the car stood still, so the
# plot can mark the braking.

events = wh.events
events = events[events["run_id"] == run_id].set_index("kind")["time_s"]
t0, t1 = events["reflector_edge_2"], events["standstill"]

fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7), layout="constrained")
axes[0].plot(sig.index, sig["speed_correvit_mps"] * 3.6, lw=0.8, label="Correvit, raw")
axes[0].plot(der.index, der["speed_calibrated_mps"] * 3.6, lw=0.8, label="calibrated")
axes[0].set_ylabel("speed [km/h]")
axes[1].plot(sig.index, sig["p_wbc_fl_bar"], lw=0.8, label="wheel brake pressure FL")
axes[1].step(der.index, 20 * der["p_abs_fl"], lw=0.6, where="post",
             label="ABS state FL x 20 (+1 build, 0 hold, -1 release)")
axes[1].set_ylabel("[bar]")
axes[2].plot(sig.index, sig["fz_rim_fl_n"] / 1e3, lw=0.6, label="measuring rim")
axes[2].plot(der.index, der["fz_contact_fl_n"] / 1e3, lw=0.6, label="contact patch")
axes[2].set_ylabel("wheel load FL [kN]")
axes[2].set_xlabel("time since the Autobox start [s]")
for ax in axes:
    ax.axvspan(t0, t1, color="0.9", zorder=0)
    ax.legend(loc="upper right", fontsize="small")
axes[0].set_title(f"{run_id}: braking from the braking reflector to standstill (grey)")
axes[0].set_xlim(t0 - 1.0, t1 + 1.0)
plt.show()
