"""What every run of a campaign shares, loaded once per campaign (and once per worker)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import cantools
import pandas as pd

from brake_campaign.campaign.config import CampaignConfig
from brake_campaign.campaign.layout import CampaignLayout, discover_campaign, optional_file
from brake_campaign.campaign.vehicle import (
    VEHICLE_FILE,
    VehicleConfig,
    default_vehicle,
    load_vehicle_config,
)
from brake_campaign.campaign.weather import read_weather
from brake_campaign.core.channel_map import ChannelMap, load_channel_map
from brake_campaign.errors import InputFileError
from brake_campaign.ingest.can.dbc import load_dbc
from brake_campaign.process.wheels.rim_transfer import (
    MeasuredFrf,
    RimTransferModel,
    read_frf_csv,
)


@dataclass
class CampaignContext:
    """What a campaign's runs share: its layout, channel map, DBC, weather, rim response, vehicle
    and the notes on what stood in for an absent file."""

    layout: CampaignLayout
    channel_map: ChannelMap
    dbc: cantools.database.can.Database
    weather: pd.DataFrame | None
    rim_frf: MeasuredFrf | RimTransferModel | None
    notes: list[str]
    #: the campaign's vehicle.toml, or the documented default vehicle (Table 3.1)
    vehicle: VehicleConfig = dataclasses.field(default_factory=default_vehicle)
    #: the weather log at every start of the run sheet, by start, once a run has asked
    #: (:func:`~brake_campaign.pipeline.process_step.weather_at_start`)
    weather_at_starts: dict[pd.Timestamp, dict[str, float]] | None = dataclasses.field(
        default=None, repr=False, compare=False)

    @property
    def config(self) -> CampaignConfig:
        """The campaign's ``campaign.toml``."""
        return self.layout.config

    @property
    def campaign_id(self) -> str:
        """The campaign's id."""
        return self.layout.config.campaign_id

    @property
    def campaign_dir(self) -> Path:
        """The campaign folder."""
        return self.layout.campaign_dir


def load_context(campaign_dir: str | PathLike[str]) -> CampaignContext:
    """Discover a campaign and load what its runs share.

    Raises what :func:`~brake_campaign.campaign.layout.discover_campaign` raises for a campaign that
    cannot be used at all; a weather log that cannot be read is not fatal (the runs get no
    weather values and a note says why).
    """
    layout = discover_campaign(campaign_dir)
    notes = list(layout.warnings)
    cmap = load_channel_map(layout.config.channel_map, base_dir=layout.campaign_dir)
    dbc = load_dbc(layout.dbc_path)
    weather = None
    if layout.weather_path is not None:
        try:
            weather = read_weather(layout.weather_path)
        except InputFileError as err:
            notes.append(f"weather log not used: {err}")
    else:
        notes.append("no weather.csv: wind, air pressure and air density are not available")
    rim_frf: MeasuredFrf | RimTransferModel | None = None
    if layout.transfer_frf_path is None:
        notes.append("no transfer/rim_fz_frf.csv: the contact-patch wheel load is Newton at the "
                     "wheel (F_z,rim + m_out a_z,wheel; process option rim_default), not this "
                     "rim's measured response")
    else:
        # named relative to the campaign, so that where the share is mounted does not change
        # what the runs table says (and the same inputs give the same warehouse bytes)
        rim_frf = dataclasses.replace(
            read_frf_csv(layout.transfer_frf_path),
            source=str(layout.transfer_frf_path.relative_to(layout.campaign_dir)))
    vehicle_path = optional_file(layout.campaign_dir, VEHICLE_FILE)  # refused if it links out
    if vehicle_path is not None:
        vehicle = load_vehicle_config(vehicle_path)
    else:
        vehicle = default_vehicle()
        notes.append("no vehicle.toml: wheel loads and braking forces use the documented "
                     "default vehicle (data_schema/vehicle.toml, after Table 3.1 of the thesis the "
                     "project grew from)")
    return CampaignContext(layout=layout, channel_map=cmap, dbc=dbc, weather=weather,
                           rim_frf=rim_frf, notes=notes, vehicle=vehicle)
