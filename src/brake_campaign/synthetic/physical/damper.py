"""CDC dampers: characteristic lines, the damper valve, and the three damper strategies.

Characteristic (at the damper, damper velocity ``v_D`` positive in compression, force positive
when it resists compression)::

    F_D(v_D) = c v_D                                      for |v_D| <= v_knee
    F_D(v_D) = sign(v_D) (c v_knee + r_deg c (|v_D| − v_knee))  beyond (degressive)

with ``c = c_C`` in compression and ``c = c_R = s_RC · c_C`` in rebound (seed eq. 3.1:
``s_RC ≈ 2``). ``I_D = 0 A`` gives the hard line, ``I_D = 1.6 A`` the soft one (seed 3.1);
currents in between interpolate the force linearly. The valve follows its current set point
with a first-order lag. At the wheel the force acts with the transmission ratio ``i_D``
(``F_wheel = i_D F_D(i_D ṡ)``; Table 3.1: ``i_D,f = 1``, ``i_D,r = 0.68``).

Strategies (``damper_mode`` as the DBC codes it):

* ``hard`` (0): I = 0 A throughout: series behaviour under ABS.
* ``soft`` (1): I = 1.6 A throughout.
* ``wlc`` (2): the wheel-load controller, per wheel, see :func:`wlc_current_a`.

Damping coefficients, knee, degression and the valve lag are ours (the seed's Figures 4.3 and 4.4
with the measured lines are not in the excerpt): with a spread s_hs = 3, usual for CDC dampers of
this class, they give damping ratios of about 0.35–0.45 hard and 0.11–0.15 soft for both the body
modes and the wheel hop (:func:`~brake_campaign.synthetic.physical.vehicle.modal_analysis`).
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from brake_campaign.errors import ConfigError, describe

#: Strategy name -> damper_mode code (the DBC's DamperMode values).
STRATEGY_CODES: dict[str, int] = {"hard": 0, "soft": 1, "wlc": 2}


@dataclass(frozen=True)
class DamperParams:
    """CDC damper characteristics (at the damper) and the wheel-load controller's settings."""

    #: Damper current of the hard line [A] (seed 3.1).
    current_hard_a: float = 0.0
    #: Damper current of the soft line [A] (seed 3.1).
    current_soft_a: float = 1.6
    #: Rebound/compression ratio s_RC [-] (seed eq. 3.1: about two).
    rebound_compression_ratio: float = 2.0
    #: Hard/soft spread s_hs [-] (ours).
    hard_soft_spread: float = 3.0
    #: Linearised compression coefficient, hard, front damper [N s/m] (ours).
    c_compression_hard_front_nspm: float = 1700.0
    #: Linearised compression coefficient, hard, rear damper [N s/m] (ours; 1,500 N s/m at the
    #: wheel through i_D,r² = 0.46).
    c_compression_hard_rear_nspm: float = 3250.0
    #: Knee velocity where the characteristic turns degressive [m/s] (ours).
    knee_velocity_mps: float = 0.15
    #: Slope beyond the knee relative to the slope below [-] (ours).
    degressive_ratio: float = 0.5
    #: Time constant of the CDC valve's response to its current [s] (ours).
    valve_time_constant_s: float = 0.010
    #: Cut-off of the ECU's filters on damper velocity and wheel load [Hz] (seed 3.2.2: 40 Hz).
    signal_cutoff_hz: float = 40.0
    #: wlc: how long a pressure build of the ABS counts as ongoing after its last
    #: increase-valve state [s] (bridges the pulses of the stepped increase; ours).
    wlc_build_hold_s: float = 0.015
    #: wlc: horizon of the wheel-load prediction [s] (ours).
    wlc_prediction_horizon_s: float = 0.010


