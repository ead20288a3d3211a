"""The test track: an ISO 8608 road profile and the local friction along it.

Both are deterministic for a seed. The rear wheels run over the same wheel track as the
front wheels, later. The two wheel tracks (left, right) share their long waves: a common
profile with the PSD ``γ(n) G_d(n)`` plus an independent one per track with
``(1 − γ(n)) G_d(n)``, so each track has the ISO spectrum and the coherence between them is
``γ(n) = 1 / (1 + (n / n_c)²)`` with ``n_c`` = :data:`COHERENCE_CUTOFF_CPM` (ours; measured
roads are nearly coherent across the car at wavelengths of tens of metres and incoherent at
wavelengths of the track width). Each track gets its own friction field.

ISO 8608 gives the displacement power spectral density of a road class as
``G_d(n) = G_d(n0) (n / n0)^(−w)`` with ``n0 = 0.1 cycles/m`` and ``w = 2``; the classes A … H
step ``G_d(n0)`` by a factor of four from 16·10⁻⁶ m³ (A). The profile is synthesised as a sum
of cosines with random phases on the FFT grid of the track, up to a spatial frequency of
``n_max`` (the tire envelops shorter waves).

The local friction factor (Table 2.1: neither measurable nor controllable) is ``1 + cv · e(x)``
with ``e`` a unit-variance Gaussian field of exponential correlation (correlation length
:data:`FRICTION_CORRELATION_LENGTH_M`, ours), clipped to ``[0.5, 1.5]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brake_campaign.errors import ConfigError, describe

#: ISO 8608 geometric-mean displacement PSD G_d(n0) per road class [m³].
ISO8608_GD0_M3: dict[str, float] = {
    c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")
}
#: ISO 8608 reference spatial frequency n0 [cycles/m].
ISO8608_N0_CPM = 0.1
#: ISO 8608 waviness w [-].
ISO8608_WAVINESS = 2.0
#: Highest spatial frequency synthesised [cycles/m] (ours: the contact patch, ~0.15 m long,
#: envelops shorter waves).
N_MAX_CPM = 4.0
#: Spatial frequency where the left/right coherence has fallen to one half [cycles/m] (ours).
COHERENCE_CUTOFF_CPM = 0.15
#: Correlation length of the local friction field [m] (ours).
FRICTION_CORRELATION_LENGTH_M = 1.0

_STREAM_PROFILE = 1
_STREAM_FRICTION = 2


@dataclass(frozen=True)
class RoadTrack:
    """Profile heights and local friction factors of the two wheel tracks on a uniform grid.

    Arrays are indexed by ``round((x − x0_m) / dx_m)``; ``x`` is the track coordinate [m].
    """

    x0_m: float
    dx_m: float
    z_left_m: np.ndarray
    z_right_m: np.ndarray
    friction_left: np.ndarray
    friction_right: np.ndarray

    @property
    def x_m(self) -> np.ndarray:
        """Track coordinate of every grid point [m]."""
        return self.x0_m + self.dx_m * np.arange(self.z_left_m.size)


def iso8608_psd_m3(n_cpm: np.ndarray, road_class: str) -> np.ndarray:
    """ISO 8608 displacement PSD ``G_d(n)`` of a road class [m³] at ``n_cpm`` [cycles/m] > 0.

    Raises
    ------
    ConfigError
        For an unknown road class.
    """
    if road_class not in ISO8608_GD0_M3:
        raise ConfigError(describe("unknown ISO 8608 road class", expected="A … H",
                                   found=repr(road_class)))
    n = np.asarray(n_cpm, dtype=float)
    return ISO8608_GD0_M3[road_class] * (n / ISO8608_N0_CPM) ** -ISO8608_WAVINESS


def _synthesise(n_points: int, dx_m: float, psd: np.ndarray,
                rng: np.random.Generator) -> np.ndarray:
    """A profile with the one-sided PSD ``psd`` on the rfft grid, random phases."""
    dn = 1.0 / (n_points * dx_m)
    amp = np.sqrt(2.0 * psd * dn)                    # one-sided PSD -> cosine amplitude
    phase = rng.uniform(0.0, 2.0 * np.pi, size=psd.size)
    return np.fft.irfft(0.5 * n_points * amp * np.exp(1j * phase), n=n_points)


def iso8608_tracks(n_points: int, dx_m: float, road_class: str, rng: np.random.Generator,
                   *, n_max_cpm: float = N_MAX_CPM,
                   coherence_cutoff_cpm: float = COHERENCE_CUTOFF_CPM,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Left and right wheel-track profiles after ISO 8608, partly coherent.

    Parameters
    ----------
    n_points : int
        Number of grid points.
    dx_m : float
        Grid spacing [m].
    road_class : str
        ISO 8608 class ``"A"`` … ``"H"``.
    rng : numpy.random.Generator
        Source of the random phases.
    n_max_cpm : float
        Highest spatial frequency [cycles/m].
    coherence_cutoff_cpm : float
        Spatial frequency of one-half coherence [cycles/m].

    Returns
    -------
    tuple of ndarray
        Left and right profile heights [m], zero mean.
    """
    n_cpm = np.fft.rfftfreq(n_points, d=dx_m)
    gd = np.zeros_like(n_cpm)
    band = (n_cpm > 0.0) & (n_cpm <= n_max_cpm)
    gd[band] = iso8608_psd_m3(n_cpm[band], road_class)
    coh = 1.0 / (1.0 + (n_cpm / coherence_cutoff_cpm) ** 2)
    common = _synthesise(n_points, dx_m, coh * gd, rng)
    left = common + _synthesise(n_points, dx_m, (1.0 - coh) * gd, rng)
    right = common + _synthesise(n_points, dx_m, (1.0 - coh) * gd, rng)
    return left, right


