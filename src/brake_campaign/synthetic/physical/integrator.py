"""The compiled inner loop of the braking simulation (numba), with its index tables.

:mod:`brake_campaign.synthetic.physical.physics` packs the parameters into two arrays (scalars
``p``, per-wheel ``w``) indexed by the constants below, calls :func:`integrate`, and unpacks the
output array ``out`` (one row per signal, one column per output sample).

Coordinates (all relative to static equilibrium, SI): ``x`` track position of the rear bumper,
``v`` its speed; body heave ``zb`` (up) and pitch ``th`` (nose down) about the body CG; wheel
heights ``zu[i]`` (up); wheel speeds ``om[i]``; tire deflection states ``u[i]`` (transient slip
``κ' = u/σ``). The mass matrix is diagonal; the braking forces couple into the vertical
dynamics through their virtual work at the contact points::

    X_i = x − h θ + κ_i s_i        (contact point along the track, linearised)

so that a braking force F_x,i gives the generalised forces ``−F_x`` on x, ``+h F_x`` on the
pitch (load transfer) and ``−κ_i F_x`` on the suspension travel ``s_i`` (support angle,
``κ = tan ε_f`` front, ``−tan ε_r`` rear). The contact-point speed ``Ẋ_i`` is what the tire
slips against, so the energy balance closes. The road profile enters the tire deflection and,
for the same reason, pushes back on x with ``−F_z dz_r/dx``.

The tire's longitudinal state ``u[i]`` is, by ``p[P_TRANSIENT]``, either the transient slip's
deflection (``κ' = u/σ``, with the effective load ``fz_eff``: the former model) or the carcass
deflection of the first-order force dynamics (:mod:`brake_campaign.synthetic.physical.tire`).
An anti-roll element couples the two wheels of an axle: ``W_ARB`` [N/m at the wheel] times the
difference of their suspension travels pushes the more compressed wheel down and its body
corner up (the body has no roll coordinate: its roll is held). While the clutch is coupled
(before ``P_T_CLUTCH``), the engine's inertia reflected to the differential, ``P_JENG``, acts on
the mean speed of the two front (driven) wheels: their equations of motion share it.

The integrator is semi-implicit (symplectic) Euler on a fixed substep, the output decimated.
Wheels are Coulomb-braked: a wheel at rest stays at rest while brake and rolling torque can hold
it. The run ends at standstill: once the car's speed would cross zero after the brake onset it
is latched at rest, the wheels stop, and the tires hold the car.
"""

from __future__ import annotations

import hashlib
import inspect

import numpy as np
from numba import njit

from brake_campaign.synthetic.physical import abs_controller
from brake_campaign.synthetic.physical.abs_controller import (
    FOLLOW,
    INCREASE,
    OFF,
    RELEASE,
    STEP,
    next_phase,
    pressure_rate_barps,
    reference_speed,
    valve_bits,
)
from brake_campaign.synthetic.physical.damper import damper_force_n, line_force_n, wlc_current_a
from brake_campaign.synthetic.physical.magic_formula import (
    N_COEFFS,
    mf_braking_force,
    mf_slip_stiffness,
)
from brake_campaign.synthetic.physical.tire import (
    carcass_rate,
    load_degression_factor,
    mu_burckhardt,
)

#: The compiled functions of other modules that the kernel calls.
_KERNEL_CALLEES = (next_phase, pressure_rate_barps, reference_speed, valve_bits, damper_force_n,
                   line_force_n, wlc_current_a, load_degression_factor, mu_burckhardt,
                   mf_braking_force, mf_slip_stiffness, carcass_rate)

#: Digest of those callees' source and of the ABS phase codes. numba caches a compiled function
#: keyed on the content of its own file only: a change in a callee alone would leave a stale
#: kernel in the cache. The tests check that this digest matches
#: :func:`kernel_dependency_digest`, so any change to a callee forces an edit of this line, and
#: the edit recompiles the kernel.
KERNEL_DEPENDENCY_DIGEST = "dfdd987c28fe9049"


