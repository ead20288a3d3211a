"""Orchestration: thin wiring of the readers, the science and the warehouse.

:mod:`brake_campaign.pipeline.context` loads what a campaign shares (config, channel map, DBC,
transfer function), :mod:`brake_campaign.pipeline.ingest_run` turns one run's raw files into signals
on its 2 kHz grid, :mod:`brake_campaign.pipeline.campaign` runs every run of a campaign and writes
the warehouse tables.
"""
