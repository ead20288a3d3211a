"""What an instrument file holds: channels, units, rasters, sample counts, whatever the format.

:func:`inspect_file` detects the format (magic bytes first, then the extension) and calls the
format's inspector from :data:`INSPECTORS`. Each inspector is a function ``path ->
InspectionReport`` in its format's module, named there as ``"module:function"`` and imported
only when used, so that adding a format is one line here and no import cycle arises. The MDF 4
inspector lives below.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from os import PathLike
from pathlib import Path

import numpy as np

from brake_campaign.errors import InputFileError, describe


@dataclass(frozen=True)
class ChannelRow:
    """One channel of an inspected file."""

    name: str
    unit: str
    samples: int
    raster_s: float | None  # median sample interval [s]; None with fewer than two samples
    group: int = 0  # channel group (MDF), message (CAN) ...; 0 where the format has one
    comment: str = ""

    @property
    def sample_rate_hz(self) -> float | None:
        """Sample rate [Hz] from the median raster."""
        return 1.0 / self.raster_s if self.raster_s else None


@dataclass(frozen=True)
class InspectionReport:
    """The channels of one file, and the facts about the file as a whole."""

    file: Path
    format: str
    start_time_utc: datetime | None
    rows: list[ChannelRow]
    notes: list[str] = field(default_factory=list)

    def row(self, name: str) -> ChannelRow:
        """The row of a channel by its name in the file."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(describe(f"no channel {name!r}", file=self.file,
                                found=", ".join(r.name for r in self.rows) or "none"))

    def to_text(self, *, comment_width: int = 60) -> str:
        """A plain-text table for the terminal."""
        start = self.start_time_utc.isoformat() if self.start_time_utc else "unknown"
        lines = [f"file:   {self.file}", f"format: {self.format}", f"start:  {start} (UTC)",
                 f"channels: {len(self.rows)}"]
        lines += [f"  {note}" for note in self.notes]
        header = ("group", "channel", "unit", "rate [Hz]", "raster [ms]", "samples", "comment")
        table = [header] + [
            (str(r.group), r.name, r.unit or "-",
             f"{r.sample_rate_hz:.6g}" if r.sample_rate_hz else "-",
             f"{r.raster_s * 1e3:.6g}" if r.raster_s else "-",
             str(r.samples), _clip(r.comment, comment_width))
            for r in self.rows
        ]
        widths = [max(len(row[i]) for row in table) for i in range(len(header))]
        right = {0, 3, 4, 5}
        lines.append("")
        for row in table:
            cells = [c.rjust(w) if i in right else c.ljust(w)
                     for i, (c, w) in enumerate(zip(row, widths, strict=True))]
            lines.append("  ".join(cells).rstrip())
        return "\n".join(lines)


def _clip(text: str, width: int) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[: width - 3] + "..."


Inspector = Callable[[Path], InspectionReport]


@dataclass(frozen=True)
class FileFormat:
    """How to recognise a format and which function inspects it (``"module:function"``)."""

    inspector: str
    extensions: tuple[str, ...]
    magic: tuple[bytes, ...] = ()


# format name -> detection and inspector; one line per format
INSPECTORS: dict[str, FileFormat] = {
    "mdf4": FileFormat("brake_campaign.ingest.inspection:inspect_mdf4", (".mf4", ".mdf"),
                       (b"MDF     ", b"UnFinMF ")),
    # magic only: other CSV files of a campaign are not rim exports
    "rim_csv": FileFormat("brake_campaign.ingest.rim_csv.reader:inspect_rim_csv", (),
                          (b"# Kistler RoaDyn", b"\xef\xbb\xbf# Kistler")),
    "blf": FileFormat("brake_campaign.ingest.can.blf:inspect_blf", (".blf",), (b"LOGG",)),
    "asc": FileFormat("brake_campaign.ingest.can.asc:inspect_asc", (".asc",)),
}

_MAGIC_BYTES = 16


def detect_format(path: str | PathLike[str]) -> str:
    """The format of a file: by its first bytes where the format has magic, else its extension."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(_MAGIC_BYTES)
    except OSError as err:
        raise InputFileError(describe(f"cannot read file: {err.strerror or err}",
                                      file=path)) from err
    for name, fmt in INSPECTORS.items():
        if any(head.startswith(m) for m in fmt.magic):
            return name
    suffix = path.suffix.lower()
    for name, fmt in INSPECTORS.items():
        if suffix in fmt.extensions:
            return name
    known = ", ".join(f"{n} ({'/'.join(f.extensions)})" for n, f in INSPECTORS.items())
    found = f"extension {suffix or 'none'!r}, first bytes {head[:8]!r}"
    raise InputFileError(describe("unknown file format", file=path, expected=known, found=found))


def inspector(format_name: str) -> Inspector:
    """The inspector function of a format."""
    if format_name not in INSPECTORS:
        raise InputFileError(f"no inspector for format {format_name!r}; "
                             f"known: {', '.join(INSPECTORS)}")
    module_name, func = INSPECTORS[format_name].inspector.split(":")
    return getattr(importlib.import_module(module_name), func)


def inspect_file(path: str | PathLike[str], *, format: str | None = None) -> InspectionReport:
    """Inspect a file of any registered format (detected unless ``format`` is given).

    What ``brake-campaign inspect FILE`` prints: the first thing to run on a new file, to
    write its channel map.

    Parameters
    ----------
    path : path-like
        MDF4, rim CSV, ASC or BLF file; read only.
    format : str, optional
        Read the file as this format instead of telling it from its first bytes or its
        extension.

    Returns
    -------
    InspectionReport
        One row per channel (raw name, unit, samples, raster [s], group, comment), the
        start time [UTC] and notes; ``.to_text()`` is the terminal table.

    Raises
    ------
    InputFileError
        Missing or unreadable file, an unknown format, or a file that is not what its format
        says.
    """
    path = Path(path)
    return inspector(format or detect_format(path))(path)


# ---------------------------------------------------------------- MDF 4


def inspect_mdf4(path: str | PathLike[str]) -> InspectionReport:
    """Channels of an MDF 4 file: name, unit, raster, samples, group and comment of each.

    Value-to-text tables are appended to the comment; each channel group and the events
    get a note. The file is read as :func:`brake_campaign.ingest.mdf.reader.open_mdf4` reads it.
    """
    from brake_campaign.ingest.mdf import (
        reader as mdf4,  # asammdf loads only when an MDF file is inspected
    )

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
