"""What every step of the chain shares: the run's inputs and the part each step adds."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from brake_campaign.errors import ProcessingError, describe
from brake_campaign.process._signal import window
from brake_campaign.process.options import ProcessOptions

Metrics = dict[str, float | int | str | None]
Event = dict[str, Any]
NAN = math.nan


def finite_or_nan(x: float | None) -> float:
    """``x`` as a float, NaN when it is None or not finite."""
    return float(x) if x is not None and math.isfinite(x) else NAN


def event_row(kind: str, time_s: float, value: float = NAN) -> tuple[Event, ...]:
    """An event row, or none where the time is not known."""
    if not math.isfinite(time_s):
        return ()
    return ({"kind": kind, "time_s": float(time_s), "value": finite_or_nan(value)},)


@dataclass(frozen=True)
class Part:
    """What a step adds to the run's outputs."""

    metrics: Mapping[str, Any] = field(default_factory=dict)
    flags: tuple[str, ...] = ()
    events: tuple[Event, ...] = ()
    derived: Mapping[str, np.ndarray] = field(default_factory=dict)


class Signals:
    """Float64 views of the canonical channels; absent or all-NaN channels read as None."""

    def __init__(self, frame: pd.DataFrame) -> None:
        self._frame = frame

    def get(self, name: str) -> np.ndarray | None:
        """Channel ``name`` as float64 [its unit], None when absent or all NaN."""
        if name not in self._frame.columns:
            return None
        col = self._frame[name]
        if isinstance(col.dtype, np.dtype):
            x = np.asarray(col.to_numpy(), dtype=np.float64)
        else:   # pandas extension dtypes (nullable integers, Arrow) carry pd.NA
            x = col.to_numpy(dtype=np.float64, na_value=np.nan)
        return x if np.isfinite(x).any() else None


@dataclass(frozen=True)
class RunInputs:
    """What every step may read: the run's time base, its channels and the options."""

    t: np.ndarray
    signals: Signals
    options: ProcessOptions
    run_id: str | None

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @cached_property
    def dt(self) -> float:
        """Median sample interval [s] (computed once: every step reads it)."""
        return float(np.median(np.diff(self.t)))

    @property
    def fs(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / self.dt

    def nan(self) -> np.ndarray:
        """An array of NaN on the run's time base."""
        return np.full(self.n, np.nan)

    @classmethod
    def from_frame(cls, signals: pd.DataFrame, options: ProcessOptions, run_id: str | None
                   ) -> RunInputs:
        """Check the time base (the one thing that raises) and wrap the channels."""
        return cls(time_base(signals, run_id), Signals(signals), options, run_id)


def time_base(signals: pd.DataFrame, run_id: str | None) -> np.ndarray:
    """``time_s`` as float64 [s]; raises unless it has >= 100 finite, increasing samples."""
    if "time_s" not in signals.columns:
        raise ProcessingError(describe("no time base", run_id=run_id, channel="time_s",
                                       expected="a time_s column", found=str(list(signals)[:8])))
    t = signals["time_s"].to_numpy(dtype=np.float64, na_value=np.nan)
    if t.size < 100:
        raise ProcessingError(describe("recording too short to process", run_id=run_id,
                                       channel="time_s", expected=">= 100 samples",
                                       found=str(t.size)))
    d = np.diff(t)
    if not np.isfinite(t).all() or not (d > 0).all():
        bad = int(np.argmax(~(d > 0))) if not (d > 0).all() else -1
        raise ProcessingError(describe("time base not strictly increasing and finite",
                                       run_id=run_id, channel="time_s",
                                       found=f"first bad step at sample {bad}"))
    return t


def window_mean(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> float:
    """Mean of the finite samples of ``x`` in ``[t0, t1]`` (NaN where none or unknown)."""
    if not (math.isfinite(t0) and math.isfinite(t1)):
        return NAN
    seg = x[window(t, t0, t1)]
    seg = seg[np.isfinite(seg)]
    return float(seg.mean()) if seg.size else NAN

