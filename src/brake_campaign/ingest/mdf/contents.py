"""What an opened MDF 4 file holds: its data channels, their masters and the start time.

Listing channels with their unit, comment and value-to-text table, finding a channel group's master
and checking that it is time, and reading the header's start time: what the reader
(:mod:`brake_campaign.ingest.mdf.reader`) and ``brake-campaign inspect`` need to know about a file
before reading samples.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from os import PathLike
from typing import Any

import numpy as np
from asammdf import MDF

from brake_campaign.errors import InputFileError, describe
from brake_campaign.ingest.mdf.structure import _ASAMMDF_ERRORS

# cc_type of the MDF 4 conversions whose physical value is a text: keep the numeric code
TEXT_CONVERSIONS = {7: "value to text", 8: "value range to text"}

# cn_type / cn_sync_type values of MDF 4 (ASAM MDF 4.1, CN block)
_MASTER_TYPES = {2, 3}  # master, virtual master
_SYNC_TIME = 1
_SYNC_NAMES = {0: "none", 1: "time", 2: "angle", 3: "distance", 4: "index"}

_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
_HD_LOCAL_TIME = 1  # hd_time_flags bit 0: start time is local time without zone


@dataclass(frozen=True)
class MdfChannel:
    """One data channel as the MDF file describes it (masters excluded)."""

    group: int
    index: int
    name: str
    unit: str
    comment: str
    value_table: dict[str, str] | None = None


# ---------------------------------------------------------------- what the file holds


def comment_text(comment: str) -> str:
    """The ``<TX>`` text of an MDF 4 XML comment; a plain comment is returned as it is.

    A comment that looks like XML but does not parse is kept verbatim (it is still text the
    recorder wrote).
    """
    comment = comment.strip()
    if not comment.startswith("<"):
        return comment
    try:
        root = ET.fromstring(comment)
    except ET.ParseError:
        return comment
    for element in root.iter():
        if element.tag.rsplit("}", 1)[-1] == "TX":
            return (element.text or "").strip()
    return ""


def value_table_text(table: dict[str, str]) -> str:
    """``{"0": "off", "1": "on"}`` -> ``"0=off; 1=on"``."""
    return "; ".join(f"{code}={text}" for code, text in table.items())


def _value_table(conversion) -> dict[str, str] | None:
    """Code (or ``lo..hi`` range) -> text of a text conversion; None for any other conversion.

    A text entry that is itself a conversion (a nested scaling) is shown as ``<scaling>``.
    """
    if conversion is None or conversion.conversion_type not in TEXT_CONVERSIONS:
        return None
    refs = conversion.referenced_blocks

    def text(ref) -> str:
        return ref.decode("utf-8", "replace") if isinstance(ref, bytes) else "<scaling>"

    table: dict[str, str] = {}
    i = 0
    while f"text_{i}" in refs:
        if conversion.conversion_type == 7:
            key = f"{conversion[f'val_{i}']:g}"
        else:
            key = f"{conversion[f'lower_{i}']:g}..{conversion[f'upper_{i}']:g}"
        table[key] = text(refs[f"text_{i}"])
        i += 1
    default = refs.get("default_addr", b"")
    if default:
        table["default"] = text(default)
    return table


def channel_unit(channel) -> str:
    """The channel's unit, else its conversion's (MDF 4: a channel unit overrides the rule's)."""
    if channel.unit:
        return channel.unit
    conversion = channel.conversion
    return conversion.unit if conversion is not None and conversion.unit else ""


def list_channels(mdf: MDF) -> list[MdfChannel]:
    """Every data channel of every channel group, in file order."""
    out = []
    groups: list[Any] = mdf.groups  # asammdf's group records are untyped
    for gi, group in enumerate(groups):
        for ci, ch in enumerate(group.channels):
            if ch.channel_type in _MASTER_TYPES:
                continue
            out.append(MdfChannel(group=gi, index=ci, name=ch.name, unit=channel_unit(ch),
                                  comment=comment_text(ch.comment),
                                  value_table=_value_table(ch.conversion)))
    return out


def master_channel(mdf: MDF, group: int) -> Any:
    """The master channel block of a channel group, or None."""
    groups: list[Any] = mdf.groups
    for ch in groups[group].channels:
        if ch.channel_type in _MASTER_TYPES:
            return ch
    return None


def master_values(mdf: MDF, group: int, *, file: str | PathLike[str],
                  run_id: str | None = None) -> np.ndarray:
    """Values of a channel group's master, whatever its sync type (float64)."""
    try:
        return np.asarray(mdf.get_master(group), dtype=np.float64)
    except _ASAMMDF_ERRORS as err:
        raise InputFileError(describe(f"channel group {group}: master cannot be read: {err}",
                                      file=file, run_id=run_id)) from err


def sync_type_name(master) -> str:
    """``"time"``, ``"angle"`` ... for a master channel block."""
    return _SYNC_NAMES.get(master.sync_type, str(master.sync_type))


def check_time_master(mdf: MDF, group: int, *, file: str | PathLike[str],
                      run_id: str | None = None) -> None:
    """Raise an InputFileError unless the channel group has a time master (reads no samples)."""
    master = master_channel(mdf, group)
    if master is None:
        raise InputFileError(describe(f"channel group {group} has no master channel",
                                      file=file, run_id=run_id, expected="a time master"))
    if master.sync_type != _SYNC_TIME:
        raise InputFileError(describe(
            f"channel group {group}: master {master.name!r} is not a time channel", file=file,
            run_id=run_id, expected="sync type time", found=sync_type_name(master)))


def group_time_s(mdf: MDF, group: int, *, file: str | PathLike[str],
                 run_id: str | None = None) -> np.ndarray:
    """Master values of a channel group: time since the MDF start [s] (float64).

    A group without a master, or whose master is not time (angle, distance, index), is an
    InputFileError.
    """
    check_time_master(mdf, group, file=file, run_id=run_id)
    return master_values(mdf, group, file=file, run_id=run_id)


def start_time_utc(mdf: MDF) -> tuple[datetime, bool]:
    """The MDF start time as aware UTC, and whether the file gave it as local time without zone.

    Computed from the integer nanoseconds of the HD block (exact to the microsecond).
    """
    header: Any = mdf.header  # MDF 4 header block (MDF 3 is refused on opening)
    start = _EPOCH + timedelta(microseconds=header.abs_time // 1000)
    return start, bool(header.time_flags & _HD_LOCAL_TIME)

