"""The preamble of the rim export (:mod:`brake_campaign.ingest.rim_csv.reader`).

The ``# Key: value`` header lines, the column-name and units rows, and which column feeds
which canonical channel of the channel map, with the conversion from the file's unit.
"""

from __future__ import annotations

from collections.abc import Iterable
from datetime import UTC, datetime

import numpy as np

from brake_campaign.core.channel_map import WHEELS, ChannelMap, ChannelMapping
from brake_campaign.core.units import LinearConversion, conversion, normalise_unit
from brake_campaign.errors import ConfigError, InputFileError, MissingChannelError, excerpt
from brake_campaign.ingest.rim_csv.text import MAGIC, _Context, _first, _lines

#: header key in the file -> metadata key in the Recording; all are required
HEADER_KEYS = {
    "Device": "device",
    "Position": "position",
    "SampleRate_Hz": "sample_rate_hz",
    "StartTime_UTC": "start_time_utc",
}
TIME_COLUMN = "Time"
TIME_UNIT = "s"


def _split_preamble(raw: bytes, ctx: _Context) -> tuple[list[tuple[int, str]], list[str],
                                                          list[str], int, int]:
    """Header lines (with line numbers), column names, units, the offset of the data block in
    ``raw`` and its first line number."""
    lines = _lines(raw)
    header: list[tuple[int, str]] = []
    names_row = None
    for line_no, text, pos in lines:
        if not text.startswith("#"):
            names_row = (line_no, text, pos)
            break
        header.append((line_no, text))
    if not header:
        raise InputFileError(ctx.msg("line 1: not a Kistler RoaDyn export",
                                     expected=f"'# {MAGIC}'", found=excerpt(_first(raw))))
    names_line = header[-1][0] + 1
    if names_row is None or not names_row[1].strip():
        raise InputFileError(ctx.msg(
            f"line {names_line}: missing column-name row after the header",
            expected=f"'{TIME_COLUMN};<channels>'",
            found=excerpt(names_row[1]) if names_row else "end of file"))
    names = [n.strip() for n in names_row[1].split(";")]
    if names[0] != TIME_COLUMN or any(_is_number(n) for n in names):
        raise InputFileError(ctx.msg(f"line {names_line}: column-name row must start with "
                                     f"{TIME_COLUMN!r}", expected=f"'{TIME_COLUMN};<channels>'",
                                     found=excerpt(names_row[1])))
    if len(set(names)) != len(names) or "" in names:
        raise InputFileError(ctx.msg(f"line {names_line}: column names must be unique and "
                                     "not empty", found=excerpt(names_row[1])))
    units_row = next(lines, None)
    expected_units = "a units row like 's;N;N;...'"
    if units_row is None or not units_row[1].strip():
        raise InputFileError(ctx.msg(f"line {names_line + 1}: missing units row",
                                     expected=expected_units,
                                     found=excerpt(units_row[1]) if units_row else "end of file"))
    units = [u.strip() for u in units_row[1].split(";")]
    if any(_is_number(u) for u in units if u):
        raise InputFileError(ctx.msg(f"line {names_line + 1}: missing units row (found a data "
                                     "row)", expected=expected_units, found=excerpt(units_row[1])))
    if len(units) != len(names):
        raise InputFileError(ctx.msg(f"line {names_line + 1}: units row has {len(units)} fields",
                                     expected=f"{len(names)} (one per column)",
                                     found=excerpt(units_row[1])))
    if normalise_unit(units[0]) != TIME_UNIT:
        raise InputFileError(ctx.msg(f"line {names_line + 1}: unit of {TIME_COLUMN!r}",
                                     expected=repr(TIME_UNIT), found=excerpt(units[0])))
    return header, names, units, min(units_row[2], len(raw)), names_line + 2


def _is_number(text: str) -> bool:
    try:
        float(text.strip().replace(",", "."))
    except ValueError:
        return False
    return True


