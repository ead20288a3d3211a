"""
Plan the next campaign: runs needed and equivalence (TOST)
==========================================================

How many runs per strategy does the next campaign need to detect a difference of 0.5 m, or
of 1 %? And does this campaign already show that two strategies are *equivalent*, that is,
differ by less than a margin we do not care about? :mod:`brake_campaign.stats.planning`
answers both from the scatter a comparison leaves.
"""

# %%
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import brake_campaign
from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.stats import (
    compare_strategies,
    equivalence_test,
    planning_table,
    runs_needed,
)
from brake_campaign.synthetic.physical.campaign import simulate_campaign

data = Path("_gallery_data")
warehouse = data / "warehouse"
if not (warehouse / "runs").is_dir():
    truth = simulate_campaign(data / "campaigns", n_runs=12, seed=11, overwrite=True)
    run_campaign(truth.campaign_dir, warehouse)

runs = brake_campaign.open_warehouse(warehouse).runs
comparison = compare_strategies(runs, response="braking_distance_corrected_m",
                                baseline="hard")
residual_sd_m = comparison.fit.residual_sd
print(f"run-to-run scatter left after the adjustment: {residual_sd_m:.3f} m")

# %%
# Runs needed, and the power this campaign had
# --------------------------------------------
# ``runs_needed_per_strategy`` assumes the next campaign measures and adjusts the same nuisance
# parameters and interleaves the strategies; ``power_as_run`` is the chance this campaign's
# own contrast had of finding a difference of that size.

planning_table(comparison, differences_m=(0.25, 0.5, 1.0), differences_pct=(1.0,))[
    ["strategy", "difference", "difference_unit", "difference_abs", "power_as_run",
     "runs_needed_per_strategy"]]

# %%
# The same figure for any difference, at 80 % and 90 % power:

differences_m = np.linspace(0.15, 1.5, 28)
fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
for power in (0.8, 0.9):
    n = [runs_needed(d, residual_sd_m, power=power) for d in differences_m]
    ax.step(differences_m, n, where="mid", label=f"power {power:.0%}")
ax.set_yscale("log")
ax.set_xlabel("difference to detect [m]")
ax.set_ylabel("runs per strategy")
ax.set_title(f"two-sided t test at 5 %, scatter {residual_sd_m:.2f} m")
ax.legend()
plt.show()

# %%
# Equivalence: two one-sided tests
# --------------------------------
# The strategies are called equivalent within a margin when the 90 % interval of the contrast
# lies inside it. A margin in metres, then one in per cent of the baseline's adjusted mean:

equivalence_test(comparison, margin=1.0, margin_unit="m")[
    ["strategy", "margin_abs", "estimate", "ci_low", "ci_high", "p_tost", "equivalent"]]

# %%
for line in equivalence_test(comparison, margin=2.0, margin_unit="%")["conclusion"]:
    print(line)