def iso8608_profile(n_points: int, dx_m: float, road_class: str, rng: np.random.Generator,
                    *, n_max_cpm: float = N_MAX_CPM) -> np.ndarray:
    """One road-profile track after ISO 8608.

    Parameters
    ----------
    n_points : int
        Number of grid points.
    dx_m : float
        Grid spacing [m].
    road_class : str
        ISO 8608 class ``"A"`` … ``"H"``.
    rng : numpy.random.Generator
        Source of the random phases.
    n_max_cpm : float
        Highest spatial frequency [cycles/m].

    Returns
    -------
    ndarray
        Profile height [m], zero mean.

    Raises
    ------
    ConfigError
        For an unknown road class.
    """
    n_cpm = np.fft.rfftfreq(n_points, d=dx_m)
    gd = np.zeros_like(n_cpm)
    band = (n_cpm > 0.0) & (n_cpm <= n_max_cpm)
    gd[band] = iso8608_psd_m3(n_cpm[band], road_class)
    return _synthesise(n_points, dx_m, gd, rng)


def friction_field(n_points: int, dx_m: float, cv: float, rng: np.random.Generator,
                   *, correlation_length_m: float = FRICTION_CORRELATION_LENGTH_M) -> np.ndarray:
    """Local friction factor along one track: ``1 + cv · e(x)``, clipped to [0.5, 1.5].

    ``e`` is a stationary AR(1) (exponentially correlated) Gaussian field of unit variance.

    Parameters
    ----------
    n_points : int
        Number of grid points.
    dx_m : float
        Grid spacing [m].
    cv : float
        Relative standard deviation of the local friction [-].
    rng : numpy.random.Generator
        Source of the noise.
    correlation_length_m : float
        Correlation length of the field [m].

    Returns
    -------
    ndarray
        Friction factor [-].
    """
    if cv < 0.0:
        raise ConfigError(describe("negative local friction variation", expected=">= 0",
                                   found=f"{cv}"))
    rho = float(np.exp(-dx_m / correlation_length_m))
    white = rng.standard_normal(n_points)
    e = np.empty(n_points)
    e[0] = white[0]
    scale = np.sqrt(1.0 - rho * rho)
    for i in range(1, n_points):        # a few thousand points: a loop is fast enough
        e[i] = rho * e[i - 1] + scale * white[i]
    return np.clip(1.0 + cv * e, 0.5, 1.5)


def make_track(x_start_m: float, x_end_m: float, *, road_class: str = "B",
               friction_cv: float = 0.03, seed: int = 0, dx_m: float = 0.02) -> RoadTrack:
    """Both wheel tracks of the test track between two track coordinates.

    Parameters
    ----------
    x_start_m, x_end_m : float
        Track coordinates covered [m].
    road_class : str
        ISO 8608 class.
    friction_cv : float
        Relative standard deviation of the local friction [-].
    seed : int
        Seed; the same seed gives the same track, bit for bit.
    dx_m : float
        Grid spacing [m].

    Returns
    -------
    RoadTrack
    """
    if not x_end_m > x_start_m:
        raise ConfigError(describe("empty track", expected="x_end_m > x_start_m",
                                   found=f"{x_start_m} .. {x_end_m}"))
    n = int(np.ceil((x_end_m - x_start_m) / dx_m)) + 2
    rng_z = np.random.default_rng([int(seed), _STREAM_PROFILE])
    rng_f = np.random.default_rng([int(seed), _STREAM_FRICTION])
    z_left, z_right = iso8608_tracks(n, dx_m, road_class, rng_z)
    f_left = friction_field(n, dx_m, friction_cv, rng_f)
    f_right = friction_field(n, dx_m, friction_cv, rng_f)
    return RoadTrack(x0_m=float(x_start_m), dx_m=float(dx_m), z_left_m=z_left,
                     z_right_m=z_right, friction_left=f_left, friction_right=f_right)
