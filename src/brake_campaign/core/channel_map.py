"""Channel maps: raw instrument channel names to canonical channels, with unit conversion.

A channel map is a TOML file with one table per instrument (``autobox``, ``rim``, ``can``),
each mapping a raw name to ``{ canonical = "...", unit = "<raw unit>" }``. The canonical unit
comes from ``data_schema/channels.toml``; the conversion from ``data_schema/units.toml``.
The maps shipped with the package live in ``data_schema/channel_maps/``; a campaign can name
one of them or a file of its own. Nothing outside a channel map mentions a raw name.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

from brake_campaign.core import schema
from brake_campaign.core.resources import resource_dir
from brake_campaign.core.units import LinearConversion, conversion
from brake_campaign.errors import ConfigError, did_you_mean

INSTRUMENTS = ("autobox", "rim", "can")


@dataclass(frozen=True)
class ChannelMapping:
    """How one raw channel becomes one canonical channel."""

    instrument: str
    raw_name: str
    canonical: str
    raw_unit: str
    conversion: LinearConversion


@dataclass(frozen=True)
class ChannelMap:
    name: str
    description: str
    source: str
    mappings: dict[str, dict[str, ChannelMapping]] = field(default_factory=dict)

    def for_instrument(self, instrument: str) -> dict[str, ChannelMapping]:
        """Raw name -> mapping for one instrument (empty if the map has none)."""
        return self.mappings.get(instrument, {})

    def by_canonical(self, instrument: str) -> dict[str, ChannelMapping]:
        """Canonical name -> mapping for one instrument (for writers and simulators)."""
        return {m.canonical: m for m in self.for_instrument(instrument).values()}

    @classmethod
    def from_dict(cls, data: dict, *, source: str, instruments: tuple[str, ...] | None = None
                  ) -> ChannelMap:
        """Build and check a map from parsed TOML. ``instruments`` limits which tables may appear
        (``None``: the standard instruments)."""
        allowed = set(instruments or INSTRUMENTS) | {"name", "description"}
        unknown = set(data) - allowed
        if unknown:
            raise ConfigError(
                f"{source}: unknown table(s) {sorted(unknown)} in channel map; "
                f"expected {sorted(allowed)}"
            )
        registry = schema.channels()
        mappings: dict[str, dict[str, ChannelMapping]] = {}
        for instrument in sorted(set(data) - {"name", "description"}):
            table = data[instrument]
            seen: dict[str, str] = {}
            out = {}
            for raw_name, row in table.items():
                bad = not isinstance(row, dict) or set(row) - {"canonical", "unit"}
                if bad or "canonical" not in row:
                    raise ConfigError(
                        f"{source} [{instrument}] {raw_name!r}: expected "
                        "{ canonical = \"...\", unit = \"...\" }, found " + repr(row)
                    )
                canonical = row["canonical"]
                if canonical not in registry:
                    hint = did_you_mean(canonical, registry)
                    raise ConfigError(
                        f"{source} [{instrument}] {raw_name!r}: canonical channel {canonical!r} "
                        f"is not in data_schema/channels.toml{hint}"
                    )
                if canonical in seen:
                    raise ConfigError(
                        f"{source} [{instrument}]: {canonical!r} is mapped twice "
                        f"({seen[canonical]!r} and {raw_name!r})"
                    )
                seen[canonical] = raw_name
                raw_unit = row.get("unit", registry[canonical].unit)
                out[raw_name] = ChannelMapping(
                    instrument=instrument,
                    raw_name=raw_name,
                    canonical=canonical,
                    raw_unit=raw_unit,
                    conversion=conversion(raw_unit, registry[canonical].unit),
                )
            mappings[instrument] = out
        return cls(
            name=str(data.get("name", source)),
            description=str(data.get("description", "")),
            source=source,
            mappings=mappings,
        )


def shipped_maps() -> list[str]:
    """Names of the channel maps shipped with the package."""
    return sorted(p.stem for p in (resource_dir("data_schema") / "channel_maps").glob("*.toml"))


def load_channel_map(
    name_or_path: str | PathLike[str] = "default", *, base_dir: str | PathLike[str] | None = None
) -> ChannelMap:
    """Load a shipped map by name, or a map file (relative paths against ``base_dir``)."""
    text = str(name_or_path)
    shipped = resource_dir("data_schema") / "channel_maps" / f"{text}.toml"
    if "/" not in text and not text.endswith(".toml") and shipped.is_file():
        path = shipped
    else:
        path = Path(text)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        if not path.is_file():
            raise ConfigError(
                f"channel map {text!r}: no such file {path} and no shipped map of that name "
                f"(shipped: {shipped_maps()})"
            )
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read channel map: {err.strerror or err}") from err
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: channel map is not valid TOML: {err}") from err
    return ChannelMap.from_dict(data, source=str(path))
