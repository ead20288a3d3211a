"""The random-effects (DerSimonian-Laird) weighted mean, which the test day's calibration factor
and the VBOX's reference of the Correvit both pool with (a module of its own, below both).

Hand-written, as it was in the pooling: the mean, its uncertainty and the between-item spread
are a few lines of the closed form of DerSimonian and Laird (1986, the documentation's
bibliography).
"""

from __future__ import annotations

import math

import numpy as np


def random_effects_mean(x: np.ndarray, u: np.ndarray) -> tuple[float, float, float]:
    """DerSimonian-Laird mean of ``x`` with standard uncertainties ``u``: mean, its standard
    uncertainty and the between-item standard deviation ``τ``."""
    w = 1.0 / u**2
    mean_fixed = float(np.sum(w * x) / np.sum(w))
    n = x.size
    q = float(np.sum(w * (x - mean_fixed) ** 2))
    denom = float(np.sum(w) - np.sum(w**2) / np.sum(w))
    tau2 = max(0.0, (q - (n - 1)) / denom) if n > 1 and denom > 0 else 0.0
    ws = 1.0 / (u**2 + tau2)
    return float(np.sum(ws * x) / np.sum(ws)), float(1.0 / math.sqrt(np.sum(ws))), \
        math.sqrt(tau2)
