"""The brake factors of a run: brake torque per wheel-brake pressure [N m/bar], calibrated.

Table 3.1 gives about 24 N m/bar at the front and 10 N m/bar at the rear at a pad friction
μ_PD ≈ 0.4, but the pads' friction moves by 10-20 % with their temperature and bedding: a
constant factor makes every braking force and every μ off by as much. Each run calibrates its
own where it can:

* **front**, from the measuring rim at FL: the rim measures the torque about the wheel axis
  that the tire and the rim well put on the hub, ``M_y = −F_B r + J_o dω/dt`` (the parts
  outboard of the sensor, ``J_o``, turn with the wheel). The hub, the disc and the drive shaft
  inboard of it take the brake torque, their own inertia ``J_i = J_W − J_o`` and, while the
  clutch is coupled, the engine's share through the differential::

      M_B = −M_y − J_i dω/dt − [coupled] J_e/4 (dω_fl/dt + dω_fr/dt) − f_R F_z r

  (the rolling resistance the tire carries is on the tire's side of the balance the
  processing writes, ``F_B = (M_B + J dω/dt)/r + f_R F_z``). The factor is the least-squares
  slope of that torque on the FL wheel-brake pressure through the ABS phase, both low-passed
  alike, through the origin: no pressure, no brake torque. (With a free intercept the slope
  follows the disc's warming through the stop wherever the ABS's pressure level drifts with
  it: 1.2 % off on simulated runs, against 0.35 % through the origin; a pressure sensor's
  offset of 0.1 bar is 0.1 % of the mean pressure.) FR takes FL's (the two front brakes are
  alike: one pad type, one disc type).
* **rear**, from the braking-force balance: in the MFDD window the four braking forces carry
  ``m a − F_drag − m g sin α``; with the front forces from the calibrated front factor, the
  rear factor is what makes the balance close, one factor for both rear brakes.

Uncertainties: the front slope's from a block jackknife over blocks of an ABS cycle (the
residual is coloured at the ABS frequency); the rear factor's from the block
jackknife of the balance, the front factor's uncertainty (the front forces carry it), and the
vehicle mass's when ``vehicle.toml`` gives one. Where the rim is missing the front falls back to
the constant of ``vehicle.toml`` (Table 3.1's by default), and so does the rear where the front
is not calibrated or the balance cannot be formed; the method column says which, and a QC
note says so.

Written by hand: a slope with a block jackknife is a few lines of numpy; no library adds what
this needs (the blocks in time, the torque balance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: shortest run of samples a block spans by default, in ABS cycles
BLOCK_CYCLES = 3
#: fewest blocks the jackknife needs
MIN_BLOCKS = 3


@dataclass(frozen=True)
class BrakeFactor:
    """One axle's brake factor [N m/bar], its standard uncertainty [N m/bar] and its method.

    ``method``: ``"rim"`` (front, from the measuring rim's torque), ``"balance"`` (rear, from
    the braking-force balance) or ``"table"`` (the constant of ``vehicle.toml``).
    """

    value_nmpbar: float
    u_nmpbar: float
    method: str
    note: str = ""

    @property
    def u_rel(self) -> float:
        """Relative standard uncertainty [1]."""
        return self.u_nmpbar / self.value_nmpbar if self.value_nmpbar else math.nan


def block_length(n: int, abs_period_samples: float, *, cycles: int = BLOCK_CYCLES) -> int:
    """Samples per jackknife block: ``cycles`` ABS periods (a tenth of the window where the
    period is unknown), at least one sample."""
    if math.isfinite(abs_period_samples) and abs_period_samples > 0:
        return max(1, int(math.ceil(cycles * abs_period_samples)))
    return max(1, n // 10)


def slope_with_jackknife(x: np.ndarray, y: np.ndarray, block: int
                         ) -> tuple[float, float, int]:
    """Least-squares slope of ``y`` on ``x`` through the origin, ``Σxy / Σx²``, its
    block-jackknife standard uncertainty (NaN with fewer than :data:`MIN_BLOCKS` blocks) and
    the number of blocks."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 10 or float(x @ x) <= 0:
        return math.nan, math.nan, 0
    b = float(x @ y / (x @ x))
    k = x.size // block
    if k < MIN_BLOCKS:
        return b, math.nan, k
    m = k * block
    xb, yb = x[:m].reshape(k, block), y[:m].reshape(k, block)
    sxy, sxx = (xb * yb).sum(1), (xb * xb).sum(1)
    loo = (sxy.sum() - sxy) / (sxx.sum() - sxx)
    u = math.sqrt((k - 1) / k * float(np.sum((loo - loo.mean()) ** 2)))
    return b, u, k


