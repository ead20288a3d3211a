"""The inspector of MDF 4 files: what :func:`inspect_mdf4` shows for ``brake-campaign inspect``."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np

from brake_campaign.ingest.inspection import ChannelRow, InspectionReport
from brake_campaign.ingest.mdf import reader as mdf4


def inspect_mdf4(path: str | PathLike[str]) -> InspectionReport:
    """Channels of an MDF 4 file: name, unit, raster, samples, group and comment of each.

    Value-to-text tables are appended to the comment; each channel group and the events
    get a note. The file is read as :func:`brake_campaign.ingest.mdf.reader.open_mdf4` reads it.
    """
    path = Path(path)
    rows: list[ChannelRow] = []
    notes: list[str] = []
    with mdf4.open_mdf4(path, notes=notes) as mdf:
        start, local = mdf4.start_time_utc(mdf)
        notes.append(f"MDF {mdf.version}, {len(mdf.groups)} channel group(s)")
        if local:
            notes.append("start time is local time without a time zone (shown as UTC)")
        rasters: dict[int, tuple[int, float | None]] = {}
        for group in range(len(mdf.groups)):
            master = mdf4.master_channel(mdf, group)
            if master is None:
                count = int(mdf.groups[group].channel_group.cycles_nr)
                rasters[group] = (count, None)
                notes.append(f"group {group}: no master channel, {count} samples")
                continue
            values = mdf4.master_values(mdf, group, file=path)
            kind = mdf4.sync_type_name(master)
            # a raster in seconds only where the master is time
            timed = kind == "time" and values.size > 1
            raster = float(np.median(np.diff(values))) if timed else None
            rasters[group] = (values.size, raster)
            unit = "s" if kind == "time" else kind
            span = f", {values[0]:.6g} .. {values[-1]:.6g} {unit}" if values.size else ""
            notes.append(f"group {group}: master {master.name!r} ({kind}), {values.size} "
                         f"samples{span}")
        for ch in mdf4.list_channels(mdf):
            samples, raster = rasters[ch.group]
            comment = ch.comment
            if ch.value_table is not None:
                table = f"values: {mdf4.value_table_text(ch.value_table)}"
                comment = f"{comment}; {table}" if comment else table
            rows.append(ChannelRow(name=ch.name, unit=ch.unit, samples=samples, raster_s=raster,
                                   group=ch.group, comment=comment))
        if mdf.events:
            names = [mdf4.comment_text(e.name) for e in mdf.events]
            named = ", ".join(repr(n) for n in names if n)
            notes.append(f"{len(names)} event(s)" + (f": {named}" if named else ""))
    return InspectionReport(file=path, format="mdf4", start_time_utc=start, rows=rows,
                            notes=notes)
