"""Wheel-load dynamics per band, measured inside a window ([Thesis]_, 2.3.2, 3.2.2).

The relevant wheel-load content lies below 20-30 Hz (noise at 100 Hz and more, [Thesis]_ 3.2.2).
Three bands split it: the body modes (0.5-3 Hz), the ABS cycles (3-8 Hz) and the wheel hop
(8-20 Hz). Inside a window (the MFDD window, or steady driving before the trigger) the wheel load
first loses the load transfer of the deceleration, then its linear trend, and each band is cut
out of the segment's spectrum (an ideal band-pass on the segment: no filter transients from
outside the window). The dynamic load coefficient is the standard deviation over the static load.

The load transfer ``m h a / (2 l)`` (front +, rear −) is the quasi-static one: it reaches the
wheels through the body, which passes it below its pitch mode and not above (the pitch mode's
inertia takes the rest). So it is low-passed at the body's pitch frequency
(:func:`pitch_frequency_hz`, from the vehicle's masses, pitch inertia, springs and tires) before
it is subtracted: an instantaneous transfer would put the deceleration's ABS swings into the
ABS band of the wheel load (10-25 % of its std on simulated campaigns) that the body never
passed on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_campaign.campaign.vehicle import VehicleConfig

#: the bands of the wheel-load dynamics: name -> (low, high) [Hz]
LOAD_BANDS: dict[str, tuple[float, float]] = {
    "body": (0.5, 3.0),
    "abs": (3.0, 8.0),
    "hop": (8.0, 20.0),
}
#: the whole dynamic band [Hz]
DYNAMIC_BAND_HZ = (0.5, 20.0)


def load_transfer_n(deceleration_mps2: np.ndarray, *, mass_kg: float, cg_height_m: float,
                    wheelbase_m: float, front: bool) -> np.ndarray:
    """Quasi-static load transfer of one wheel [N]: ``± m h a / (2 l)`` (front +, rear −)."""
    a = np.asarray(deceleration_mps2, dtype=np.float64)
    sign = 1.0 if front else -1.0
    return sign * mass_kg * cg_height_m * a / (2.0 * wheelbase_m)


def pitch_frequency_hz(*, sprung_mass_kg: float, pitch_inertia_kgm2: float,
                       arm_front_m: float, arm_rear_m: float, rate_front_npm: float,
                       rate_rear_npm: float) -> float:
    """Undamped frequency [Hz] of the body's pitch-dominated mode (heave and pitch coupled).

    ``sprung_mass_kg`` [kg] and ``pitch_inertia_kgm2`` [kg m²] on two springs per axle of
    ``rate_front_npm`` / ``rate_rear_npm`` [N/m] each (a wheel's spring rate in series with its
    tire), ``arm_front_m`` / ``arm_rear_m`` [m] ahead of and behind the body's centre of
    gravity. The mode whose kinetic energy is more in the pitch than in the heave.
    """
    kf, kr = 2.0 * rate_front_npm, 2.0 * rate_rear_npm
    a, b = arm_front_m, arm_rear_m
    stiff = np.array([[kf + kr, -kf * a + kr * b], [-kf * a + kr * b, kf * a * a + kr * b * b]])
    mass = np.array([sprung_mass_kg, pitch_inertia_kgm2])
    lam, vec = np.linalg.eig(stiff / np.sqrt(np.outer(mass, mass)))
    j = int(np.argmax(np.abs(vec[1])))           # the eigenvector's pitch share (mass-scaled)
    return float(math.sqrt(max(float(lam[j].real), 0.0)) / (2.0 * math.pi))


def body_pitch_frequency_hz(vehicle: VehicleConfig) -> float:
    """The vehicle's pitch mode [Hz] (:func:`pitch_frequency_hz`): the sprung mass (less the
    unsprung masses) about its own centre of gravity, on each corner's spring rate at the wheel
    in series with its tire (1.40 Hz for the default vehicle; the simulator's six-coordinate
    model, with the wheels' own motion, has 1.45 Hz)."""
    mu_f, mu_r = vehicle.unsprung_mass_front_kg, vehicle.unsprung_mass_rear_kg
    sprung = vehicle.mass_kg - 2.0 * (mu_f + mu_r)
    offset = (2.0 * mu_r * vehicle.l_rear_m - 2.0 * mu_f * vehicle.l_front_m) / sprung
    k_t = vehicle.tire_vertical_stiffness_npm
    k_w = vehicle.wheel_rates_npm()
    kf, kr = (float(k * k_t / (k + k_t)) for k in (k_w[0], k_w[2]))
    return pitch_frequency_hz(sprung_mass_kg=sprung, pitch_inertia_kgm2=vehicle.pitch_inertia_kgm2,
                              arm_front_m=vehicle.l_front_m - offset,
                              arm_rear_m=vehicle.l_rear_m + offset, rate_front_npm=kf,
                              rate_rear_npm=kr)


def band_limited(x: np.ndarray, sample_rate_hz: float, low_hz: float, high_hz: float
                 ) -> np.ndarray:
    """The part of a segment [unit] between ``low_hz`` and ``high_hz`` [Hz].

    The segment loses its linear trend, is mirrored to twice its length (no jump at the wrap)
    and an ideal band-pass is applied to its spectrum. NaN if the segment holds a NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    if n < 8 or not np.isfinite(x).all():
        return np.full(n, np.nan)
    i = np.arange(n, dtype=np.float64)
    slope, icpt = np.polyfit(i, x, 1)
    r = x - (slope * i + icpt)
    ext = np.concatenate((r, r[::-1]))
    spec = np.fft.rfft(ext)
    f = np.fft.rfftfreq(ext.size, 1.0 / sample_rate_hz)
    spec[(f < low_hz) | (f > high_hz)] = 0.0
    return np.fft.irfft(spec, n=ext.size)[:n]


def band_std(x: np.ndarray, sample_rate_hz: float, low_hz: float, high_hz: float) -> float:
    """Standard deviation [unit] of a segment's content between ``low_hz`` and ``high_hz``."""
    y = band_limited(x, sample_rate_hz, low_hz, high_hz)
    return float(np.sqrt(np.mean(y * y))) if y.size and np.isfinite(y).all() else math.nan


def band_stds(x: np.ndarray, sample_rate_hz: float, bands: list[tuple[float, float]]
              ) -> list[float]:
    """:func:`band_std` for several bands [Hz] at once (one spectrum, Parseval)."""
    return [float(v) for v in band_stds_rows(np.atleast_2d(x), sample_rate_hz, bands)[0]]


def band_stds_rows(x: np.ndarray, sample_rate_hz: float, bands: list[tuple[float, float]]
                   ) -> np.ndarray:
    """:func:`band_std` of every row of a 2-D array [unit] and band [Hz]: (rows, bands).

    One detrend and one FFT for all rows; a row holding a NaN gives NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    rows, n = x.shape
    out = np.full((rows, len(bands)), np.nan)
    ok = np.isfinite(x).all(axis=1)
    if n < 8 or not ok.any():
        return out
    i = np.arange(n, dtype=np.float64)
    design = np.column_stack((i, np.ones(n)))
    coef, *_ = np.linalg.lstsq(design, x[ok].T, rcond=None)
    r = x[ok] - (design @ coef).T
    ext = np.concatenate((r, r[:, ::-1]), axis=1)
    m = ext.shape[1]
    p = np.abs(np.fft.rfft(ext, axis=1)) ** 2
    p[:, 1:(m + 1) // 2] *= 2.0                   # one-sided: both halves of the spectrum
    f = np.fft.rfftfreq(m, 1.0 / sample_rate_hz)
    for j, (lo, hi) in enumerate(bands):
        sel = (f >= lo) & (f <= hi)
        out[ok, j] = np.sqrt(p[:, sel].sum(axis=1)) / m
    return out


@dataclass(frozen=True)
class LoadDynamics:
    """Standard deviation per band [N], total dynamic std [N] and the coefficient [1]."""

    band_std_n: dict[str, float]
    dynamic_std_n: float
    dlc: float


def load_dynamics(fz_n: np.ndarray, sample_rate_hz: float, static_load_n: float,
                  transfer_n: np.ndarray | None = None) -> LoadDynamics:
    """Wheel-load dynamics of a segment [N] (see the module docstring).

    ``transfer_n`` [N], the quasi-static load transfer over the segment, is removed first.
    """
    x = np.asarray(fz_n, dtype=np.float64)
    if transfer_n is not None:
        x = x - np.asarray(transfer_n, dtype=np.float64)
    return load_dynamics_rows(x[None, :], sample_rate_hz, np.array([static_load_n]))[0]


def load_dynamics_rows(fz_n: np.ndarray, sample_rate_hz: float, static_load_n: np.ndarray
                       ) -> list[LoadDynamics]:
    """:func:`load_dynamics` of every row of ``fz_n`` [N] (load transfer already removed),
    with one static load [N] per row; one spectrum for all rows."""
    x = np.asarray(fz_n, dtype=np.float64)
    stds = band_stds_rows(x, sample_rate_hz, [*LOAD_BANDS.values(), DYNAMIC_BAND_HZ])
    out = []
    for row, static in zip(stds, np.asarray(static_load_n, dtype=np.float64), strict=True):
        bands = {k: float(v) for k, v in zip(LOAD_BANDS, row[:-1], strict=True)}
        total = float(row[-1])
        out.append(LoadDynamics(bands, total, total / static if static else math.nan))
    return out


def axle_std(stds_n: list[float]) -> float:
    """The band standard deviation of an axle [N]: the RMS of its wheels' [N] (their mean
    band power, square-rooted)."""
    x = np.asarray(stds_n, dtype=np.float64)
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def band_agreement(estimate: np.ndarray, reference: np.ndarray, sample_rate_hz: float
                   ) -> dict[str, tuple[float, float]]:
    """Per band of :data:`LOAD_BANDS`: (coherence [1], RMS difference [unit]) of two segments.

    The coherence is Welch's magnitude-squared coherence (Hann segments of 1 s, or the whole
    segment when shorter, half overlapping, each detrended linearly) averaged over the band;
    the RMS difference is that of the band-limited difference (:func:`band_std`).
    """
    a = np.asarray(estimate, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.size < 64 or not (np.isfinite(a).all() and np.isfinite(b).all()):
        return {k: (math.nan, math.nan) for k in LOAD_BANDS}
    f, coh = welch_coherence(a, b, sample_rate_hz, int(min(a.size, round(sample_rate_hz))))
    rms = band_stds(a - b, sample_rate_hz, list(LOAD_BANDS.values()))
    out: dict[str, tuple[float, float]] = {}
    for (k, (lo, hi)), r in zip(LOAD_BANDS.items(), rms, strict=True):
        sel = (f >= lo) & (f <= hi)
        out[k] = (float(np.mean(coh[sel])) if sel.any() else math.nan, r)
    return out


def welch_coherence(a: np.ndarray, b: np.ndarray, sample_rate_hz: float, nperseg: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude-squared coherence of two finite signals (Welch: Hann, 50 % overlap, linear
    detrend per segment), both spectra from one FFT per segment: (frequencies [Hz], [1]).

    The same estimate as :func:`scipy.signal.coherence` with these settings.
    """
    n = int(nperseg)
    hop = n - n // 2
    starts = np.arange(0, a.size - n + 1, hop)
    idx = starts[:, None] + np.arange(n)[None, :]
    seg = np.stack((a[idx], b[idx]))                  # (2, segments, n)
    i = np.arange(n, dtype=np.float64)
    design = np.column_stack((i, np.ones(n)))
    flat = seg.reshape(-1, n)
    coef, *_ = np.linalg.lstsq(design, flat.T, rcond=None)
    flat = (flat - (design @ coef).T) * np.hanning(n + 1)[:-1]     # periodic Hann, as scipy
    spec = np.fft.rfft(flat, axis=1).reshape(2, starts.size, -1)
    pxx = np.mean(np.abs(spec[0]) ** 2, axis=0)
    pyy = np.mean(np.abs(spec[1]) ** 2, axis=0)
    pxy = np.mean(spec[0] * np.conj(spec[1]), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.abs(pxy) ** 2 / (pxx * pyy)
    return np.fft.rfftfreq(n, 1.0 / sample_rate_hz), np.asarray(coh)