def _parse_header(header: list[tuple[int, str]], ctx: _Context
                  ) -> tuple[dict[str, str], datetime, float]:
    line_no, first = header[0]
    if first.lstrip("#").strip() != MAGIC:
        raise InputFileError(ctx.msg(f"line {line_no}: not a Kistler RoaDyn export",
                                     expected=f"'# {MAGIC}'", found=excerpt(first)))
    values: dict[str, tuple[int, str]] = {}
    for line_no, line in header[1:]:
        key, sep, value = line.lstrip("#").partition(":")
        key = key.strip()
        if not sep or not key or " " in key:
            raise InputFileError(ctx.msg(f"line {line_no}: garbled header line",
                                         expected="'# Key: value'", found=excerpt(line)))
        if key in values:
            raise InputFileError(ctx.msg(f"line {line_no}: header key {key!r} given twice "
                                         f"(first on line {values[key][0]})"))
        values[key] = (line_no, value.strip())
    missing = [k for k in HEADER_KEYS if k not in values]
    if missing:
        raise InputFileError(ctx.msg(f"header lacks {', '.join(missing)}",
                                     expected=", ".join(HEADER_KEYS),
                                     found=", ".join(values) or "no keys"))
    meta = {HEADER_KEYS.get(k, k): v for k, (_, v) in values.items()}

    line_no, text = values["SampleRate_Hz"]
    try:
        sample_rate_hz = float(text.replace(",", "."))
    except ValueError:
        sample_rate_hz = float("nan")
    if not np.isfinite(sample_rate_hz) or sample_rate_hz <= 0:
        raise InputFileError(ctx.msg(f"line {line_no}: SampleRate_Hz is not a positive number",
                                     expected="e.g. '2500'", found=excerpt(text)))

    line_no, text = values["StartTime_UTC"]
    try:
        start = datetime.fromisoformat(text)
    except ValueError as err:
        raise InputFileError(ctx.msg(f"line {line_no}: StartTime_UTC is not an ISO 8601 time",
                                     expected="e.g. '2026-06-03T09:14:02.125'",
                                     found=excerpt(text))) from err
    start = start.replace(tzinfo=UTC) if start.tzinfo is None else start.astimezone(UTC)
    meta["sample_rate_hz"] = f"{sample_rate_hz:g}"
    meta["start_time_utc"] = start.isoformat()
    return meta, start, sample_rate_hz


def _column_plan(names: list[str], units: list[str], channel_map: ChannelMap, instrument: str,
                 required: Iterable[str] | None, ctx: _Context, units_line: int
                 ) -> list[tuple[int, ChannelMapping, LinearConversion]]:
    """Which column feeds which canonical channel, with the conversion from the file's unit."""
    mappings = channel_map.for_instrument(instrument)
    if not mappings:
        raise ConfigError(ctx.msg(f"channel map {channel_map.name!r} has no [{instrument}] "
                                  "table"))
    mapped = {m.canonical for m in mappings.values()}
    wanted = mapped if required is None else set(required)
    if wanted - mapped:
        raise ConfigError(ctx.msg(f"channel map {channel_map.name!r} [{instrument}] does not map "
                                  f"the required channel(s) {', '.join(sorted(wanted - mapped))}"))
    missing = [raw for raw, m in mappings.items() if raw not in names and m.canonical in wanted]
    if missing:
        raise MissingChannelError(ctx.msg(
            f"rim export lacks column(s) {', '.join(missing)} required by channel map "
            f"{channel_map.name!r}", expected=";".join(mappings),
            found=excerpt(";".join(names[1:]))))
    plan = []
    for raw, mapping in mappings.items():
        if raw not in names:
            continue
        col = names.index(raw)
        file_unit = units[col]
        if normalise_unit(file_unit) == normalise_unit(mapping.raw_unit):
            plan.append((col, mapping, mapping.conversion))
            continue
        try:
            conv = conversion(file_unit, mapping.conversion.to_unit)
        except ConfigError as err:
            raise InputFileError(ctx.msg(
                f"line {units_line}: unit of column {raw!r} cannot be converted to "
                f"{mapping.conversion.to_unit!r}", channel=mapping.canonical,
                expected=repr(mapping.raw_unit), found=excerpt(file_unit))) from err
        ctx.warnings.append(ctx.msg(
            f"column {raw!r} is in {excerpt(file_unit)}, the channel map says "
            f"{mapping.raw_unit!r}; "
            "converted from the file's unit", channel=mapping.canonical))
        plan.append((col, mapping, conv))
    return plan


def check_position(meta: dict[str, str], header: list[tuple[int, str]],
                   channel_map: ChannelMap, ctx: _Context) -> None:
    """The header's ``Position`` (the wheel the rim was on) must be the channel map's rim wheel
    (``[rim] wheel``): a rim at RR read as front left would give the wrong wheel's loads."""
    position = meta.get("position", "")
    line_no = next((n for n, text in header if text.lstrip("#").strip().startswith("Position")),
                   0)
    wheel = position.strip().upper()
    if wheel not in WHEELS:
        raise InputFileError(ctx.msg(f"line {line_no}: Position is not a wheel",
                                     expected=" or ".join(WHEELS), found=excerpt(position)))
    if wheel != channel_map.rim_wheel:
        raise InputFileError(ctx.msg(
            f"line {line_no}: the rim export is from the rim at {wheel} (Position: "
            f"{excerpt(position)}) but channel map {channel_map.name!r} has the rim at "
            f"{channel_map.rim_wheel} ([rim] wheel); fix the map or check the rim's mounting",
            expected=f"Position: {channel_map.rim_wheel}", found=f"Position: {wheel}"))