def strategy_code(strategy: str) -> int:
    """The ``damper_mode`` code of a strategy name.

    Raises
    ------
    ConfigError
        For an unknown strategy.
    """
    try:
        return STRATEGY_CODES[strategy]
    except KeyError:
        raise ConfigError(describe("unknown damper strategy",
                                   expected=" | ".join(STRATEGY_CODES),
                                   found=repr(strategy))) from None


@njit(cache=True)
def line_force_n(v_d_mps: float, c_compression: float, s_rc: float, v_knee: float,
                 r_deg: float) -> float:
    """Force of one characteristic line at damper velocity ``v_d_mps`` [N].

    Parameters
    ----------
    v_d_mps : float
        Damper velocity, positive in compression [m/s].
    c_compression : float
        Linearised compression coefficient [N s/m].
    s_rc : float
        Rebound/compression ratio [-].
    v_knee : float
        Knee velocity [m/s].
    r_deg : float
        Slope beyond the knee relative to below [-].
    """
    c = c_compression if v_d_mps >= 0.0 else c_compression * s_rc
    a = abs(v_d_mps)
    f = c * a if a <= v_knee else c * v_knee + r_deg * c * (a - v_knee)
    return f if v_d_mps >= 0.0 else -f


@njit(cache=True)
def damper_force_n(v_d_mps: float, current_a: float, c_compression_hard: float, s_rc: float,
                   s_hs: float, v_knee: float, r_deg: float, i_soft_a: float) -> float:
    """CDC damper force at a current between hard (0 A) and soft (``i_soft_a``) [N].

    Parameters
    ----------
    v_d_mps : float
        Damper velocity, positive in compression [m/s].
    current_a : float
        Effective valve current [A], clipped to [0, i_soft_a].
    c_compression_hard : float
        Hard compression coefficient [N s/m].
    s_rc, s_hs : float
        Rebound/compression ratio and hard/soft spread [-].
    v_knee : float
        Knee velocity [m/s].
    r_deg : float
        Degressive slope ratio [-].
    i_soft_a : float
        Current of the soft line [A].
    """
    w = current_a / i_soft_a
    if w < 0.0:
        w = 0.0
    elif w > 1.0:
        w = 1.0
    f_hard = line_force_n(v_d_mps, c_compression_hard, s_rc, v_knee, r_deg)
    return f_hard * (1.0 - w + w / s_hs)


@njit(cache=True)
def wlc_current_a(build: bool, predicted_dyn_load_n: float, v_damper_mps: float,
                  i_hard_a: float, i_soft_a: float) -> float:
    """Current set point of the wheel-load controller for one wheel [A].

    The law, per wheel, evaluated at the Autobox rate:

    * **The ABS builds pressure and the wheel load would fall** — ``build`` and the predicted
      dynamic wheel load ``ΔF̂_z + T_p dΔF̂_z/dt`` is below zero, where
      ``ΔF̂_z = m_u a_z,wheel + m_b a_z,body`` comes from the wheel and body accelerometers of
      the corner (``m_b`` the corner's share of the body mass): make the damper press the wheel
      onto the road. In compression (``v_D > 0``) the damper force pushes the wheel down, so the
      damper goes hard; in rebound it pulls the wheel up, so the damper goes soft.
    * **Otherwise** hard (0 A), the series setting under ABS (seed 3.2), which damps the wheel
      hop most.

    The mean wheel load cannot be raised (seed 2.3.2); the law moves load towards the moments
    when the ABS raises the braking torque.

    Parameters
    ----------
    build : bool
        The ABS is building pressure at this wheel (valve bits (0, 0) lately, no release).
    predicted_dyn_load_n : float
        Predicted dynamic wheel load from the accelerometers [N].
    v_damper_mps : float
        Filtered damper velocity, positive in compression [m/s].
    i_hard_a, i_soft_a : float
        Currents of the hard and soft lines [A].
    """
    if build and predicted_dyn_load_n < 0.0:
        return i_hard_a if v_damper_mps > 0.0 else i_soft_a
    return i_hard_a
