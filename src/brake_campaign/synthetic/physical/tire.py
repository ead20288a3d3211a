"""Tire model: μ–slip curves (Burckhardt), load degression, relaxation, vertical spring.

Longitudinal force of one tire::

    F_x = F_z,eff · g(F_z,eff) · s_μ · μ_B(κ')  +  d_x · (F_z,eff / F_z0) · du/dt

* ``μ_B(λ) = c1 (1 − exp(−c2 λ)) − c3 λ`` is Burckhardt's curve (Burckhardt 1993, coefficients
  as tabulated in Kiencke & Nielsen 2000, *Automotive Control Systems*) for the road
  condition, odd in the slip.
* ``g(F_z) = 1 − k_deg (F_z − F_z0) / F_z0`` makes the friction degressive in wheel load: twice
  the load gives less than twice the force (the usual behaviour of passenger-car tires, cf.
  Pacejka 2006, *Tire and Vehicle Dynamics*, p_Dx2 ≈ −0.05 … −0.1).
* ``s_μ`` is the run's peak-friction scale times the local friction factor of the track.
* ``κ' = u / σ`` is the transient slip of Pacejka's single-contact-point model (2006, §7.2):
  ``du/dt = V_s − |V_x| u / σ`` with the slip velocity ``V_s = V_x − ω r_eff``. In steady state
  ``κ' = λ_B`` (seed eq. 2.27); after a change it follows within the relaxation length σ, about
  5 ms at 100 km/h. The model stays regular at standstill, where a slip ratio is not.
* ``F_z,eff`` is the wheel load the tread carries: it follows a rising wheel load with the
  same relaxation (new tread elements must deform first) and a falling one at once (a lifted
  wheel loses its force immediately) — the asymmetry the seed describes in section 2.3.2.
* ``d_x`` is a small carcass damping (ours) that keeps the wheel–tire torsion mode damped at
  walking speed, where the relaxation term no longer damps it.

The vertical tire is a spring and a damper that can lift off (force never negative).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from brake_campaign.errors import ConfigError, describe

#: Burckhardt coefficients (c1 [-], c2 [-], c3 [-]) per road condition, from Kiencke & Nielsen
#: (2000), after Burckhardt (1993).
BURCKHARDT_COEFFS: dict[str, tuple[float, float, float]] = {
    "dry": (1.2801, 23.99, 0.52),      # asphalt, dry
    "wet": (0.857, 33.822, 0.347),     # asphalt, wet
    "concrete_dry": (1.1973, 25.168, 0.5373),
    "cobblestone_dry": (1.3713, 6.4565, 0.6691),
    "cobblestone_wet": (0.4004, 33.708, 0.1204),
    "snow": (0.1946, 94.129, 0.0646),
}


@dataclass(frozen=True)
class TireParams:
    """Parameters of the Pirelli P6000 205/55 R16 model.

    Only the tire size and r_eff are in the seed's Table 3.1 (r_eff lives in
    :class:`~brake_campaign.synthetic.physical.vehicle.VehicleParams`); every value here is ours,
    chosen from published orders of magnitude for this tire class, as each field says.
    """

    #: Nominal wheel load F_z0 at which the Burckhardt curve holds unchanged [N]
    #: (ours: about the static front wheel load).
    nominal_load_n: float = 4500.0
    #: Load degression k_deg: relative friction loss per relative load increase [-] (ours).
    load_degression: float = 0.10
    #: Bounds of the degression factor g(F_z), so that extreme loads stay physical [-].
    degression_min: float = 0.6
    degression_max: float = 1.2
    #: Longitudinal relaxation length σ [m] (ours; passenger-car tires 0.1 … 0.3 m).
    relaxation_length_m: float = 0.15
    #: Speed below which the relaxation of a rising load no longer slows down [m/s] (ours).
    relaxation_min_speed_mps: float = 1.0
    #: Carcass damping d_x at the nominal load [N s/m] (ours).
    carcass_damping_nspm: float = 800.0
    #: Vertical stiffness at 2.3 bar [N/m] (ours; 205/55 R16 at standard pressure ~250 kN/m).
    vertical_stiffness_npm: float = 250_000.0
    #: Vertical damping [N s/m] (ours; a rolling tire damps little).
    vertical_damping_nspm: float = 150.0
    #: Rolling-resistance coefficient f_R [-] (ours; summer tire on asphalt).
    rolling_resistance_coeff: float = 0.011


def burckhardt_coeffs(road_condition: str) -> tuple[float, float, float]:
    """Burckhardt coefficients ``(c1, c2, c3)`` for a road condition.

    Raises
    ------
    ConfigError
        For a road condition that has no curve.
    """
    try:
        return BURCKHARDT_COEFFS[road_condition]
    except KeyError:
        raise ConfigError(
            describe("unknown road condition", expected=" | ".join(BURCKHARDT_COEFFS),
                     found=repr(road_condition))
        ) from None


@njit(cache=True)
def mu_burckhardt(slip: float, c1: float, c2: float, c3: float) -> float:
    """Burckhardt friction coefficient, odd in the slip.

    Parameters
    ----------
    slip : float
        Braking slip λ_B (positive when braking) [-].
    c1, c2, c3 : float
        Burckhardt coefficients [-].

    Returns
    -------
    float
        Friction coefficient μ [-], with the sign of the slip.
    """
    a = abs(slip)
    if a > 1.0:
        a = 1.0
    mu = c1 * (1.0 - np.exp(-c2 * a)) - c3 * a
    return mu if slip >= 0.0 else -mu


@njit(cache=True)
def load_degression_factor(fz_n: float, fz0_n: float, k_deg: float,
                           g_min: float, g_max: float) -> float:
    """Degression factor g(F_z) = 1 − k_deg (F_z − F_z0)/F_z0, clipped to [g_min, g_max] [-]."""
    g = 1.0 - k_deg * (fz_n - fz0_n) / fz0_n
    if g < g_min:
        return g_min
    if g > g_max:
        return g_max
    return g


def mu_slip(slip: np.ndarray, road_condition: str = "dry", *, fz_n: float | None = None,
            params: TireParams | None = None, mu_scale: float = 1.0) -> np.ndarray:
    """Steady-state friction coefficient F_x/F_z against braking slip.

    Parameters
    ----------
    slip : ndarray
        Braking slip λ_B [-].
    road_condition : str
        A key of :data:`BURCKHARDT_COEFFS`.
    fz_n : float, optional
        Wheel load [N]; ``None`` means the nominal load (no degression).
    params : TireParams, optional
        Tire parameters (defaults if ``None``).
    mu_scale : float
        Scale on the whole curve (peak-friction scale, local friction) [-].

    Returns
    -------
    ndarray
        μ = F_x / F_z [-].
    """
    p = params or TireParams()
    c1, c2, c3 = burckhardt_coeffs(road_condition)
    s = np.asarray(slip, dtype=float)
    a = np.clip(np.abs(s), 0.0, 1.0)
    mu = np.sign(s) * (c1 * (1.0 - np.exp(-c2 * a)) - c3 * a)
    g = 1.0 if fz_n is None else load_degression_factor(
        float(fz_n), p.nominal_load_n, p.load_degression, p.degression_min, p.degression_max)
    return mu * g * mu_scale


def optimum_slip(road_condition: str = "dry") -> tuple[float, float]:
    """Slip of the μ–slip maximum and the maximum itself (nominal load, unit scale).

    ``dμ/dλ = c1 c2 exp(−c2 λ) − c3 = 0`` gives ``λ* = ln(c1 c2 / c3) / c2``.

    Returns
    -------
    tuple of float
        ``(λ* [-], μ_max [-])``.
    """
    c1, c2, c3 = burckhardt_coeffs(road_condition)
    lam = float(np.log(c1 * c2 / c3) / c2) if c3 > 0.0 else 1.0
    lam = min(lam, 1.0)
    return lam, float(c1 * (1.0 - np.exp(-c2 * lam)) - c3 * lam)
