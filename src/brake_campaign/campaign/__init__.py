"""The campaign folder contract: where each file lives (layout), campaign.toml (config), the run
sheet, the weather log, and validate, which checks a folder against it."""
