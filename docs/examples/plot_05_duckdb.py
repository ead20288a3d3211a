"""
Query the warehouse with DuckDB
===============================

The warehouse is Hive-partitioned Parquet, so DuckDB (or Spark, or pyarrow) reads it without
brake_campaign: ``hive_partitioning = true`` turns the ``campaign_id=<id>/run_id=<id>`` folders
into columns. Each query below reads only the files and columns it needs.
"""

# %%
from pathlib import Path

import duckdb
import matplotlib.pyplot as plt

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.physical.campaign import simulate_campaign

data = Path("_gallery_data")
warehouse = data / "warehouse"
if not (warehouse / "runs").is_dir():
    truth = simulate_campaign(data / "campaigns", n_runs=12, seed=11, overwrite=True)
    run_campaign(truth.campaign_dir, warehouse)

con = duckdb.connect()
runs = f"read_parquet('{warehouse}/runs/*/*.parquet', hive_partitioning = true)"
events = f"read_parquet('{warehouse}/events/*/*.parquet', hive_partitioning = true)"
signals = f"read_parquet('{warehouse}/signals/*/*/*.parquet', hive_partitioning = true)"

# %%
# Runs per strategy
# -----------------
# The compared runs: valid on the run sheet, processed, and not failed by QC.

con.sql(f"""
    SELECT strategy, count(*) AS runs,
           round(avg(braking_distance_corrected_m), 3) AS mean_distance_m,
           round(stddev(braking_distance_corrected_m), 3) AS sd_distance_m,
           round(avg(mfdd_mps2), 3) AS mean_mfdd_mps2
    FROM {runs}
    WHERE valid AND process_status = 'ok' AND qc_status <> 'fail'
    GROUP BY ALL ORDER BY strategy
""").df()

# %%
# Events joined to runs
# ---------------------
# The time from the braking reflector to the first ABS release at each front wheel, per
# strategy (the event's ``value`` holds that delay [s]).

con.sql(f"""
    SELECT r.strategy, e.kind, round(avg(e.value) * 1000, 1) AS mean_delay_ms, count(*) AS runs
    FROM {events} e JOIN {runs} r USING (campaign_id, run_id)
    WHERE e.kind IN ('abs_first_release_fl', 'abs_first_release_fr')
    GROUP BY ALL ORDER BY ALL
""").df()

# %%
# Signals of several runs at once
# -------------------------------
# The partition folders prune the files: this reads the speed of the three runs named, and
# only that column.

speed = con.sql(f"""
    SELECT s.run_id, r.strategy, s.time_s, s.speed_correvit_mps * 3.6 AS speed_kmh
    FROM {signals} s JOIN {runs} r USING (campaign_id, run_id)
    WHERE s.run_id IN ('r001', 'r002', 'r003') AND s.time_s BETWEEN 2.5 AND 7.0
    ORDER BY s.run_id, s.time_s
""").df()

fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
for (run_id, strategy), frame in speed.groupby(["run_id", "strategy"]):
    ax.plot(frame["time_s"], frame["speed_kmh"], lw=0.8, label=f"{run_id} ({strategy})")
ax.set_xlabel("time since the Autobox start [s]")
ax.set_ylabel("Correvit speed, raw [km/h]")
ax.legend()
plt.show()

# %%
# The unit of every column is in its name and in the Parquet field metadata, which pyarrow
# (and any tool that reads Arrow schemas) gives back:

import pyarrow.parquet as pq  # noqa: E402

schema = pq.read_schema(next((warehouse / "runs").glob("*/part-0.parquet")))
{name: schema.field(name).metadata[b"unit"].decode()
 for name in ("braking_distance_corrected_m", "mfdd_mps2", "air_density_kgpm3")}