def kernel_dependency_digest() -> str:
    """Digest of the source of the kernel's callees and of the ABS phase codes."""
    h = hashlib.sha256()
    for f in _KERNEL_CALLEES:
        h.update(inspect.getsource(f.py_func).encode())
    h.update(repr(sorted(abs_controller.PHASE_NAMES.items())).encode())
    return h.hexdigest()[:16]

# ---- scalar parameters: p[...] -------------------------------------------------------------
(P_DT, P_NSUB, P_M, P_MS, P_J, P_H, P_AF, P_AR, P_GN, P_GS, P_AERO, P_WIND, P_T_TRIG,
 P_T_ONSET, P_P_GRAD, P_P_TARGET, P_V0, P_REFF, P_FZ0, P_KDEG, P_GMIN, P_GMAX, P_SIGMA,
 P_VMIN_RELAX, P_DXC, P_KT, P_CT, P_FR, P_C1, P_C2, P_C3, P_MUSCALE, P_SRC, P_SHS, P_VKNEE,
 P_RDEG, P_ISOFT, P_IHARD, P_TAU_VALVE, P_TAU_FILT, P_WLC_HOLD, P_WLC_TP, P_STRATEGY,
 P_GINC, P_GREL, P_N_ABS, P_ADEC, P_AACC, P_AHIGH, P_LAM1, P_N_ON, P_N_OFF, P_TAU_AW,
 P_VREF_DEC, P_VOFF, P_TAU_HYD, P_PAD_TREF, P_PAD_K, P_FADE_T, P_FADE_K, P_COOL0, P_COOL_V,
 P_TAMB, P_TDISC0, P_SHARE, P_ROAD_X0, P_ROAD_DX, P_POST, P_N_ECU, P_SLIP_GUARD,
 P_VREF_MIN, P_VREF_MARGIN, P_VREF_PIN, P_VREF_GAIN, P_VREF_STALE, P_VREF_STALE_RATE,
 P_HOLD_MAX, P_CURVE, P_TRANSIENT, P_CX, P_ROADMU, P_JENG, P_T_CLUTCH, P_MF0) = range(84)
#: the Magic Formula's coefficients occupy p[P_MF0 : P_MF0 + magic_formula.N_COEFFS]
N_P = P_MF0 + N_COEFFS

# ---- per-wheel parameters: w[row, wheel] ---------------------------------------------------
(W_OFFSET, W_SIDE, W_MU, W_KW, W_ID, W_CHARD, W_KAPPA, W_ARM, W_JW, W_KBRAKE, W_FS0, W_FZS,
 W_MBC, W_DISC_C, W_ARB, W_PARTNER, N_W) = range(17)

# ---- output rows: out[...] -----------------------------------------------------------------
S_X, S_V, S_AX, S_PBMC, S_TDISC, S_MODE, S_VREF = range(7)
_B = 7
(S_PW, S_IV, S_OV, S_S, S_AZW, S_AZB, S_VW, S_SLIP, S_FZ, S_FX, S_MU, S_I, S_VD,
 S_PHASE) = range(_B, _B + 4 * 14, 4)
#: body heave ``zb`` [m] (up) and pitch ``th`` [rad] (nose down) about the body CG
S_ZB, S_TH = _B + 4 * 14, _B + 4 * 14 + 1
#: the brake factor each wheel has, pads and disc temperature with it [N m/bar]
S_KB = _B + 4 * 14 + 2
N_SIG = S_KB + 4

# ---- scalar results: res[...] --------------------------------------------------------------
(R_N_OUT, R_T_TRIG, R_X_TRIG, R_T_STAND, R_X_STAND, R_KE_TRIG, R_EV_TRIG, R_KE_STAND,
 R_EV_STAND, R_W_BRAKE, R_W_SLIP, R_W_AERO, R_W_ROLL, R_W_SLOPE, R_W_SUSP, R_W_LATCH,
 R_VINT, R_STOPPED, R_W_CLUTCH, R_T_CLUTCH) = range(20)
#: per wheel: the integral of the brake torque and of the pressure over the braking, whose
#: ratio is the wheel's mean brake factor [N m/bar]: res[R_KB_TORQUE + i], res[R_KB_PRESSURE + i]
R_KB_TORQUE = 20
R_KB_PRESSURE = 24
N_R = 28


