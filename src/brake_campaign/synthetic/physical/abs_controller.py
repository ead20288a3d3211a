"""The ABS: the control cycle of the seed (section 2.3.1, Figure 2.11) for every wheel.

Each wheel has its own controller, run at the ECU's cycle time on the wheel-speed sensor
(``v_W = ω r_eff``) and on the ABS's own vehicle-speed estimate. The phases::

    FOLLOW    before the first cycle: inlet open, the wheel pressure follows p_BMC
    HOLD_A    v̇_W fell below −a (the μ–slip maximum is passed): hold
    RELEASE   slip against the reference speed above λ1: release at −1,000 bar/s
    HOLD_B    v̇_W back above −a: hold while the wheel spins up
    INCREASE  v̇_W above +A: increase at +250 bar/s
    HOLD_C    v̇_W back below +A: hold
    STEP      v̇_W back below +a: stepped increase (pulses of +250 bar/s and holds) until
              v̇_W falls below −a again; then the cycle starts again with HOLD_A
    OFF       the reference speed fell below the switch-off speed: inlet open, no control

From HOLD_B the controller releases again if the wheel decelerates below −a once more (the
pressure was not yet low enough), and goes to STEP if the wheel passed +a but never +A, or if
it has held for ``hold_timeout_s`` without the wheel reaching +a (then it releases again if
the slip is still above λ1, and steps the pressure up if not).
From HOLD_A it goes to HOLD_C if the wheel recovers past +a without needing a release, and
back to increasing (FOLLOW before the first release, STEP after) if v̇_W comes back above −a
while the slip stays below λ1: the deceleration came from the fast pedal ramp or a bump in the
wheel load, not from the μ–slip maximum.

Valve bits per the campaign-folder spec: (iv 0, ov 0) increase, (1, 0) hold, (1, 1) release.

The reference speed ``v_ref`` (the seed's v_reference) is the ABS's vehicle-speed estimate from
the wheel speeds (:func:`reference_speed`): the fastest wheel's speed while it lies above a
ramp, the ramp while all wheels slip at once. The ramp's slope is learnt from the estimate's
own fall between the moments when a wheel pinned it (a wheel spinning up after a release runs
at almost the car's speed), so it fits dry and wet asphalt alike. The slip the controller
compares with λ1 is ``(v_ref − v_W) / v_ref``.

The pressure gradients are Table 3.1's; the thresholds, cycle time, pulse pattern and
the estimator's limits are ours (the seed gives the logic, not the numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

FOLLOW = 0
HOLD_A = 1
RELEASE = 2
HOLD_B = 3
INCREASE = 4
HOLD_C = 5
STEP = 6
OFF = 7

#: Phase code -> name, for plots and messages.
PHASE_NAMES: dict[int, str] = {
    FOLLOW: "follow", HOLD_A: "hold_a", RELEASE: "release", HOLD_B: "hold_b",
    INCREASE: "increase", HOLD_C: "hold_c", STEP: "step", OFF: "off",
}


@dataclass(frozen=True)
class AbsParams:
    """Settings of the ABS controller and its hydraulics."""

    #: Pressure gradient of an ABS increase [bar/s] (Table 3.1).
    increase_gradient_barps: float = 250.0
    #: Pressure gradient of an ABS release [bar/s] (Table 3.1).
    release_gradient_barps: float = -1000.0
    #: ECU cycle time [s] (ours).
    cycle_s: float = 0.002
    #: Deceleration threshold a of the wheel's circumferential acceleration [m/s²] (ours).
    decel_threshold_mps2: float = 13.0
    #: Acceleration threshold +a [m/s²] (ours).
    accel_threshold_mps2: float = 8.0
    #: Acceleration threshold +A [m/s²] (ours).
    accel_threshold_high_mps2: float = 40.0
    #: Slip threshold λ1 against the reference speed [-] (ours).
    slip_threshold: float = 0.18
    #: Longest hold after a release while the wheel does not pass +a [s] (ours).
    hold_timeout_s: float = 0.03
    #: Stepped increase: time of one pressure pulse [s] (ours).
    step_on_s: float = 0.004
    #: Stepped increase: hold between pulses [s] (ours).
    step_off_s: float = 0.002
    #: Time constant of the wheel-acceleration filter [s] (ours).
    wheel_accel_filter_s: float = 0.004
    #: Steepest ramp of the reference speed, and its start value [m/s²] (ours: above 1 g).
    reference_max_decel_mps2: float = 13.0
    #: Shallowest ramp of the reference speed [m/s²] (ours).
    reference_min_decel_mps2: float = 2.0
    #: Margin of the ramp over the learnt deceleration [m/s²] (ours).
    reference_margin_mps2: float = 0.5
    #: Shortest time between two pins that updates the ramp [s] (ours).
    reference_pin_interval_s: float = 0.05
    #: Weight of a new deceleration measurement in the ramp [-] (ours).
    reference_gain: float = 0.5
    #: Time without any wheel at the estimate after which the ramp steepens [s] (ours).
    reference_stale_s: float = 0.15
    #: Rate at which a stale ramp steepens [m/s³] (ours).
    reference_stale_rate_mps3: float = 40.0
    #: Reference speed below which the ABS stops controlling [m/s] (ours, about 9 km/h).
    switch_off_speed_mps: float = 2.5
    #: Time constant with which a wheel pressure follows p_BMC through the open inlet [s]
    #: (ours).
    hydraulic_time_constant_s: float = 0.012


@njit(cache=True)
def valve_bits(phase: int, step_tick: int, n_on: int, n_off: int) -> tuple[int, int]:
    """Inlet and outlet valve bits ``(iv, ov)`` of a phase (1 = energised)."""
    if phase == HOLD_A or phase == HOLD_B or phase == HOLD_C:
        return 1, 0
    if phase == RELEASE:
        return 1, 1
    if phase == STEP:
        return (0, 0) if (step_tick % (n_on + n_off)) < n_on else (1, 0)
    return 0, 0


@njit(cache=True)
def next_phase(phase: int, accel_mps2: float, slip_ref: float, passed_plus_a: bool,
               cycled: bool, phase_time_s: float, a_dec: float, a_acc: float, a_high: float,
               lam1: float, hold_timeout_s: float) -> int:
    """One ECU step of the control cycle for one wheel.

    Parameters
    ----------
    phase : int
        Current phase code.
    accel_mps2 : float
        Filtered circumferential wheel acceleration v̇_W [m/s²].
    slip_ref : float
        Slip against the reference speed [-].
    passed_plus_a : bool
        In HOLD_B: the wheel has exceeded +a since the release ended.
    cycled : bool
        The controller has released pressure at this wheel before.
    phase_time_s : float
        Time spent in the current phase [s].
    a_dec, a_acc, a_high : float
        Thresholds a, +a, +A (all positive) [m/s²].
    lam1 : float
        Slip threshold λ1 [-].
    hold_timeout_s : float
        Longest hold after a release without the wheel passing +a [s].

    Returns
    -------
    int
        The new phase code.
    """
    if phase == FOLLOW:
        if accel_mps2 < -a_dec:
            return HOLD_A
    elif phase == HOLD_A:
        if slip_ref > lam1:
            return RELEASE
        if accel_mps2 > a_acc:
            return HOLD_C
        if accel_mps2 > -a_dec:
            return STEP if cycled else FOLLOW
    elif phase == RELEASE:
        if accel_mps2 > -a_dec:
            return HOLD_B
    elif phase == HOLD_B:
        if accel_mps2 < -a_dec:
            return RELEASE
        if accel_mps2 > a_high:
            return INCREASE
        if passed_plus_a and accel_mps2 < a_acc:
            return STEP
        if not passed_plus_a and phase_time_s > hold_timeout_s:
            return RELEASE if slip_ref > lam1 else STEP
    elif phase == INCREASE:
        if accel_mps2 < a_high:
            return HOLD_C
    elif phase == HOLD_C:
        if accel_mps2 < a_acc:
            return STEP
    elif phase == STEP:
        if accel_mps2 < -a_dec:
            return HOLD_A
    return phase


@njit(cache=True)
def pressure_rate_barps(phase: int, iv: int, ov: int, p_bar: float, p_bmc_bar: float,
                        grad_inc: float, grad_rel: float, tau_hyd_s: float) -> float:
    """Rate of change of one wheel-brake-cylinder pressure [bar/s].

    Outside control (FOLLOW, OFF) the pressure follows p_BMC through the hydraulic lag; under
    control an open inlet raises it at the ABS increase gradient up to p_BMC, a hold keeps it,
    an open outlet lowers it at the release gradient down to zero.
    """
    if iv == 1 and ov == 1:
        return grad_rel if p_bar > 0.0 else 0.0
    if iv == 1:
        return 0.0
    if phase == FOLLOW or phase == OFF:
        return (p_bmc_bar - p_bar) / tau_hyd_s
    if p_bar < p_bmc_bar:
        return grad_inc
    return (p_bmc_bar - p_bar) / tau_hyd_s


@njit(cache=True)
def reference_speed(vref: float, vmax: float, t: float, braking: bool, a_ramp: float,
                    t_pin: float, v_pin: float, cycle_s: float, a_min: float, a_max: float,
                    margin: float, pin_interval_s: float, gain: float, stale_s: float,
                    stale_rate_mps3: float) -> tuple[float, float, float, float]:
    """One ECU step of the reference-speed estimate.

    While the brake is off the ramp rests at its steepest. While braking, each pin (the
    fastest wheel at or above the ramp) at least ``pin_interval_s`` after the last one moves
    the ramp towards the fall of the estimate between the two pins; when no wheel has pinned
    the estimate for ``stale_s``, the ramp steepens at ``stale_rate_mps3`` (the estimate is
    running above the car).

    Parameters
    ----------
    vref : float
        Estimate of the previous step [m/s].
    vmax : float
        Fastest wheel speed now [m/s].
    t : float
        Time [s].
    braking : bool
        The brake is applied (brake-light switch).
    a_ramp : float
        Learnt deceleration of the car [m/s²].
    t_pin, v_pin : float
        Time [s] and speed [m/s] of the last pin.
    cycle_s : float
        ECU cycle time [s].
    a_min, a_max, margin : float
        Bounds of the learnt deceleration and the ramp's margin over it [m/s²].
    pin_interval_s : float
        Shortest time between two ramp updates [s].
    gain : float
        Weight of a new measurement [-].
    stale_s : float
        Time without a pin after which the ramp steepens [s].
    stale_rate_mps3 : float
        Rate at which a stale ramp steepens [m/s³].

    Returns
    -------
    tuple of float
        ``(vref, a_ramp, t_pin, v_pin)`` after this step.
    """
    if not braking:
        return vmax, a_max, t, vmax
    ramp = vref - (a_ramp + margin) * cycle_s
    if vmax < ramp:
        if t - t_pin > stale_s:
            a_ramp = min(a_ramp + stale_rate_mps3 * cycle_s, a_max)
        return ramp, a_ramp, t_pin, v_pin
    if t - t_pin >= pin_interval_s:
        a_meas = (v_pin - vmax) / (t - t_pin)
        a_ramp += gain * (a_meas - a_ramp)
        a_ramp = min(max(a_ramp, a_min), a_max)
        t_pin = t
        v_pin = vmax
    return vmax, a_ramp, t_pin, v_pin
