"""The one type every ingestor returns: canonical channels with their time bases.

Whatever the instrument (Autobox MDF4, measuring-rim CSV, CAN log), a reader returns a
:class:`Recording`. Each :class:`Channel` keeps its own time base (MDF4 files hold several
rasters, CAN messages arrive at their own rate); :meth:`Recording.resample` puts channels on a
common grid, linearly for analog channels and by zero-order hold for bits and codes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np

from brake_campaign.core import schema
from brake_campaign.errors import SignalError, describe


@dataclass
class Channel:
    """One channel: values in the canonical unit on its own time base.

    ``time_s`` is in seconds since the start of the source recording (the MDF start time,
    the rim's ``StartTime_UTC``, the CAN log's zero).
    """

    name: str
    time_s: np.ndarray
    values: np.ndarray
    unit: str
    raw_name: str = ""
    comment: str = ""

    def __repr__(self) -> str:
        span = (f"{self.time_s[0]:.6g} .. {self.time_s[-1]:.6g} s" if self.time_s.size
                else "no samples")
        return (f"Channel({self.name!r}, {self.values.size} samples, {span}, "
                f"{self.unit or 'no unit'}, {self.values.dtype})")

    def __post_init__(self) -> None:
        if self.time_s.shape != self.values.shape[:1]:
            raise SignalError(
                describe("time and values differ in length", channel=self.name,
                         expected=f"{self.time_s.shape[0]} values", found=str(self.values.shape[0]))
            )


@dataclass
class Recording:
    """Canonical channels of one instrument's file, with where they came from."""

    source_path: Path
    source_format: str
    instrument: str
    start_time_utc: datetime | None
    channels: dict[str, Channel]
    metadata: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def __repr__(self) -> str:
        start = self.start_time_utc.isoformat(sep=" ") if self.start_time_utc else "start unknown"
        extra = f", {len(self.warnings)} warning(s)" if self.warnings else ""
        return (f"Recording({self.source_path.name}: {self.source_format}, {self.instrument}, "
                f"{len(self.channels)} channels, {start}{extra})")

    def __getitem__(self, name: str) -> Channel:
        try:
            return self.channels[name]
        except KeyError:
            raise KeyError(
                describe(f"no channel {name!r} in this recording", file=self.source_path,
                         found=", ".join(sorted(self.channels)) or "none")
            ) from None

    def resample(self, time_s: np.ndarray, names: list[str] | None = None) -> dict[str, np.ndarray]:
        """Channels on the grid ``time_s`` (same clock as the channels' ``time_s``).

        Floating-point channels are interpolated linearly, integer and boolean channels held
        from the previous sample; the registry dtype decides. Grid points outside a channel's
        time span get NaN (floats) or the nearest edge value (codes).
        """
        registry = schema.channels()
        out = {}
        for name in names if names is not None else list(self.channels):
            ch = self[name]
            if ch.time_s is time_s or (ch.time_s.shape == time_s.shape
                                       and np.array_equal(ch.time_s, time_s)):
                out[name] = ch.values  # already on the grid: no copy, dtype kept
                continue
            dtype = registry[name].dtype if name in registry else str(ch.values.dtype)
            out[name] = resample_channel(ch.time_s, ch.values, time_s,
                                         hold=not dtype.startswith("float"))
        return out


def resample_channel(t_src: np.ndarray, values: np.ndarray, t_dst: np.ndarray, *,
                     hold: bool) -> np.ndarray:
    """Resample one channel onto ``t_dst`` (pure; ``t_src`` must be increasing).

    ``hold=True`` takes the last sample at or before each grid point (zero-order hold,
    for bits and codes); ``hold=False`` interpolates linearly and gives NaN outside the span.
    """
    if t_src.size == 0:
        return np.full(t_dst.shape, np.nan)
    if hold:
        idx = np.searchsorted(t_src, t_dst, side="right") - 1
        return values[np.clip(idx, 0, t_src.size - 1)]
    v = values.astype(np.float64, copy=False)
    return np.interp(t_dst, t_src, v, left=np.nan, right=np.nan)