@njit(cache=True)
def _lookup(arr: np.ndarray, x0: float, dx: float, x: float) -> tuple[float, float]:
    """Linear interpolation of a track array and its slope at ``x``."""
    f = (x - x0) / dx
    i = int(np.floor(f))
    n = arr.size
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    r = f - i
    slope = (arr[i + 1] - arr[i]) / dx
    return arr[i] + r * (arr[i + 1] - arr[i]), slope


@njit(cache=True)
def _pad_factor(t_degc: float, p: np.ndarray) -> float:
    """Pad friction relative to its value at the reference temperature [-]."""
    f = 1.0 + p[P_PAD_K] * (t_degc - p[P_PAD_TREF])
    if t_degc > p[P_FADE_T]:
        f -= p[P_FADE_K] * (t_degc - p[P_FADE_T])
    return min(max(f, 0.3), 1.3)


@njit(cache=True)
def _vertical_energy(p: np.ndarray, w: np.ndarray, zb: float, vzb: float, th: float,
                     vth: float, zu: np.ndarray, vzu: np.ndarray, delta: np.ndarray) -> float:
    """Kinetic and potential energy of the vertical dynamics [J] (gravity, springs, tires)."""
    e = 0.5 * p[P_MS] * vzb * vzb + 0.5 * p[P_J] * vth * vth + p[P_MS] * p[P_GN] * zb
    for i in range(4):
        s = zu[i] - (zb + w[W_ARM, i] * th)
        k = w[W_KW, i]
        spring = w[W_FS0, i] / k + s
        e += 0.5 * w[W_MU, i] * vzu[i] * vzu[i] + w[W_MU, i] * p[P_GN] * zu[i]
        e += 0.5 * k * spring * spring
        if delta[i] > 0.0:
            e += 0.5 * p[P_KT] * delta[i] * delta[i]
    for i in (0, 2):                     # the anti-roll elements, one per axle
        ds = (zu[i] - (zb + w[W_ARM, i] * th)) - (zu[i + 1] - (zb + w[W_ARM, i + 1] * th))
        e += 0.5 * w[W_ARB, i] * ds * ds
    return e


@njit(cache=True)
def _steady(p: np.ndarray, slip: float, fz: float, lam: float) -> tuple[float, float]:
    """The curve's steady braking force [N] and its secant F/λ [N] at a slip and a load."""
    if fz <= 0.0:
        return 0.0, 0.0
    if int(p[P_CURVE]) == 0:
        g = load_degression_factor(fz, p[P_FZ0], p[P_KDEG], p[P_GMIN], p[P_GMAX])
        f = fz * g * lam * mu_burckhardt(slip, p[P_C1], p[P_C2], p[P_C3])
        zero = fz * g * lam * (p[P_C1] * p[P_C2] - p[P_C3])
    else:
        c = p[P_MF0:P_MF0 + N_COEFFS]
        f = mf_braking_force(slip, fz, lam, c)
        zero = mf_slip_stiffness(fz, c)
    if abs(slip) > 1e-6:
        return f, f / slip
    return f, zero