def front_factor_from_rim(my_rim_nm: np.ndarray, p_wbc_bar: np.ndarray,
                          omega_dot_rps2: np.ndarray, sel: np.ndarray, *,
                          inboard_inertia_kgm2: float,
                          engine_torque_nm: np.ndarray | None = None,
                          rolling_torque_nm: np.ndarray | float = 0.0,
                          block_samples: int) -> tuple[float, float, int]:
    """The front brake factor from the rim's torque (module docstring).

    Parameters
    ----------
    my_rim_nm : ndarray
        The rim's torque about the wheel axis [N m] (negative while braking).
    p_wbc_bar : ndarray
        The wheel-brake pressure [bar], low-passed like ``my_rim_nm``.
    omega_dot_rps2 : ndarray
        The wheel's dω/dt [rad/s²], low-passed alike.
    sel : ndarray of bool
        The samples to fit (the ABS phase).
    inboard_inertia_kgm2 : float
        Inertia inboard of the sensor, ``J_W − J_o`` [kg m²].
    engine_torque_nm : ndarray, optional
        The engine's share while the clutch is coupled, ``J_e/4 (dω_fl/dt + dω_fr/dt)``
        [N m] (zero where uncoupled).
    rolling_torque_nm : ndarray or float
        ``f_R F_z r`` [N m].
    block_samples : int
        Samples per jackknife block.

    Returns
    -------
    tuple
        ``(factor [N m/bar], standard uncertainty [N m/bar], blocks)``.
    """
    torque = (-np.asarray(my_rim_nm, dtype=np.float64)
              - inboard_inertia_kgm2 * np.asarray(omega_dot_rps2, dtype=np.float64)
              - np.asarray(rolling_torque_nm, dtype=np.float64))
    if engine_torque_nm is not None:
        torque = torque - np.asarray(engine_torque_nm, dtype=np.float64)
    s = np.asarray(sel, dtype=bool)
    return slope_with_jackknife(np.asarray(p_wbc_bar, dtype=np.float64)[s], torque[s],
                                block_samples)


def rear_factor_from_balance(target_n: np.ndarray, front_forces_n: np.ndarray,
                             rear_rest_n: np.ndarray, rear_pressure_sum_bar: np.ndarray, *,
                             r_eff_m: float, block_samples: int
                             ) -> tuple[float, float, int]:
    """The rear brake factor that closes the braking-force balance in a window.

    ``target_n`` is ``m a − F_drag − m g sin α`` [N], ``front_forces_n`` the two front braking
    forces' sum [N], ``rear_rest_n`` the rear forces' parts that are not the brake torque,
    ``Σ (J dω/dt / r + f_R F_z)`` [N], ``rear_pressure_sum_bar`` the two rear pressures' sum
    [bar], all over the window: the factor ``r (mean T − mean F_front − mean F_rest) / mean Σp``
    [N m/bar], its block-jackknife standard uncertainty [N m/bar] (the window cut into blocks,
    one left out at a time) and the number of blocks.
    """
    need = (np.asarray(target_n, dtype=np.float64)
            - np.asarray(front_forces_n, dtype=np.float64)
            - np.asarray(rear_rest_n, dtype=np.float64)) * r_eff_m
    p = np.asarray(rear_pressure_sum_bar, dtype=np.float64)
    ok = np.isfinite(need) & np.isfinite(p)
    need, p = need[ok], p[ok]
    if need.size < 10 or float(p.sum()) <= 0:
        return math.nan, math.nan, 0
    value = float(need.sum() / p.sum())
    k = need.size // block_samples
    if k < MIN_BLOCKS:
        return value, math.nan, k
    m = k * block_samples
    nb = need[:m].reshape(k, block_samples).sum(1)
    pb = p[:m].reshape(k, block_samples).sum(1)
    loo = (nb.sum() - nb) / (pb.sum() - pb)
    u = math.sqrt((k - 1) / k * float(np.sum((loo - loo.mean()) ** 2)))
    return value, u, k
