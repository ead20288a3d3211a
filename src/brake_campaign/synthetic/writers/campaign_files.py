"""Write ``campaign.toml``, ``runsheet.csv`` and ``weather.csv`` exactly as the contract has them.

For the simulator and the tests. What these write, the readers in
:mod:`brake_campaign.ingest` read back unchanged: floats in their shortest round-trip form,
times as ISO 8601 UTC with a ``Z`` (microseconds where present), ``valid`` as 1/0, text
quoted by the CSV rules where it holds commas, quotes or line breaks. Every write is atomic.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from os import PathLike
from pathlib import Path
from typing import Any

import pandas as pd

from brake_campaign.campaign.config import AllowedValues, CampaignConfig, NumericWindow
from brake_campaign.campaign.runsheet import COLUMN_KINDS, OPTIONAL_COLUMN_KINDS, RUNSHEET_COLUMNS
from brake_campaign.campaign.weather import TIME_COLUMN, WEATHER_COLUMNS
from brake_campaign.core.atomic import atomic_write_text
from brake_campaign.errors import CampaignLayoutError, describe

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def write_atomic(path: str | PathLike[str], text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_text(path, text)


# ---------------------------------------------------------------- campaign.toml


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else json.dumps(key)


def _toml_value(value: object) -> str:
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, NumericWindow):
        return f"[{value.lo!r}, {value.hi!r}]"
    if isinstance(value, AllowedValues):
        return "[" + ", ".join(_toml_value(v) for v in value.values) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def campaign_toml_text(config: CampaignConfig) -> str:
    """The ``campaign.toml`` text of a config."""
    lines = [f"{name} = {_toml_value(getattr(config, name))}"
             for name in ("campaign_id", "site", "vehicle", "track_heading_deg",
                          "nominal_speed_kmh", "reflector_gap_m", "baseline_strategy",
                          "can_time_offset_s", "channel_map")]
    for name, strategy in config.strategies.items():
        lines += ["", f"[strategies.{_toml_key(name)}]",
                  f"description = {_toml_value(strategy.description)}"]
    if config.held_constant:
        lines += ["", "[held_constant]"]
        lines += [f"{_toml_key(k)} = {_toml_value(w)}" for k, w in config.held_constant.items()]
    return "\n".join(lines) + "\n"


def write_campaign_toml(path: str | PathLike[str], config: CampaignConfig) -> None:
    """Write ``campaign.toml`` (atomically)."""
    write_atomic(path, campaign_toml_text(config))


# ---------------------------------------------------------------- CSV files


def format_utc(ts: pd.Timestamp) -> str:
    """``2026-06-03T09:14:02.125Z``: ISO 8601 in UTC, fractional seconds only where present."""
    ts = pd.Timestamp(ts).tz_convert("UTC")
    text = ts.strftime("%Y-%m-%dT%H:%M:%S")
    if ts.microsecond:
        text += f".{ts.microsecond:06d}".rstrip("0")
    return text + "Z"


def _float(value: Any) -> str:
    if value is None or pd.isna(value):
        return ""
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"not a finite number: {value!r}")
    return repr(x)


def _text(value: object) -> str:
    return "" if value is None or pd.isna(value) else str(value)


def _flag(value: object) -> str:
    if value is None or pd.isna(value) or value not in (0, 1):
        raise ValueError(f"valid must be 1/0 or True/False, found {value!r}")
    return "1" if value else "0"


def _time(value: object) -> str:
    if value is None or pd.isna(value):
        raise ValueError("a time is missing")
    ts = pd.Timestamp(value)
    if ts.tzinfo is None:
        raise ValueError(f"time {value!r} has no time zone")
    return format_utc(ts)


_FORMATTERS = {"float": _float, "flag": _flag, "time": _time}


def _columns_of(rows: pd.DataFrame, expected: tuple[str, ...], path: Path) -> pd.DataFrame:
    missing = [c for c in expected if c not in rows.columns]
    unknown = [c for c in rows.columns if c not in expected]
    if missing or unknown:
        raise CampaignLayoutError(describe(
            f"cannot write: missing columns {missing}, unknown columns {unknown}", file=path,
            expected=", ".join(expected)))
    return rows[list(expected)]


def _csv_text(rows: pd.DataFrame, kinds: dict[str, str], path: Path) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(kinds)
    formatters = [_FORMATTERS.get(kind, _text) for kind in kinds.values()]
    for line, values in enumerate(rows.itertuples(index=False, name=None), start=2):
        try:
            writer.writerow([fmt(v) for fmt, v in zip(formatters, values, strict=True)])
        except ValueError as err:
            raise CampaignLayoutError(describe(f"cannot write line {line}: {err}", file=path)
                                      ) from err
    return buf.getvalue()


def write_runsheet(path: str | PathLike[str], rows: pd.DataFrame) -> None:
    """Write ``runsheet.csv`` from a table with exactly the contract's columns (any order),
    and any of its optional ones (``stop_position_m``) after them.

    ``start_utc`` must be tz-aware; ``valid`` bool or 1/0; NaN numbers become empty cells.
    """
    path = Path(path)
    optional = tuple(c for c in OPTIONAL_COLUMN_KINDS if c in rows.columns)
    kinds = {**COLUMN_KINDS, **{c: OPTIONAL_COLUMN_KINDS[c] for c in optional}}
    write_atomic(path, _csv_text(_columns_of(rows, (*RUNSHEET_COLUMNS, *optional), path), kinds,
                                 path))


def write_weather(path: str | PathLike[str], df: pd.DataFrame) -> None:
    """Write ``weather.csv`` from a table with exactly the contract's columns (any order)."""
    path = Path(path)
    kinds = {c: "time" if c == TIME_COLUMN else "float" for c in WEATHER_COLUMNS}
    write_atomic(path, _csv_text(_columns_of(df, WEATHER_COLUMNS, path), kinds, path))
