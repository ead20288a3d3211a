"""What makes data, never imported by the production path: the physical simulator (physical), one
writer per raw format (writers), analytic runs with known answers (analytic_run), the example
campaign (example_campaign), synthetic runs tables for the statistics (stats_campaign,
stats_calibration) and the comparison with simulated truth (truth, accuracy)."""
