"""
Compare damper strategies with your own covariates
==================================================

:func:`brake_campaign.stats.compare_strategies` compares the strategies' braking distances
adjusted for the nuisance parameters that scatter every run (Table 2.1: initial speed, disc
and tire temperature, wind, ...). By default it picks the covariates itself from
``data_schema/nuisance.toml``; here we first let it, then name our own.
"""

# %%
from pathlib import Path

import matplotlib.pyplot as plt

import brake_campaign
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.stats import compare_strategies
from brake_campaign.synthetic.physical.campaign import simulate_campaign

data = Path("_gallery_data")
warehouse = data / "warehouse"
if not (warehouse / "runs").is_dir():
    truth = simulate_campaign(data / "campaigns", n_runs=12, seed=11, overwrite=True)
    run_campaign(truth.campaign_dir, warehouse)

runs = brake_campaign.open_warehouse(warehouse).runs

# %%
# The automatic choice
# --------------------
# The summary says which model was fitted and why, which covariates were kept and which were
# dropped (constant, missing, or too many for the runs there are).

auto = compare_strategies(runs, response="braking_distance_corrected_m", baseline="hard")
print(auto.summary())

# %%
# Your own covariates
# -------------------
# Name the columns to adjust for. The braking distance is already corrected to 100 km/h, so
# here we adjust for the brake-disc temperature at the start of the braking and for the
# along-track wind instead.

own = compare_strategies(runs, response="braking_distance_corrected_m", baseline="hard",
                         covariates=["disc_temp_start_degc", "wind_along_track_mps"])
own.covariates

# %%
# The contrasts: each strategy minus the baseline, in metres and in per cent, with 95 %
# intervals and Holm-adjusted p-values.

own.contrasts[["strategy", "baseline", "estimate", "ci_low", "ci_high", "estimate_pct",
               "p_value", "p_adjusted"]]

# %%
# Adjusted means of the two comparisons side by side: the covariates move the estimates a
# little; with 4 runs per strategy the intervals are what a reviewer would look at first.

fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
for offset, (label, comparison) in zip((-0.1, 0.1), (("automatic", auto), ("own", own)),
                                       strict=True):
    means = comparison.adjusted_means.reset_index(drop=True)
    x = means.index + offset
    ax.errorbar(x, means["adjusted_mean"],
                yerr=[means["adjusted_mean"] - means["ci_low"],
                      means["ci_high"] - means["adjusted_mean"]],
                fmt="o", capsize=4, label=f"{label} covariates")
ax.set_xticks(range(len(means)), means["strategy"])
ax.set_ylabel("braking distance, corrected [m]")
ax.legend()
plt.show()
