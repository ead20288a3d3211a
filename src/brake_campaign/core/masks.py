"""Runs of a boolean mask: the one helper behind NaN bursts, zero runs and signal states."""

from __future__ import annotations

import numpy as np


def runs_of(mask: np.ndarray) -> np.ndarray:
    """``(n, 2)`` array of ``[start, stop)`` index pairs of the True runs of ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    d = np.flatnonzero(m[1:] != m[:-1])
    return d.reshape(-1, 2)
