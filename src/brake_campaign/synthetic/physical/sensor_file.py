"""The simulator's sensors from a TOML file: every range of :class:`SensorRanges`, by name.

``brake-campaign simulate --sensors FILE`` reads a flat table whose keys are the fields of
:class:`~brake_campaign.synthetic.physical.realistic.SensorRanges` (each documented there with
its unit). A range is a pair ``[lo, hi]`` drawn uniformly (``lo == hi`` fixes it), a scalar a
single number; a key left out keeps its default. For example, a Correvit without any height
sensitivity and a latency of 8 ms::

    correvit_height_per_m = [0.0, 0.0]
    correvit_latency_s = [0.008, 0.008]
    lb_beam_width_m = [0.040, 0.040]

An unknown key (with the key probably meant), a value of the wrong shape, a range whose ends
are reversed or a negative value where none can be is a :class:`~brake_campaign.errors
.ConfigError` that names the file and the key. Only ``correvit_height_per_m`` may be negative.
"""

from __future__ import annotations

import dataclasses
import math
from os import PathLike
from pathlib import Path
from typing import Any

from brake_campaign.core.toml_file import read_toml
from brake_campaign.errors import ConfigError, describe, did_you_mean
from brake_campaign.synthetic.physical.realistic import SensorRanges

#: the only range whose values may be negative (a sensor that reads faster when farther)
SIGNED = frozenset({"correvit_height_per_m"})


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _problem(key: str, value: Any, pair: bool) -> str:
    """What is wrong with one value, or ``""``."""
    if pair:
        if not (isinstance(value, list) and len(value) == 2 and all(map(_is_number, value))):
            return f"expected a range [lo, hi] of two finite numbers, found {value!r}"
        lo, hi = (float(v) for v in value)
        if lo > hi:
            return f"the range's ends are reversed: [{lo:g}, {hi:g}]"
        values = [lo, hi]
    else:
        if not _is_number(value):
            return f"expected one finite number, found {value!r}"
        values = [float(value)]
    if key not in SIGNED and min(values) < 0:
        return f"expected values >= 0, found {value!r}"
    return ""


def sensor_ranges_from_dict(data: dict[str, Any], *, file: str | PathLike[str]) -> SensorRanges:
    """Validate a parsed table into :class:`SensorRanges`; ``file`` names it in errors."""
    fields = {f.name: f for f in dataclasses.fields(SensorRanges)}
    defaults = SensorRanges()
    problems: list[str] = []
    values: dict[str, Any] = {}
    for key, value in data.items():
        if key not in fields:
            problems.append(f"{key}: unknown key{did_you_mean(key, fields)}; known keys: "
                            + ", ".join(fields))
            continue
        pair = isinstance(getattr(defaults, key), tuple)
        why = _problem(key, value, pair)
        if why:
            problems.append(f"{key}: {why}")
        else:
            values[key] = (tuple(float(v) for v in value) if pair else float(value))
    if problems:
        raise ConfigError("\n".join(describe(p, file=file) for p in problems))
    return dataclasses.replace(defaults, **values)


def load_sensor_ranges(path: str | PathLike[str]) -> SensorRanges:
    """The :class:`SensorRanges` of a sensors file (module docstring).

    Raises
    ------
    ConfigError
        The file cannot be read, is not TOML, or holds an unknown key or an impossible value.
    """
    path = Path(path)
    return sensor_ranges_from_dict(read_toml(path, "sensors file"), file=path)


def sensor_ranges_toml(ranges: SensorRanges | None = None) -> str:
    """``ranges`` (default: the defaults) as the text of a sensors file, one key a line."""
    r = ranges or SensorRanges()
    lines = []
    for f in dataclasses.fields(r):
        v = getattr(r, f.name)
        lines.append(f"{f.name} = [{v[0]!r}, {v[1]!r}]" if isinstance(v, tuple)
                     else f"{f.name} = {v!r}")
    return "\n".join(lines) + "\n"