@njit(cache=True)
def integrate(p: np.ndarray, w: np.ndarray, road_z: np.ndarray, road_mu: np.ndarray,
              n_out_max: int, out: np.ndarray, res: np.ndarray) -> None:
    """Simulate one run; fill ``out[:, :n]`` and ``res`` (``res[R_N_OUT] = n``)."""
    dt = p[P_DT]
    nsub = int(p[P_NSUB])
    n_abs = int(p[P_N_ABS])
    n_ecu = int(p[P_N_ECU])
    n_on = int(p[P_N_ON])
    n_off = int(p[P_N_OFF])
    t_abs = n_abs * dt
    t_ecu = n_ecu * dt
    strategy = int(p[P_STRATEGY])
    r = p[P_REFF]
    sigma = p[P_SIGMA]
    carcass = int(p[P_TRANSIENT]) == 1
    curve = int(p[P_CURVE])
    cx = p[P_CX]
    j_eng = p[P_JENG]
    coupled = j_eng > 0.0 and p[P_T_CLUTCH] > 0.0
    res[R_T_CLUTCH] = -1.0
    x0r = p[P_ROAD_X0]
    dxr = p[P_ROAD_DX]

    # ---- state
    x = 0.0
    v = p[P_V0]
    zb = 0.0
    vzb = 0.0
    th = 0.0
    vth = 0.0
    zu = np.zeros(4)
    vzu = np.zeros(4)
    om = np.full(4, v / r)
    u = np.zeros(4)
    fz_eff = w[W_FZS].copy()
    pw = np.zeros(4)
    t_disc = np.full(4, p[P_TDISC0])
    i_eff = np.zeros(4)
    i_set = np.zeros(4)
    if strategy == 1:
        i_eff[:] = p[P_ISOFT]
        i_set[:] = p[P_ISOFT]
    phase = np.full(4, FOLLOW)
    iv = np.zeros(4, dtype=np.int64)
    ov = np.zeros(4, dtype=np.int64)
    passed = np.zeros(4, dtype=np.bool_)
    cycled = np.zeros(4, dtype=np.bool_)
    t_phase = np.zeros(4)
    step_tick = np.zeros(4, dtype=np.int64)
    aw = np.zeros(4)
    vw_prev = om * r
    vref = v
    a_ramp = p[P_VREF_DEC]
    t_pin = 0.0
    v_pin = v
    last_build = np.full(4, -1.0e9)
    vd_f = np.zeros(4)
    fdyn_f = np.zeros(4)
    fdot_f = np.zeros(4)

    # start on the road: wheels on the profile, body on the axle means
    zr0 = np.zeros(4)
    for i in range(4):
        side = int(w[W_SIDE, i])
        zr0[i], sl = _lookup(road_z[side], x0r, dxr, x + w[W_OFFSET, i])
        zu[i] = zr0[i]
        vzu[i] = sl * v
    zf = 0.5 * (zr0[0] + zr0[1])
    zr = 0.5 * (zr0[2] + zr0[3])
    a_f = p[P_AF]
    a_r = p[P_AR]
    th = (zf - zr) / (a_f + a_r)
    zb = zf + a_f * th

    # ---- work arrays
    s = np.zeros(4)
    sd = np.zeros(4)
    fz = np.zeros(4)
    fx = np.zeros(4)
    fsusp = np.zeros(4)
    fdamp = np.zeros(4)
    delta = np.zeros(4)
    ddelta = np.zeros(4)
    slope = np.zeros(4)
    vcont = np.zeros(4)
    dudt = np.zeros(4)
    azu = np.zeros(4)
    mu_loc = np.zeros(4)
    m_pair = np.zeros(2)
    o_pair = np.zeros(2)

    dynamic = False
    stopped = False
    t_stand = -1.0
    x_stand = 0.0
    n_end = n_out_max
    k_out = 0
    step = 0
    dec_aw = t_abs / (p[P_TAU_AW] + t_abs)
    dec_f = t_ecu / (p[P_TAU_FILT] + t_ecu)
    w_brake = 0.0
    w_slip = 0.0
    w_aero = 0.0
    w_roll = 0.0
    w_slope = 0.0
    w_susp = 0.0
    w_latch = 0.0
    w_clutch = 0.0
    vint = 0.0
    kb_torque = np.zeros(4)
    kb_pressure = np.zeros(4)

    while k_out < n_end:
        t = step * dt
        if coupled and t >= p[P_T_CLUTCH]:
            coupled = False              # the engine leaves with its energy
            res[R_T_CLUTCH] = t
            if dynamic:
                oc = 0.5 * (om[0] + om[1])
                w_clutch += 0.5 * j_eng * oc * oc
        if not dynamic and t >= p[P_T_TRIG]:
            dynamic = True
            res[R_T_TRIG] = t
            res[R_X_TRIG] = x
            ke = 0.5 * p[P_M] * v * v
            for i in range(4):
                ke += 0.5 * w[W_JW, i] * om[i] * om[i]
            if coupled:
                oc = 0.5 * (om[0] + om[1])
                ke += 0.5 * j_eng * oc * oc
            res[R_KE_TRIG] = ke
            for i in range(4):
                zri, _ = _lookup(road_z[int(w[W_SIDE, i])], x0r, dxr, x + w[W_OFFSET, i])
                delta[i] = w[W_FZS, i] / p[P_KT] + zri - zu[i]
            res[R_EV_TRIG] = _vertical_energy(p, w, zb, vzb, th, vth, zu, vzu, delta)

        p_bmc = 0.0
        if t > p[P_T_ONSET]:
            p_bmc = min(p[P_P_TARGET], p[P_P_GRAD] * (t - p[P_T_ONSET]))

        # ---- vertical forces
        f_prof = 0.0
        for i in range(4):
            arm = w[W_ARM, i]
            s[i] = zu[i] - (zb + arm * th)
            sd[i] = vzu[i] - (vzb + arm * vth)
            side = int(w[W_SIDE, i])
            xi = x + w[W_OFFSET, i]
            zri, slope[i] = _lookup(road_z[side], x0r, dxr, xi)
            mu_loc[i], _ = _lookup(road_mu[side], x0r, dxr, xi)
            delta[i] = w[W_FZS, i] / p[P_KT] + zri - zu[i]
            ddelta[i] = slope[i] * v - vzu[i]
            f = p[P_KT] * delta[i] + p[P_CT] * ddelta[i] if delta[i] > 0.0 else 0.0
            fz[i] = f if f > 0.0 else 0.0
            i_d = w[W_ID, i]
            fdamp[i] = i_d * damper_force_n(i_d * sd[i], i_eff[i], w[W_CHARD, i], p[P_SRC],
                                            p[P_SHS], p[P_VKNEE], p[P_RDEG], p[P_ISOFT])
            fsusp[i] = w[W_FS0, i] + w[W_KW, i] * s[i] + fdamp[i]
            f_prof += fz[i] * slope[i]
        for i in range(4):      # anti-roll: the more compressed wheel of the axle pushed down
            fsusp[i] += w[W_ARB, i] * (s[i] - s[int(w[W_PARTNER, i])])

        # ---- longitudinal tire forces
        for i in range(4):
            vcont[i] = v - p[P_H] * vth + w[W_KAPPA, i] * sd[i]
            if stopped or not dynamic:
                dudt[i] = 0.0
                continue
            vs = vcont[i] - om[i] * r
            if carcass:
                vn = max(abs(vcont[i]), p[P_VMIN_RELAX])
                f_ss, f_sec = _steady(p, vs / vn, fz[i], p[P_MUSCALE] * mu_loc[i] * p[P_ROADMU])
                dudt[i] = carcass_rate(f_ss, f_sec, u[i], cx, p[P_DXC], vn)
                fx[i] = cx * u[i] + p[P_DXC] * dudt[i]
                continue
            dudt[i] = vs - abs(vcont[i]) * u[i] / sigma
            if curve == 0:
                g = load_degression_factor(fz_eff[i], p[P_FZ0], p[P_KDEG], p[P_GMIN], p[P_GMAX])
                mu = mu_burckhardt(u[i] / sigma, p[P_C1], p[P_C2], p[P_C3])
                f_ss = fz_eff[i] * g * p[P_MUSCALE] * mu_loc[i] * mu
            else:
                f_ss = mf_braking_force(u[i] / sigma, fz_eff[i],
                                        p[P_MUSCALE] * mu_loc[i] * p[P_ROADMU],
                                        p[P_MF0:P_MF0 + N_COEFFS])
            fx[i] = f_ss + p[P_DXC] * fz_eff[i] / p[P_FZ0] * dudt[i]
        if not dynamic:
            for i in range(4):
                fx[i] = 0.0
        elif stopped:
            f_hold = -(p[P_AERO] * p[P_WIND] * abs(p[P_WIND]) + p[P_M] * p[P_GS])
            fzsum = fz[0] + fz[1] + fz[2] + fz[3]
            for i in range(4):
                fx[i] = f_hold * fz[i] / fzsum if fzsum > 0.0 else 0.0

        # ---- accelerations
        sum_fx = 0.0
        azb = -p[P_MS] * p[P_GN]
        ath = 0.0
        for i in range(4):
            sum_fx += fx[i]
            kap = w[W_KAPPA, i]
            arm = w[W_ARM, i]
            azb += fsusp[i] + kap * fx[i]
            ath += arm * fsusp[i] + kap * fx[i] * arm
            azu[i] = (fz[i] - fsusp[i] - w[W_MU, i] * p[P_GN] - kap * fx[i]) / w[W_MU, i]
        ath = (ath + p[P_H] * sum_fx) / p[P_J]
        azb = azb / p[P_MS]
        vrel = v + p[P_WIND]
        f_aero = p[P_AERO] * vrel * abs(vrel)
        ax = 0.0
        if dynamic and not stopped:
            ax = (-sum_fx - f_aero - p[P_M] * p[P_GS] - f_prof) / p[P_M]

        # ---- ECU: ABS at its cycle, damper controller at the Autobox rate
        if step % n_abs == 0:
            vmax = 0.0
            for i in range(4):
                vw = om[i] * r
                aw[i] += ((vw - vw_prev[i]) / t_abs - aw[i]) * dec_aw
                vw_prev[i] = vw
                vmax = max(vmax, vw)
            vref, a_ramp, t_pin, v_pin = reference_speed(
                vref, vmax, t, t > p[P_T_ONSET], a_ramp, t_pin, v_pin, t_abs, p[P_VREF_MIN],
                p[P_VREF_DEC], p[P_VREF_MARGIN], p[P_VREF_PIN], p[P_VREF_GAIN],
                p[P_VREF_STALE], p[P_VREF_STALE_RATE])
            for i in range(4):
                if t > p[P_T_ONSET] and vref < p[P_VOFF]:
                    phase[i] = OFF
                ph = phase[i]
                if ph != OFF:
                    vw = om[i] * r
                    slip_ref = (vref - vw) / max(vref, 0.1)
                    if aw[i] > p[P_AACC]:
                        passed[i] = True
                    new = next_phase(ph, aw[i], slip_ref, passed[i], cycled[i],
                                     t - t_phase[i], p[P_ADEC], p[P_AACC], p[P_AHIGH],
                                     p[P_LAM1], p[P_HOLD_MAX])
                    if new != ph:
                        passed[i] = False
                        step_tick[i] = 0
                        t_phase[i] = t
                        if new == RELEASE:
                            cycled[i] = True
                    phase[i] = new
                iv[i], ov[i] = valve_bits(phase[i], step_tick[i], n_on, n_off)
                if phase[i] == STEP:
                    step_tick[i] += 1
        if step % n_ecu == 0:
            for i in range(4):
                arm = w[W_ARM, i]
                azbc = azb + arm * ath
                vd_f[i] += (w[W_ID, i] * sd[i] - vd_f[i]) * dec_f
                fdyn = w[W_MU, i] * azu[i] + w[W_MBC, i] * azbc
                prev = fdyn_f[i]
                fdyn_f[i] += (fdyn - fdyn_f[i]) * dec_f
                fdot_f[i] += ((fdyn_f[i] - prev) / t_ecu - fdot_f[i]) * dec_f
                if ov[i] == 1:
                    last_build[i] = -1.0e9
                elif (iv[i] == 0 and t > p[P_T_ONSET]
                      and (phase[i] == INCREASE or phase[i] == STEP
                           or (phase[i] == FOLLOW and pw[i] < p_bmc - 1.0))):
                    last_build[i] = t
                if strategy == 0:
                    i_set[i] = p[P_IHARD]
                elif strategy == 1:
                    i_set[i] = p[P_ISOFT]
                else:
                    build = t - last_build[i] <= p[P_WLC_HOLD]
                    i_set[i] = wlc_current_a(build, fdyn_f[i] + p[P_WLC_TP] * fdot_f[i],
                                             vd_f[i], p[P_IHARD], p[P_ISOFT])

        # ---- record
        if step % nsub == 0:
            out[S_X, k_out] = x
            out[S_V, k_out] = v
            out[S_AX, k_out] = ax
            out[S_PBMC, k_out] = p_bmc
            out[S_TDISC, k_out] = t_disc[0]
            out[S_MODE, k_out] = strategy
            out[S_VREF, k_out] = vref
            out[S_ZB, k_out] = zb
            out[S_TH, k_out] = th
            for i in range(4):
                arm = w[W_ARM, i]
                vw = om[i] * r
                out[S_PW + i, k_out] = pw[i]
                out[S_IV + i, k_out] = iv[i]
                out[S_OV + i, k_out] = ov[i]
                out[S_S + i, k_out] = s[i]
                out[S_AZW + i, k_out] = azu[i]
                out[S_AZB + i, k_out] = azb + arm * ath
                out[S_VW + i, k_out] = vw
                out[S_SLIP + i, k_out] = (v - vw) / max(v, p[P_SLIP_GUARD])
                out[S_FZ + i, k_out] = fz[i]
                out[S_FX + i, k_out] = fx[i]
                out[S_MU + i, k_out] = fx[i] / fz[i] if fz[i] > 50.0 else 0.0
                out[S_I + i, k_out] = i_set[i]
                out[S_VD + i, k_out] = w[W_ID, i] * sd[i]
                out[S_PHASE + i, k_out] = phase[i]
                out[S_KB + i, k_out] = w[W_KBRAKE, i] * _pad_factor(t_disc[i], p)
            k_out += 1
            if k_out >= n_end:
                break

        # ---- integrate: wheels and tires
        braking_phase = dynamic and not stopped
        # the front wheels coupled through the differential to the engine: one 2 x 2 step
        pair = braking_phase and coupled and om[0] > 0.0 and om[1] > 0.0
        if pair:
            a_e = 0.25 * j_eng
            for i in (0, 1):
                m_pair[i] = (fx[i] * r - w[W_KBRAKE, i] * pw[i] * _pad_factor(t_disc[i], p)
                             - p[P_FR] * fz[i] * r)
            j0 = w[W_JW, 0] + a_e
            j1 = w[W_JW, 1] + a_e
            det = j0 * j1 - a_e * a_e
            o_pair[0] = max(om[0] + dt * (j1 * m_pair[0] - a_e * m_pair[1]) / det, 0.0)
            o_pair[1] = max(om[1] + dt * (j0 * m_pair[1] - a_e * m_pair[0]) / det, 0.0)
            acc0 = (o_pair[0] - om[0]) / dt
            acc1 = (o_pair[1] - om[1]) / dt
            m_pair[0] = fx[0] * r - (w[W_JW, 0] * acc0 + a_e * (acc0 + acc1))
            m_pair[1] = fx[1] * r - (w[W_JW, 1] * acc1 + a_e * (acc0 + acc1))
        for i in range(4):
            m_cap = w[W_KBRAKE, i] * pw[i] * _pad_factor(t_disc[i], p)
            if not dynamic:
                om[i] = v / r
                fz_eff[i] = fz[i]
                m_brake_w = 0.0
            elif stopped:
                m_brake_w = 0.0
            else:
                kb_torque[i] += m_cap * dt
                kb_pressure[i] += pw[i] * dt
                m_roll = p[P_FR] * fz[i] * r
                m_res = m_cap + m_roll
                drive = fx[i] * r
                j = w[W_JW, i]
                if coupled and i < 2:
                    j += 0.25 * j_eng     # one front wheel at rest: the other drives the engine
                o = om[i]
                if pair and i < 2:
                    o_new = o_pair[i]
                elif o > 0.0:
                    o_new = o + dt * (drive - m_res) / j
                    if o_new < 0.0:
                        o_new = 0.0
                elif o < 0.0:
                    o_new = o + dt * (drive + m_res) / j
                    if o_new > 0.0:
                        o_new = 0.0
                elif drive > m_res:
                    o_new = dt * (drive - m_res) / j
                elif drive < -m_res:
                    o_new = dt * (drive + m_res) / j
                else:
                    o_new = 0.0
                m_applied = m_pair[i] if pair and i < 2 else drive - j * (o_new - o) / dt
                o_mid = 0.5 * (o + o_new)
                share = m_cap / m_res if m_res > 0.0 else 0.0
                m_brake_w = m_applied * o_mid * share          # brake power [W]
                w_brake += m_brake_w * dt
                w_roll += m_applied * o_mid * (1.0 - share) * dt
                om[i] = o_new
                # tire slip power with the new wheel speed (consistent with the wheel's energy)
                w_slip += fx[i] * (vcont[i] + 0.5 * ax * dt - o_mid * r) * dt
                if carcass:
                    # the deflection's rate with the new wheel speed (semi-implicit, as below)
                    vn = max(abs(vcont[i]), p[P_VMIN_RELAX])
                    f_ss, f_sec = _steady(p, (vcont[i] - o_new * r) / vn, fz[i],
                                          p[P_MUSCALE] * mu_loc[i] * p[P_ROADMU])
                    u[i] += dt * carcass_rate(f_ss, f_sec, u[i], cx, p[P_DXC], vn)
                    fz_eff[i] = fz[i]
                else:
                    u[i] += dt * (vcont[i] - o_new * r - abs(vcont[i]) * u[i] / sigma)
                    if fz[i] < fz_eff[i]:
                        fz_eff[i] = fz[i]
                    else:
                        rate = max(abs(vcont[i]), p[P_VMIN_RELAX]) / sigma
                        fz_eff[i] += dt * (fz[i] - fz_eff[i]) * min(rate, 1.0 / dt)
            # pressures, discs, dampers
            pw[i] += dt * pressure_rate_barps(phase[i], iv[i], ov[i], pw[i], p_bmc,
                                              p[P_GINC], p[P_GREL], p[P_TAU_HYD])
            if pw[i] < 0.0:
                pw[i] = 0.0
            cool = (p[P_COOL0] + p[P_COOL_V] * abs(v)) * (t_disc[i] - p[P_TAMB])
            t_disc[i] += dt * (p[P_SHARE] * max(m_brake_w, 0.0) - cool) / w[W_DISC_C, i]
            i_eff[i] += (i_set[i] - i_eff[i]) * dt / (p[P_TAU_VALVE] + dt)
            if braking_phase:
                w_susp += fdamp[i] * sd[i] * dt
                if fz[i] > 0.0:
                    w_susp += (fz[i] - p[P_KT] * delta[i]) * ddelta[i] * dt

        # ---- integrate: body and wheels vertical (symplectic Euler)
        vzb += dt * azb
        vth += dt * ath
        zb += dt * vzb
        th += dt * vth
        for i in range(4):
            vzu[i] += dt * azu[i]
            zu[i] += dt * vzu[i]

        # ---- integrate: longitudinal
        if not dynamic:
            x += dt * v
        elif not stopped:
            v_new = v + dt * ax
            v_mid = 0.5 * (v + v_new)
            w_aero += f_aero * v_mid * dt
            w_slope += p[P_M] * p[P_GS] * v_mid * dt
            if t > p[P_T_ONSET] and v_new <= 0.0:
                frac = v / (v - v_new) if v > v_new else 1.0
                t_stand = t + frac * dt
                x_stand = x + 0.5 * v * frac * dt
                vint += v * v * frac * dt / 3.0
                x = x_stand
                w_latch = 0.0
                if coupled:
                    oc = 0.5 * (om[0] + om[1])
                    w_latch += 0.5 * j_eng * oc * oc
                for i in range(4):
                    w_latch += 0.5 * w[W_JW, i] * om[i] * om[i]
                    om[i] = 0.0
                v = 0.0
                stopped = True
                res[R_KE_STAND] = w_latch
                res[R_EV_STAND] = _vertical_energy(p, w, zb, vzb, th, vth, zu, vzu, delta)
                n_end = min(n_out_max, int(np.ceil((t_stand + p[P_POST]) / (nsub * dt))) + 1)
            else:
                vint += (v * v + v * v_new + v_new * v_new) / 3.0 * dt
                v = v_new
                x += dt * v
        step += 1

    res[R_N_OUT] = k_out
    res[R_T_STAND] = t_stand
    res[R_X_STAND] = x_stand
    res[R_W_BRAKE] = w_brake
    res[R_W_SLIP] = w_slip
    res[R_W_AERO] = w_aero
    res[R_W_ROLL] = w_roll
    res[R_W_SLOPE] = w_slope
    res[R_W_SUSP] = w_susp
    res[R_W_LATCH] = w_latch
    res[R_VINT] = vint
    res[R_STOPPED] = 1.0 if stopped else 0.0
    res[R_W_CLUTCH] = w_clutch
    for i in range(4):
        res[R_KB_TORQUE + i] = kb_torque[i]
        res[R_KB_PRESSURE + i] = kb_pressure[i]
