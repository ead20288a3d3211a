"""The wheel-force steps of the chain: wheel load, braking force and friction at every wheel,
where each wheel runs on its μ-slip curve, the wheel-load to braking-force lag, the wheel-load
dynamics per band, and the two levers of the braking distance (seed 2.3, 2.4, 3.2.2)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_campaign.campaign.vehicle import GRAVITY_MPS2, VehicleConfig
from brake_campaign.process import qc
from brake_campaign.process._signal import derivative, lowpass, window
from brake_campaign.process.base import NAN, Metrics, Part, RunInputs, finite_or_nan
from brake_campaign.process.columns import WHEELS
from brake_campaign.process.forces.anti_roll import anti_roll_loads_n, estimate_rate
from brake_campaign.process.forces.brake_factor import (
    BrakeFactor,
    block_length,
    front_factor_from_rim,
    rear_factor_from_balance,
)
from brake_campaign.process.forces.can_latency import CanLatency, can_latency
from brake_campaign.process.forces.fz_fb_lag import effective_load, fz_fb_lag, transient_slip
from brake_campaign.process.forces.levers import lever_metrics
from brake_campaign.process.forces.load_dynamics import (
    axle_std,
    band_agreement,
    body_pitch_frequency_hz,
    load_dynamics_rows,
    load_transfer_n,
)
from brake_campaign.process.forces.mu_slip import (
    MuSlipFit,
    burckhardt,
    fit_mu_slip,
    slip_use,
    vehicle_utilisation,
)
from brake_campaign.process.forces.peak_profile import (
    POOLED_GRID,
    PeakProfile,
    peak_profile,
    profile_column,
)
from brake_campaign.process.forces.wheel_forces import (
    braking_force_from_rim_torque,
    dynamic_wheel_load,
    force_balance,
    friction_coefficient,
    valve_current,
)
from brake_campaign.process.forces.wheel_speed import wheel_speed_scale
from brake_campaign.process.speed.steps import Calibration, Kinematics
from brake_campaign.process.wheels.slip import braking_slip
from brake_campaign.process.wheels.steps import Abs, Rim

#: the rate the μ-slip curve and the lag are fitted at [Hz] (ten times the force's band)
FIT_RATE_HZ = 500.0


@dataclass(frozen=True)
class ForceInputs:
    """What the wheel-force steps share, read once: the windows on the run's time base, this
    run's figures of the vehicle, the wheel-brake pressures and the rim's FL forces.

    Attributes
    ----------
    usable : bool
        A calibrated, finite speed and a trigger: the wheel speeds can be scaled and shifted.
    speed_mps : ndarray
        The smoothed calibrated speed [m/s] (NaN where not usable).
    steady, moving, abs_sel : ndarray of bool
        Steady driving before the trigger; before standstill; the ABS phase in the μ-fit's
        speed band.
    mfdd_sel : slice
        The MFDD window (empty where unknown).
    slope_pct : float
        The run sheet's slope [%] (0 where not given).
    static_n, inertias_kgm2 : ndarray
        Static wheel loads on that slope [N]; the wheels' own inertias [kg m^2] (in neutral:
        the engine's part is ``engine_inertia_kgm2``, on the front wheels' mean while
        ``coupled``).
    inertia_note : str
        Why the inertias are not those of the run's gear or clutch ("" where they are).
    engine_inertia_kgm2 : float
        The engine's inertia reflected to the differential in the run's gear [kg m^2].
    coupled : ndarray of bool
        Where the clutch is coupled (before its measured uncoupling; everywhere where the
        clutch channel is absent in gear; nowhere in neutral).
    pressures_bar : tuple of ndarray or None
        Wheel-brake pressures [bar] per wheel, gaps filled, zeroed on steady driving
        (:func:`zeroed_pressure`).
    fb_rim_fl_n, fz_rim_fl_n : ndarray or None
        The rim's FL braking force (-F_x) and contact-patch wheel load [N], gaps filled; the
        braking force only where it is finite over the ABS phase.
    """

    usable: bool
    speed_mps: np.ndarray
    steady: np.ndarray
    moving: np.ndarray
    abs_sel: np.ndarray
    mfdd_sel: slice
    slope_pct: float
    static_n: np.ndarray
    inertias_kgm2: np.ndarray
    inertia_note: str
    engine_inertia_kgm2: float
    coupled: np.ndarray
    pressures_bar: tuple[np.ndarray | None, ...]
    fb_rim_fl_n: np.ndarray | None
    fz_rim_fl_n: np.ndarray | None


@dataclass(frozen=True)
class WheelSpeeds(Part):
    """Per wheel (fl, fr, rl, rr): the CAN wheel speed scaled and shifted by the CAN latency
    [m/s] (None if absent)."""

    speeds_mps: tuple[np.ndarray | None, ...] = ()


@dataclass(frozen=True)
class WheelForces(Part):
    """Per wheel (fl, fr, rl, rr): wheel load [N], braking force [N], μ [1]; None if absent."""

    fz_n: tuple[np.ndarray | None, ...] = ()
    fb_n: tuple[np.ndarray | None, ...] = ()
    #: FL's dω/dt times r_eff from the corrected wheel speed [m/s^2] (None if absent)
    omega_dot_fl: np.ndarray | None = None


@dataclass(frozen=True)
class BrakeFactors(Part):
    """The run's brake factors (:mod:`~brake_campaign.process.forces.brake_factor`): the
    front's from the rim where it can; the rear's is completed by the wheel-force step."""

    front: BrakeFactor = field(default_factory=lambda: BrakeFactor(NAN, NAN, "table"))

    def per_wheel_nmpbar(self, rear: BrakeFactor) -> np.ndarray:
        """The factors (fl, fr, rl, rr) [N m/bar] with the rear's ``rear``."""
        f, r = self.front.value_nmpbar, rear.value_nmpbar
        return np.array([f, f, r, r], dtype=np.float64)


@dataclass(frozen=True)
class MuSlip(Part):
    """The μ-slip curves; FL's fit, which the lag needs (None where not fitted)."""

    fit_fl: MuSlipFit | None = None


def _filled(x: np.ndarray | None, t: np.ndarray) -> np.ndarray | None:
    if x is None:
        return None
    ok = np.isfinite(x)
    if ok.all():
        return x
    return np.interp(t, t[ok], x[ok]) if ok.any() else None


def _number(value: Any, default: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return default
    return x if math.isfinite(x) else default


def _rows(arrays: list[np.ndarray | None], n: int) -> tuple[np.ndarray, list[int]]:
    """The arrays present stacked as rows, and their positions in ``arrays``."""
    present = [k for k, x in enumerate(arrays) if x is not None]
    if not present:
        return np.empty((0, n)), present
    return np.vstack([x for x in arrays if x is not None]), present


def _coupled(inp: RunInputs, driver: Part, engine_kgm2: float) -> tuple[np.ndarray, str]:
    """Where the clutch is coupled, and a note where that is assumed (module of the step)."""
    n = inp.n
    if engine_kgm2 <= 0.0:
        return np.zeros(n, dtype=bool), ""
    clutch = inp.signals.get("clutch_pressed")
    edge = next((e["time_s"] for e in driver.events if e["kind"] == "clutch_uncoupled"), NAN)
    if clutch is None:
        return np.ones(n, dtype=bool), ("in gear without a clutch channel: the engine's "
                                        "inertia is taken as coupled throughout")
    if math.isfinite(edge):
        return inp.t < edge, ""
    first = np.flatnonzero(np.isfinite(clutch))
    if first.size and clutch[first[0]] >= 0.5:
        return np.zeros(n, dtype=bool), ""         # pressed before the record: uncoupled
    return np.ones(n, dtype=bool), ""               # never pressed: coupled throughout


def force_inputs(inp: RunInputs, cal: Calibration, kin: Kinematics, rim: Rim, driver: Part,
                 *, vehicle: VehicleConfig, runsheet_row: Mapping[str, Any]) -> ForceInputs:
    """The windows, vehicle figures and signals the wheel-force steps share.

    The inertias by the clutch's state: each wheel its own (the neutral value); in gear the
    engine's, reflected to the differential, on the mean of the front wheels' accelerations
    while the clutch is coupled, before the driver step's measured uncoupling. The gear is the
    one the powertrain sends on CAN where it does, else the run sheet's.
    """
    o, t = inp.options, inp.t
    n = inp.n
    can_gear = driver.metrics.get("gear_can")
    gear = can_gear if isinstance(can_gear, str) and can_gear else runsheet_row.get("gear")
    inertia, note = vehicle.wheel_inertias_kgm2("N")
    engine, engine_note = vehicle.engine_inertia_kgm2(None if gear is None else str(gear))
    coupled, clutch_note = _coupled(inp, driver, engine)
    note = "; ".join(x for x in (note, engine_note, clutch_note) if x)
    slope_pct = _number(runsheet_row.get("slope_pct"), 0.0)
    static = vehicle.static_loads_n(slope_pct)
    t_trig, t_end = kin.trigger_s, kin.end_s
    v0 = kin.kinematics.initial_speed_mps
    usable = cal.calibrated and cal.finite_speed and math.isfinite(t_trig)
    v = cal.smoothed_mps if usable else inp.nan()
    steady = (t >= t_trig - o.steady_window_s) & (t < t_trig) if usable else np.zeros(n, bool)
    moving = t < t_end if math.isfinite(t_end) else np.ones(n, bool)
    abs_sel = (usable & (t > kin.braking_from_s + o.abs_settle_s)
               & (v <= o.mu_fit_speed_high_fraction * v0) & (v >= o.mu_fit_speed_low_fraction
                                                                 * v0)) if usable else steady
    pressures = tuple(zeroed_pressure(_filled(inp.signals.get(f"p_wbc_{w}_bar"), t), steady)
                      for w in WHEELS)
    fx_c = rim.derived.get("fx_contact_fl_n")
    fb_rim = None
    if fx_c is not None and abs_sel.any() and np.isfinite(fx_c[abs_sel]).all():
        fb_rim = -np.interp(t, t[np.isfinite(fx_c)], fx_c[np.isfinite(fx_c)])
    mfdd = kin.mfdd_window_s
    mfdd_sel = (window(t, *mfdd) if all(math.isfinite(x) for x in mfdd) else slice(0, 0))
    return ForceInputs(usable=bool(usable), speed_mps=v, steady=steady, moving=moving,
                       abs_sel=abs_sel, mfdd_sel=mfdd_sel, slope_pct=slope_pct,
                       static_n=static, inertias_kgm2=inertia, inertia_note=note or "",
                       engine_inertia_kgm2=engine, coupled=coupled,
                       pressures_bar=pressures, fb_rim_fl_n=fb_rim,
                       fz_rim_fl_n=_filled(rim.derived.get("fz_contact_fl_n"), t))


def zeroed_pressure(p_bar: np.ndarray | None, steady: np.ndarray) -> np.ndarray | None:
    """A wheel-brake pressure [bar] less its mean over steady driving before the trigger,
    where the brake is released and the line holds no pressure: a transducer's zero offset
    (0.1 bar is 0.1-0.2 % of the ABS phase's pressure, and every braking force and the brake
    factors' fit through the origin carried it; on simulated runs it moved the front factor
    by -0.2 to +0.24 %). Unchanged where there is no steady window."""
    if p_bar is None or not steady.any() or not np.isfinite(p_bar[steady]).all():
        return p_bar
    return p_bar - float(np.mean(p_bar[steady]))


def _abs_period_samples(abs_: Abs, wheels: tuple[str, ...], fs: float) -> float:
    """One ABS cycle [samples]: the mean of the wheels' cycle rates (NaN where none)."""
    rates = [abs_.metrics.get(f"abs_cycle_frequency_{w}_hz") for w in wheels]
    ok = [float(r) for r in rates if isinstance(r, float) and math.isfinite(r) and r > 0]
    return fs / (sum(ok) / len(ok)) if ok else NAN


def _table(vehicle: VehicleConfig, front: bool, why: str) -> BrakeFactor:
    value = vehicle.brake_torque_front_nmpbar if front else vehicle.brake_torque_rear_nmpbar
    return BrakeFactor(value, NAN, "table", why)


def front_brake_factor_step(inp: RunInputs, shared: ForceInputs, abs_: Abs,
                            speeds: WheelSpeeds | None, *, vehicle: VehicleConfig
                            ) -> BrakeFactors:
    """The front brake factor of the run from the measuring rim's torque at FL against the FL
    pressure through the ABS phase (:func:`~brake_campaign.process.forces.brake_factor
    .front_factor_from_rim`); ``vehicle.toml``'s constant where the rim's torque is missing.

    The wheel's acceleration enters through the inertia inboard of the sensor (and the
    engine's, while coupled), which the ABS's swings correlate with the pressure: its CAN
    latency matters (5 ms moved the factor by about 1 % on simulated runs). So the step runs
    twice: with the raw CAN speeds (``speeds`` None) for the latency's estimate, then with the
    wheel-speed step's.
    """
    o, t, fs = inp.options, inp.t, inp.fs
    my = inp.signals.get("my_rim_fl_nm")
    p_fl = shared.pressures_bar[0]
    raw = ([_filled(inp.signals.get(f"speed_wheel_{w}_mps"), t) for w in ("fl", "fr")]
           if speeds is None else list(speeds.speeds_mps[:2]))
    sel = shared.abs_sel
    if my is None or p_fl is None or raw[0] is None or not shared.usable \
            or np.count_nonzero(sel) < 200 or not np.isfinite(my[sel]).all():
        why = ("no rim torque (my_rim_fl_nm) over the ABS phase" if my is None
               or (np.count_nonzero(sel) >= 200 and not np.isfinite(my[sel]).all())
               else "no FL pressure or wheel speed, or no ABS phase")
        return BrakeFactors(front=_table(vehicle, True, why))
    r = vehicle.r_eff_m
    coupled = shared.coupled.astype(np.float64)
    om_fr = raw[1] if raw[1] is not None else raw[0]
    rows = lowpass(np.vstack((np.nan_to_num(my), p_fl, raw[0], om_fr,
                              shared.fz_rim_fl_n if shared.fz_rim_fl_n is not None
                              else np.full(inp.n, float(shared.static_n[0])))),
                   fs, o.wheel_force_lowpass_hz)
    my_low, p_low, v_fl, v_fr, fz = rows
    om_dot_fl, om_dot_fr = derivative(v_fl, t) / r, derivative(v_fr, t) / r
    step = max(1, int(round(fs / FIT_RATE_HZ)))
    block = block_length(int(np.count_nonzero(sel)) // step,
                         _abs_period_samples(abs_, ("fl",), fs) / step, cycles=1)
    engine = coupled * 0.25 * shared.engine_inertia_kgm2 * (om_dot_fl + om_dot_fr)
    value, u, k = front_factor_from_rim(
        my_low[::step], p_low[::step], om_dot_fl[::step], sel[::step],
        inboard_inertia_kgm2=max(float(shared.inertias_kgm2[0]) - o.outboard_inertia_kgm2, 0.0),
        engine_torque_nm=engine[::step],
        rolling_torque_nm=vehicle.rolling_resistance_coeff * fz[::step] * r,
        block_samples=block)
    if not (math.isfinite(value) and value > 0):
        return BrakeFactors(front=_table(vehicle, True, "the rim's torque gave no positive "
                                                        "slope on the FL pressure"))
    return BrakeFactors(front=BrakeFactor(value, u, "rim", f"{k} blocks of an ABS cycle"))


def wheel_speed_step(inp: RunInputs, shared: ForceInputs, brakes: BrakeFactors, *,
                     vehicle: VehicleConfig) -> WheelSpeeds:
    """The CAN wheel speeds scaled to zero slip in free rolling, then the CAN latency removed
    (:mod:`~brake_campaign.process.forces.wheel_speed`,
    :mod:`~brake_campaign.process.forces.can_latency`)."""
    t = inp.t
    metrics: Metrics = {}
    flags: list[str] = []
    if shared.inertia_note:
        flags.append(qc.flag("wheel_inertia_gear", shared.inertia_note))
    usable, v = shared.usable, shared.speed_mps
    raw = [_filled(inp.signals.get(f"speed_wheel_{w}_mps"), t) for w in WHEELS]
    scales = [wheel_speed_scale(v, x, shared.steady) if x is not None and usable else NAN
              for x in raw]
    factors = brakes.per_wheel_nmpbar(_table(vehicle, False, ""))
    inertia = shared.inertias_kgm2.copy()    # the engine's, on average over the ABS phase
    if shared.abs_sel.any():
        inertia[:2] += 0.5 * shared.engine_inertia_kgm2 * float(
            np.mean(shared.coupled[shared.abs_sel]))
    lat = _latency(inp, list(shared.pressures_bar), raw, shared.fb_rim_fl_n, shared.abs_sel,
                   inertia, factors, vehicle.r_eff_m) if usable else CanLatency()
    latency = lat.latency_s if math.isfinite(lat.latency_s) else 0.0
    metrics["can_latency_s"] = finite_or_nan(lat.latency_s)
    metrics["can_latency_u_s"] = finite_or_nan(lat.uncertainty_s)
    metrics["can_latency_method"] = lat.method
    speeds: list[np.ndarray | None] = []
    for w, x, scale in zip(WHEELS, raw, scales, strict=True):
        metrics[f"wheel_speed_scale_{w}"] = finite_or_nan(scale)
        speeds.append(None if x is None else np.interp(t + latency, t, x)
                      * (scale if math.isfinite(scale) else 1.0))
    return WheelSpeeds(metrics=metrics, flags=tuple(flags), speeds_mps=tuple(speeds))


def _inertia_torques(shared: ForceInputs, om_dot: list[np.ndarray | None]
                     ) -> list[np.ndarray | None]:
    """Each wheel's inertia torque [N m]: its own ``J dω/dt``, and at the front, while the
    clutch is coupled, the engine's share ``J_e/4 (dω_fl/dt + dω_fr/dt)``."""
    out = [None if w is None else shared.inertias_kgm2[k] * w for k, w in enumerate(om_dot)]
    if shared.engine_inertia_kgm2 > 0 and om_dot[0] is not None and om_dot[1] is not None:
        engine = 0.25 * shared.engine_inertia_kgm2 * shared.coupled * (om_dot[0] + om_dot[1])
        for k in (0, 1):
            out[k] = np.asarray(out[k]) + engine
    return out


def wheel_forces_step(inp: RunInputs, cal: Calibration, shared: ForceInputs,
                      speeds: WheelSpeeds, dampers: Part, brakes: BrakeFactors, *,
                      vehicle: VehicleConfig, runsheet_row: Mapping[str, Any],
                      conditions: Mapping[str, Any]) -> WheelForces:
    """Braking force (eq. 2.30), wheel load (Newton on the unsprung mass) and μ at every wheel.

    The front brake factor is the front step's; the rear's closes the braking-force balance
    in the MFDD window with the front forces (:func:`~brake_campaign.process.forces
    .brake_factor.rear_factor_from_balance`; ``conditions`` are the runs-table values of the
    steps before: air density, wind), or is ``vehicle.toml``'s where the front is not
    calibrated or the window is unknown. Every signal low-passed at ``wheel_force_lowpass_hz``
    is filtered once, the four wheels in one call; the damper velocities are those of the
    damper step.
    """
    o, t, fs = inp.options, inp.t, inp.fs
    n = inp.n
    flags: list[str] = []
    derived: dict[str, np.ndarray] = {}
    static = shared.static_n
    r_eff = vehicle.r_eff_m
    usable, moving = shared.usable, shared.moving
    pressures = shared.pressures_bar

    # eq. 2.30 before the low-pass (both are linear): one filter call for the four wheels'
    # pressures and inertia torques
    om_dot = [None if x is None else derivative(x, t) / r_eff for x in speeds.speeds_mps]
    torques = _inertia_torques(shared, om_dot)
    rows, at = _rows([p if p is not None and torques[k] is not None else None
                      for k, p in enumerate(pressures)]
                     + [torques[k] if pressures[k] is not None else None for k in range(4)], n)
    lows: list[np.ndarray | None] = [None] * 8
    if rows.size:
        for row, k in zip(lowpass(rows, fs, o.wheel_force_lowpass_hz), at, strict=True):
            lows[k] = row
    rear = _rear_factor(inp, cal, shared, brakes, lows, vehicle, conditions)
    factors = brakes.per_wheel_nmpbar(rear)
    low_sums: list[np.ndarray | None] = [
        None if lows[k] is None or lows[4 + k] is None
        else factors[k] * np.asarray(lows[k]) + np.asarray(lows[4 + k]) for k in range(4)]
    metrics: Metrics = _brake_metrics(brakes.front, rear, lows, factors, shared)
    for axle, bf in (("front", brakes.front), ("rear", rear)):
        if bf.method == "table":
            flags.append(qc.flag("brake_factor_table", f"{axle} brake factor: vehicle.toml's "
                                 f"{bf.value_nmpbar:g} N m/bar ({bf.note}); the braking "
                                 "forces and mu carry the pads' unknown friction"))

    # braking force per wheel (eq. 2.30) and wheel load per wheel (Newton on the unsprung mass)
    fbs: list[np.ndarray | None] = []
    fzs: list[np.ndarray | None] = []
    travels: list[np.ndarray | None] = []
    missing: list[str] = []
    strategy = str(runsheet_row.get("strategy") or "").strip().lower()
    default_current = (vehicle.damper_current_soft_a if strategy == "soft"
                       else vehicle.damper_current_hard_a)
    ratios = vehicle.damper_ratios()
    for k, w in enumerate(WHEELS):
        x, low = speeds.speeds_mps[k], low_sums[k]
        fb = None
        if low is not None:
            # (M_B + J dω/dt) / r_eff plus the rolling resistance
            fb = low / r_eff + vehicle.rolling_resistance_coeff * float(static[k])
            fb = np.where(moving, fb, 0.0)      # at rest the brake holds: no braking force
            if x is not None and usable:        # a locked wheel: eq. 2.30 does not hold
                locked = moving & (x < (1.0 - o.wheel_lock_slip) * cal.speed_mps)
                fb[locked] = np.nan
        s_susp = _filled(inp.signals.get(f"s_susp_{w}_m"), t)
        v_damper = dampers.derived.get(f"v_damper_{w}_mps")
        fz = None
        if s_susp is not None and v_damper is not None and np.isfinite(v_damper).all():
            current = _filled(inp.signals.get(f"i_damper_{w}_a"), t)
            if current is None:
                current = np.full(n, default_current)
            share = vehicle.soft_share(valve_current(t, current,
                                                     vehicle.damper_valve_time_constant_s))
            fz = dynamic_wheel_load(
                travel_m=s_susp, travel_rate_mps=v_damper / float(ratios[k]),
                a_z_wheel_mps2=_filled(inp.signals.get(f"a_z_wheel_{w}_mps2"), t),
                # where a locked wheel leaves its braking force unknown, the linkage still
                # carries one: bridged from either side (a lock is brief in the ABS phase)
                soft_share=share, braking_force_n=None if fb is None else _filled(fb, t),
                static_load_n=float(static[k]),
                wheel_rate_npm=float(vehicle.wheel_rates_npm()[k]),
                damper_ratio=float(ratios[k]), damper=vehicle.damper_lines()[k],
                unsprung_mass_kg=float(vehicle.unsprung_masses_kg()[k]),
                support_factor=float(vehicle.support_factors()[k]))
        else:
            missing.append(w.upper())
        fbs.append(fb)
        fzs.append(fz)
        travels.append(s_susp)
    # the anti-roll coupling of each axle: vehicle.toml's rates, or the front's from the rim
    rates, roll_metrics, roll_flags = _anti_roll(inp, shared, fzs, travels, vehicle)
    metrics.update(roll_metrics)
    flags.extend(roll_flags)
    for k, extra in enumerate(anti_roll_loads_n(travels, rates)):
        if extra is not None and fzs[k] is not None:
            fzs[k] = np.asarray(fzs[k]) + extra
    for k, w in enumerate(WHEELS):
        fb, fz, x = fbs[k], fzs[k], speeds.speeds_mps[k]
        derived[f"fz_{w}_n"] = fz if fz is not None else inp.nan()
        derived[f"fb_{w}_n"] = fb if fb is not None else inp.nan()
        mu = (friction_coefficient(fb, fz, o.friction_min_wheel_load_n)
              if fb is not None and fz is not None else inp.nan())
        derived[f"mu_{w}"] = mu
        slip = (braking_slip(cal.speed_mps, x, o.slip_min_speed_mps)
                if x is not None and usable else inp.nan())
        derived[f"slip_corrected_{w}"] = slip
    if missing:
        flags.append(qc.flag("wheel_load_missing", "suspension travel absent at "
                             + ", ".join(missing) + ": no wheel load there"))
    return WheelForces(metrics=metrics, flags=tuple(flags), derived=derived, fz_n=tuple(fzs),
                       fb_n=tuple(fbs), omega_dot_fl=om_dot[0])


def _anti_roll(inp: RunInputs, shared: ForceInputs, fzs: list[np.ndarray | None],
               travels: list[np.ndarray | None], vehicle: VehicleConfig
               ) -> tuple[tuple[float, float], Metrics, list[str]]:
    """The front and rear anti-roll rates [N/m] (NaN: none), their metrics and QC notes.

    ``vehicle.toml``'s where it gives them; the front's otherwise estimated from the rim
    (:func:`~brake_campaign.process.forces.anti_roll.estimate_rate`) over steady driving and
    the MFDD window, from FL's load without the coupling (``fzs``); the rear's otherwise none.
    """
    metrics: Metrics = {}
    flags: list[str] = []
    front, rear = vehicle.anti_roll_rates_npm()
    u_front, u_rear = vehicle.anti_roll_rate_front_u_npm, vehicle.anti_roll_rate_rear_u_npm
    method_front = method_rear = "vehicle.toml"
    if front is None:
        front, u_front, method_front = NAN, NAN, "none"
        ref, model = shared.fz_rim_fl_n, fzs[0]
        if ref is not None and model is not None and travels[0] is not None \
                and travels[1] is not None:
            diff = np.asarray(travels[0]) - np.asarray(travels[1])
            r_parts, d_parts = [], []
            for sel in (np.flatnonzero(shared.steady), np.arange(inp.n)[shared.mfdd_sel]):
                if sel.size < inp.fs * 0.5:
                    continue
                r_parts.append(np.asarray(ref)[sel] - np.asarray(model)[sel])
                d_parts.append(diff[sel])
            if r_parts:
                # each window band-limited on its own, then one slope over both
                front, u_front, _ = estimate_rate(np.concatenate(r_parts),
                                                  np.concatenate(d_parts), inp.fs,
                                                  segments=[r.size for r in r_parts])
                method_front = "rim" if math.isfinite(front) else "none"
    if rear is None:
        rear, u_rear, method_rear = NAN, NAN, "none"
    for axle, k, u, method in (("front", front, u_front, method_front),
                               ("rear", rear, u_rear, method_rear)):
        metrics[f"anti_roll_rate_{axle}_npm"] = finite_or_nan(k)
        metrics[f"anti_roll_rate_{axle}_u_npm"] = finite_or_nan(u)
        metrics[f"anti_roll_rate_{axle}_method"] = method
        if method == "none":
            flags.append(qc.flag("anti_roll_unknown", f"{axle} anti-roll rate: not in "
                                 "vehicle.toml" + (", and no rim at FL to estimate it"
                                                   if axle == "front" else "") +
                                 f": the {axle} wheel loads carry no anti-roll term (each is "
                                 "off by the rate times its axle's left-right travel "
                                 "difference)"))
    return (float(front), float(rear)), metrics, flags


def _rear_factor(inp: RunInputs, cal: Calibration, shared: ForceInputs, brakes: BrakeFactors,
                 low: list[np.ndarray | None], vehicle: VehicleConfig,
                 conditions: Mapping[str, Any]) -> BrakeFactor:
    """The rear factor that closes the braking-force balance in the MFDD window, with the
    front forces from the calibrated front factor (``vehicle.toml``'s where it cannot)."""
    sel = shared.mfdd_sel
    if brakes.front.method != "rim":
        return _table(vehicle, False, "the front factor is not calibrated, so the balance "
                                      "cannot give the rear's")
    if not sel.stop or not cal.finite_speed or any(x is None for x in low):
        return _table(vehicle, False, "no MFDD window, speed or four wheels for the balance")
    r = vehicle.r_eff_m
    fs_front = np.sum([(brakes.front.value_nmpbar * np.asarray(low[k])[sel]
                        + np.asarray(low[4 + k])[sel]) / r
                       + vehicle.rolling_resistance_coeff * float(shared.static_n[k])
                       for k in (0, 1)], axis=0)
    rest = np.sum([np.asarray(low[4 + k])[sel] / r
                   + vehicle.rolling_resistance_coeff * float(shared.static_n[k])
                   for k in (2, 3)], axis=0)
    target = _balance_target(cal, sel, vehicle, shared.slope_pct, conditions)
    p_rear = np.asarray(low[2])[sel] + np.asarray(low[3])[sel]
    block = block_length(p_rear.size, NAN)
    value, u, k = rear_factor_from_balance(target, fs_front, rest, p_rear, r_eff_m=r,
                                           block_samples=block)
    if not (math.isfinite(value) and value > 0):
        return _table(vehicle, False, "the balance gave no positive rear factor")
    # the front forces carry the front factor's uncertainty, the target the mass's
    p_mean = float(np.mean(p_rear))
    front_brake = brakes.front.value_nmpbar * float(np.mean(np.asarray(low[0])[sel]
                                                            + np.asarray(low[1])[sel])) / r
    dfront = front_brake * brakes.front.u_rel if math.isfinite(brakes.front.u_rel) else 0.0
    dmass = (vehicle.mass_u_kg or 0.0) * float(np.mean(cal.deceleration_mps2[sel]))
    u_total = math.sqrt((u if math.isfinite(u) else 0.0) ** 2
                        + (r * dfront / p_mean) ** 2 + (r * dmass / p_mean) ** 2)
    note = f"{k} blocks of the MFDD window" + ("" if vehicle.mass_u_kg is not None
                                               else "; the mass's uncertainty not known")
    return BrakeFactor(value, u_total, "balance", note)


def _balance_target(cal: Calibration, sel: slice, vehicle: VehicleConfig, slope_pct: float,
                    conditions: Mapping[str, Any]) -> np.ndarray:
    """``m a − F_drag − m g sin α`` [N] over a window (:func:`force_balance`)."""
    return force_balance(
        np.zeros(0), cal.deceleration_mps2[sel], cal.smoothed_mps[sel],
        mass_kg=vehicle.mass_kg, drag_area_m2=vehicle.drag_coeff * vehicle.frontal_area_m2,
        air_density_kgpm3=_number(conditions.get("air_density_kgpm3"), 1.204),
        headwind_mps=_number(conditions.get("wind_along_track_mps"), 0.0),
        slope_pct=slope_pct)


def _brake_metrics(front: BrakeFactor, rear: BrakeFactor, low: list[np.ndarray | None],
                   factors: np.ndarray, shared: ForceInputs) -> Metrics:
    """The factors, their uncertainties and methods; per wheel the braking force's relative
    uncertainty from its factor in the MFDD window (the brake torque's share of it)."""
    m: Metrics = {}
    for axle, bf in (("front", front), ("rear", rear)):
        m[f"brake_factor_{axle}_nmpbar"] = finite_or_nan(bf.value_nmpbar)
        m[f"brake_factor_{axle}_u_nmpbar"] = finite_or_nan(bf.u_nmpbar)
        m[f"brake_factor_{axle}_method"] = bf.method
    sel = shared.mfdd_sel
    for k, w in enumerate(WHEELS):
        bf = front if k < 2 else rear
        if low[k] is None or low[4 + k] is None or not sel.stop:
            continue
        brake = factors[k] * float(np.mean(np.asarray(low[k])[sel]))
        total = brake + float(np.mean(np.asarray(low[4 + k])[sel]))
        m[f"fb_{w}_u_rel"] = finite_or_nan(abs(brake / total) * bf.u_rel
                                           if total > 0 and math.isfinite(bf.u_rel) else NAN)
    return m


def _latency(inp: RunInputs, pressures: list[np.ndarray | None],
             speeds: list[np.ndarray | None], fb_rim: np.ndarray | None, abs_sel: np.ndarray,
             inertia: np.ndarray, brake_factors: np.ndarray, r_eff: float) -> CanLatency:
    """The CAN latency (:func:`can_latency`) from the ABS phase only (with 0.25 s either side
    against the filter's edges), its signals low-passed alike in one call."""
    o, t, fs = inp.options, inp.t, inp.fs
    idx = np.flatnonzero(abs_sel)
    if idx.size < 200:
        return CanLatency()
    pad = int(0.25 * fs)
    a, b = max(0, int(idx[0]) - pad), min(inp.n, int(idx[-1]) + 1 + pad)
    cut = [None if x is None else x[a:b] for x in (*pressures, *speeds, fb_rim)]
    rows, at = _rows(cut, b - a)
    if not rows.size:
        return CanLatency()
    low: list[np.ndarray | None] = [None] * len(cut)
    for row, k in zip(lowpass(rows, fs, o.wheel_force_lowpass_hz), at, strict=True):
        low[k] = row
    torques = [None if p is None else brake_factors[k] * p for k, p in enumerate(low[:4])]
    om_dot = [None if x is None else derivative(x, t[a:b]) / r_eff for x in low[4:8]]
    return can_latency(t[a:b], torques, om_dot, abs_sel[a:b], inertias_kgm2=inertia,
                       r_eff_m=r_eff, bandwidth_hz=o.wheel_force_lowpass_hz,
                       reference_fb_fl_n=low[8],
                       search_s=(-o.can_latency_max_s / 5.0, o.can_latency_max_s))


def load_dynamics_step(inp: RunInputs, cal: Calibration, shared: ForceInputs,
                       forces: WheelForces, *, vehicle: VehicleConfig) -> Part:
    """The mean wheel loads in steady driving and their sum against the weight; per wheel the
    DLC and the std per band in the MFDD window (load transfer removed) and the DLC in steady
    driving (:mod:`~brake_campaign.process.forces.load_dynamics`)."""
    return Part(metrics={**_steady_loads(forces.fz_n, shared.steady, vehicle, shared.slope_pct),
                         **_load_bands(forces.fz_n, inp.fs, shared.mfdd_sel, shared.steady,
                                       cal, vehicle, shared.static_n)})


def _steady_loads(fzs: tuple[np.ndarray | None, ...], steady: np.ndarray,
                  vehicle: VehicleConfig, slope_pct: float) -> Metrics:
    metrics: Metrics = {}
    means = []
    for w, fz in zip(WHEELS, fzs, strict=True):
        m = float(np.mean(fz[steady])) if fz is not None and steady.any() else NAN
        metrics[f"fz_{w}_mean_steady_n"] = m
        means.append(m)
    weight = vehicle.mass_kg * GRAVITY_MPS2 * math.cos(math.atan(slope_pct / 100.0))
    metrics["fz_sum_steady_rel"] = (sum(means) / weight - 1.0 if all(map(math.isfinite, means))
                                    else NAN)
    return metrics


def _load_bands(fzs: tuple[np.ndarray | None, ...], fs: float, mfdd_sel: slice,
                steady: np.ndarray, cal: Calibration, vehicle: VehicleConfig,
                static: np.ndarray) -> Metrics:
    """Per wheel: DLC and std per band in the MFDD window (load transfer removed) and the DLC
    in steady driving; every wheel's segment in one spectrum."""
    metrics: Metrics = {}
    present = [k for k, fz in enumerate(fzs) if fz is not None]
    if not present:
        return metrics
    decel = cal.deceleration_mps2 if cal.deceleration_mps2.size == steady.size else None
    if decel is not None and mfdd_sel.stop and mfdd_sel.stop > mfdd_sel.start:
        # the load transfer as the body passes it on: below its pitch mode
        passed = lowpass(np.nan_to_num(decel), fs, body_pitch_frequency_hz(vehicle))
        seg = np.vstack([np.asarray(fzs[k])[mfdd_sel] - load_transfer_n(
            passed[mfdd_sel], mass_kg=vehicle.mass_kg, cg_height_m=vehicle.cg_height_m,
            wheelbase_m=vehicle.wheelbase_m, front=k < 2) for k in present])
        dyn = load_dynamics_rows(seg, fs, static[present])
        for k, d in zip(present, dyn, strict=True):
            w = WHEELS[k]
            metrics[f"fz_{w}_dlc"] = finite_or_nan(d.dlc)
            for band, value in d.band_std_n.items():
                metrics[f"fz_{w}_std_{band}_n"] = finite_or_nan(value)
        by_wheel = dict(zip(present, dyn, strict=True))
        for axle, pair in (("front", (0, 1)), ("rear", (2, 3))):
            if all(k in by_wheel for k in pair):
                for band in by_wheel[pair[0]].band_std_n:
                    metrics[f"fz_{axle}_std_{band}_n"] = finite_or_nan(axle_std(
                        [by_wheel[k].band_std_n[band] for k in pair]))
    if steady.any():
        seg = np.vstack([np.asarray(fzs[k])[steady] for k in present])
        for k, d in zip(present, load_dynamics_rows(seg, fs, static[present]), strict=True):
            metrics[f"fz_{WHEELS[k]}_dlc_steady"] = finite_or_nan(d.dlc)
    return metrics


def rim_check_step(inp: RunInputs, shared: ForceInputs, forces: WheelForces, *,
                   vehicle: VehicleConfig) -> Part:
    """FL against the measuring rim: wheel load per band, braking force from Fx and from My
    (window means: no low-pass needed)."""
    o = inp.options
    mfdd_sel = shared.mfdd_sel
    metrics: Metrics = {}
    if not mfdd_sel.stop:
        return Part()
    fz_fl, fz_rim, fb_rim = forces.fz_n[0], shared.fz_rim_fl_n, shared.fb_rim_fl_n
    if fz_fl is not None and fz_rim is not None:
        for band, (coh, rms) in band_agreement(fz_fl[mfdd_sel], fz_rim[mfdd_sel],
                                               inp.fs).items():
            metrics[f"fz_fl_rim_coherence_{band}"] = finite_or_nan(coh)
            metrics[f"fz_fl_rim_rms_diff_{band}_n"] = finite_or_nan(rms)
    my = inp.signals.get("my_rim_fl_nm")
    if my is not None and forces.omega_dot_fl is not None:
        fb_my = braking_force_from_rim_torque(my[mfdd_sel], forces.omega_dot_fl[mfdd_sel],
                                              r_eff_m=vehicle.r_eff_m,
                                              outboard_inertia_kgm2=o.outboard_inertia_kgm2)
        metrics["fb_fl_rim_my_mean_n"] = finite_or_nan(float(np.nanmean(fb_my)))
    if fb_rim is not None and np.isfinite(fb_rim[mfdd_sel]).any():
        metrics["fb_fl_rim_fx_mean_n"] = float(np.nanmean(fb_rim[mfdd_sel]))
    return Part(metrics=metrics)


def force_balance_step(inp: RunInputs, cal: Calibration, shared: ForceInputs,
                       forces: WheelForces, *, vehicle: VehicleConfig,
                       conditions: Mapping[str, Any]) -> Part:
    """QC: the four braking forces against m a + drag (+ grade) in the MFDD window;
    ``conditions`` are the runs-table values of the steps before (air density, wind)."""
    fbs, mfdd_sel = forces.fb_n, shared.mfdd_sel
    if any(fb is None for fb in fbs) or not mfdd_sel.stop or not cal.finite_speed:
        return Part()
    total = np.sum([fb[mfdd_sel] for fb in fbs if fb is not None], axis=0)
    target = _balance_target(cal, mfdd_sel, vehicle, shared.slope_pct, conditions)
    ok = np.isfinite(total) & np.isfinite(target)      # a locked wheel's samples left out
    if not ok.any():
        return Part()
    total, target = total[ok], target[ok]
    rel = float(np.mean(total) / np.mean(target) - 1.0) if np.mean(target) > 0 else NAN
    metrics: Metrics = {"braking_force_sum_mean_n": float(np.mean(total)),
                        "braking_force_balance_rel": finite_or_nan(rel)}
    tol = inp.options.force_balance_tolerance_fraction
    flags: tuple[str, ...] = ()
    # with the rear factor from the balance it closes by construction: the check is then the
    # rear factor's own (its method and its distance from Table 3.1's)
    calibrated = forces.metrics.get("brake_factor_rear_method") == "balance"
    if math.isfinite(rel) and abs(rel) > tol and not calibrated:
        flags = (qc.flag("braking_force_balance",
                         f"sum of the braking forces {rel:+.1%} off m a + drag in the MFDD "
                         f"window (tolerance {tol:.0%})"),)
    return Part(metrics=metrics, flags=flags)


def mu_slip_step(inp: RunInputs, cal: Calibration, kin: Kinematics, abs_: Abs,
                 shared: ForceInputs, forces: WheelForces, *, vehicle: VehicleConfig
                 ) -> MuSlip:
    """μ-slip fit per wheel on the tire's transient slip and effective load.

    The tire's force follows its transient slip (the slip through the relaxation length over
    the speed) and its effective load (a rising load through the same lag, a falling one at
    once, seed 2.3.2): μ = F_B / F_z,eff against the transient slip is the steady curve. The
    wheel load and the slip are low-passed like the braking force (one call for all wheels)
    and the fit runs at 500 Hz, ten times the band.

    The relaxation length σ is a nominal point the data cannot decide (the residual is flat
    over a range of it): the peak is fitted at the nominal σ, its profile at the nominal and at
    both ends of the vehicle's range, and the stated intervals (and the profile Δχ² kept for
    the pooling) are their union (:func:`_union_profile`).
    """
    o, t, fs = inp.options, inp.t, inp.fs
    abs_sel, mfdd_sel = shared.abs_sel, shared.mfdd_sel
    fbs, fzs, derived = forces.fb_n, forces.fz_n, forces.derived
    if not abs_sel.any() or not cal.finite_speed:
        return MuSlip()
    idx = np.flatnonzero(abs_sel)
    lo, hi = int(idx[0]), int(idx[-1]) + 1
    step = max(1, int(round(fs / FIT_RATE_HZ)))
    dt = step * inp.dt
    vx = cal.smoothed_mps[lo:hi:step]
    # the nominal σ first, then the ends of its range (the effective loads in one pass)
    sigmas = np.array(list(dict.fromkeys((vehicle.tire_relaxation_length_m,
                                          vehicle.tire_relaxation_length_lo_m,
                                          vehicle.tire_relaxation_length_hi_m))))
    mfdd = np.zeros(inp.n, dtype=bool)
    mfdd[mfdd_sel] = True
    usable = [k for k in range(len(WHEELS))
              if fbs[k] is not None and fzs[k] is not None
              and np.isfinite(derived[f"slip_corrected_{WHEELS[k]}"][lo:hi]).all()]
    if not usable or hi - lo < 32:
        return MuSlip()
    rows = np.vstack([np.asarray(fzs[k])[lo:hi] for k in usable]
                     + [derived[f"slip_corrected_{WHEELS[k]}"][lo:hi] for k in usable])
    low = lowpass(rows, fs, o.wheel_force_lowpass_hz)[:, ::step]
    sel = abs_sel[lo:hi:step]
    metrics: Metrics = {}
    fit_fl = None
    peaks: dict[str, float] = {}
    unbracketed: list[str] = []
    for j, k in enumerate(usable):
        w = WHEELS[k]
        fb = np.asarray(fbs[k])[lo:hi:step]
        fz_eff = effective_load(low[j], vx, dt, sigmas, np.zeros(sigmas.size))
        pairs = [(transient_slip(low[len(usable) + j], vx, dt, float(sigma))[sel],
                  friction_coefficient(fb, fz_eff[:, i], o.friction_min_wheel_load_n)[sel])
                 for i, sigma in enumerate(sigmas)]
        fit = fit_mu_slip(*pairs[0], max_points=o.mu_fit_max_points)
        prof = _union_profile([peak_profile(*pair, max_points=o.mu_fit_max_points)
                               for pair in pairs])
        metrics.update(_peak_metrics(w, fit, prof, forces.metrics.get(f"fb_{w}_u_rel")))
        if fit.ok and not prof.bracketed:
            unbracketed.append(w.upper())
        if k == 0:
            fit_fl = fit
        first_release = abs_.metrics.get(f"abs_time_to_first_release_{w}_s")
        t_first = (kin.trigger_s + float(first_release)
                   if isinstance(first_release, float) and math.isfinite(first_release)
                   else kin.braking_from_s + 0.3)
        first = (t >= kin.braking_from_s) & (t <= t_first + o.first_cycle_margin_s)
        slip = derived[f"slip_corrected_{w}"]
        use = slip_use(slip, derived[f"mu_{w}"], fit, mfdd, first)
        mu_w = derived[f"mu_{w}"][mfdd]
        peaks[w] = metrics[f"mu_max_{w}"] = finite_or_nan(fit.mu_max)
        metrics[f"slip_opt_{w}"] = finite_or_nan(fit.slip_opt)
        metrics[f"mu_slip_fit_rms_{w}"] = finite_or_nan(fit.rms_residual)
        metrics[f"mu_slip_c1_{w}"] = finite_or_nan(fit.c1)
        metrics[f"mu_slip_c2_{w}"] = finite_or_nan(fit.c2)
        metrics[f"mu_slip_c3_{w}"] = finite_or_nan(fit.c3)
        metrics[f"mu_mean_{w}"] = (float(np.nanmean(mu_w)) if np.isfinite(mu_w).any()
                                   else NAN)
        metrics[f"mu_utilisation_{w}"] = finite_or_nan(use.utilisation)
        metrics[f"slip_beyond_peak_share_{w}"] = finite_or_nan(use.beyond_peak_share)
        metrics[f"slip_scatter_{w}"] = finite_or_nan(use.slip_scatter)
        metrics[f"slip_first_overshoot_{w}"] = finite_or_nan(use.first_overshoot)
    if mfdd.any() and len(peaks) == len(WHEELS) and all(map(math.isfinite, peaks.values())):
        metrics["mu_utilisation"] = finite_or_nan(vehicle_utilisation(
            [np.asarray(fb)[mfdd] for fb in fbs if fb is not None],
            [np.asarray(fz)[mfdd] for fz in fzs if fz is not None],
            [peaks[w] for w in WHEELS]))
    flags: tuple[str, ...] = ()
    if unbracketed:
        flags = (qc.flag("slip_opt_unbracketed", ", ".join(unbracketed) + ": the ABS phase's "
                         "slips do not bound the peak slip on both sides; its interval is a "
                         "bound only (slip_opt_lo / slip_opt_hi NaN on the open side)"),)
    return MuSlip(metrics=metrics, flags=flags, fit_fl=fit_fl)


def _union_profile(profs: list[PeakProfile]) -> PeakProfile:
    """The union of the profile intervals of one wheel at several relaxation lengths; the
    first the nominal's.

    σ is a systematic the data do not decide, with no distribution to weigh its values by: the
    interval holds every peak some σ of the range allows (an end open, NaN, where any is open;
    a failed profile counts as open), and the profile Δχ² at each grid slip is the least over
    the σ's, the envelope a pooling over runs adds up (wider than the profile of a σ shared by
    the runs, never narrower).
    """
    def ends(values: list[float], pick: Callable[[list[float]], float]) -> float:
        return pick(values) if all(math.isfinite(x) for x in values) else NAN

    dchi2 = profs[0].dchi2
    if dchi2 and all(len(p.dchi2) == len(dchi2) for p in profs):
        dchi2 = tuple(float(x) for x in np.fmin.reduce(np.array([p.dchi2 for p in profs]), axis=0))
    return PeakProfile(slip_lo=ends([p.slip_lo for p in profs], min),
                       slip_hi=ends([p.slip_hi for p in profs], max),
                       mu_lo=ends([p.mu_lo for p in profs], min),
                       mu_hi=ends([p.mu_hi for p in profs], max),
                       dchi2=dchi2, tau=profs[0].tau)


def _peak_metrics(w: str, fit: MuSlipFit, prof: PeakProfile, fb_u_rel: Any) -> Metrics:
    """A wheel's peak with its profile intervals; μ_max's widened by the braking force's
    uncertainty from its brake factor (``fb_u_rel``, relative; the factor scales μ alike)."""
    m: Metrics = {f"slip_opt_lo_{w}": finite_or_nan(prof.slip_lo),
                  f"slip_opt_hi_{w}": finite_or_nan(prof.slip_hi)}
    u_rel = _number(fb_u_rel, 0.0)
    mu = fit.mu_max
    for side, end in (("lo", prof.mu_lo), ("hi", prof.mu_hi)):
        half = abs(mu - end) if math.isfinite(end) and math.isfinite(mu) else NAN
        widened = math.hypot(half, 1.96 * u_rel * mu) if math.isfinite(half) else NAN
        m[f"mu_max_{side}_{w}"] = finite_or_nan(mu - widened if side == "lo" else mu + widened)
    for x, d in zip(POOLED_GRID, prof.dchi2 or (NAN,) * len(POOLED_GRID), strict=True):
        m[profile_column(w, x)] = finite_or_nan(d)
    return m


def lag_step(inp: RunInputs, cal: Calibration, kin: Kinematics, abs_: Abs, shared: ForceInputs,
             forces: WheelForces, mu_slip: MuSlip, *, vehicle: VehicleConfig) -> Part:
    """The FL braking force (rim) behind the FL contact-patch wheel load (rim), per direction
    (:mod:`~brake_campaign.process.forces.fz_fb_lag`), on FL's μ-slip curve, with its profile
    limits and uncertainties (a block bootstrap over three of FL's ABS cycles where the
    window holds enough of them)."""
    fit, fb_rim, fz_rim = mu_slip.fit_fl, shared.fb_rim_fl_n, shared.fz_rim_fl_n
    if fit is None or not fit.ok or fb_rim is None or fz_rim is None:
        return Part()
    o, t = inp.options, inp.t
    v0 = kin.kinematics.initial_speed_mps
    speed = cal.smoothed_mps
    sel = ((t > kin.braking_from_s + o.abs_settle_s) & (speed <= o.lag_speed_high_fraction * v0)
           & (speed >= o.lag_speed_low_fraction * v0))
    slip = forces.derived["slip_corrected_fl"]
    if np.count_nonzero(sel) < 200 or not (np.isfinite(fb_rim[sel]).all()
                                           and np.isfinite(fz_rim[sel]).all()
                                           and np.isfinite(slip[sel]).all()):
        return Part()
    idx = np.flatnonzero(sel)
    lo, hi = int(idx[0]), int(idx[-1]) + 1
    step = max(1, int(round(inp.fs / FIT_RATE_HZ)))
    dt = step * inp.dt
    fb, fz, slip_low = lowpass(np.vstack((fb_rim[lo:hi], fz_rim[lo:hi], slip[lo:hi])), inp.fs,
                               o.lag_lowpass_hz)[:, ::step]
    ks = transient_slip(slip_low, speed[lo:hi:step], dt, vehicle.tire_relaxation_length_m)
    shape = burckhardt(ks, fit.c1, fit.c2, fit.c3)
    lag = fz_fb_lag(fb, fz, shape, speed[lo:hi:step], dt, slip_rate_ps=np.gradient(ks, dt),
                    rise_step_m=0.01, fall_step_m=0.02,
                    abs_period_s=_abs_period_samples(abs_, ("fl",), inp.fs) / inp.fs)
    return Part(metrics={"fz_to_fb_lag_rise_s": finite_or_nan(lag.rise_s),
                         "fz_to_fb_lag_fall_s": finite_or_nan(lag.fall_s),
                         "fz_to_fb_lag_rise_u_s": finite_or_nan(lag.rise_u_s),
                         "fz_to_fb_lag_fall_u_s": finite_or_nan(lag.fall_u_s),
                         "fz_to_fb_lag_rise_lo_s": finite_or_nan(lag.rise_lo_s),
                         "fz_to_fb_lag_rise_hi_s": finite_or_nan(lag.rise_hi_s),
                         "fz_to_fb_lag_fall_lo_s": finite_or_nan(lag.fall_lo_s),
                         "fz_to_fb_lag_fall_hi_s": finite_or_nan(lag.fall_hi_s),
                         "fz_to_fb_lag_diff_u_s": finite_or_nan(lag.diff_u_s),
                         "fz_to_fb_lag_blocks": finite_or_nan(float(lag.blocks)),
                         "fz_to_fb_lag_speed_mps": finite_or_nan(lag.speed_mps),
                         "tire_relaxation_rise_m": finite_or_nan(lag.sigma_rise_m)})


# ---------------------------------------------------------------- the two levers (seed 2.4)


def levers_step(kin: Kinematics, onset: Part, t_onset_s: float) -> Part:
    """t_c, φ and ā of the run from the brake onset at ``t_onset_s`` [s] (the onset step's
    distance and speed), and t_c and φ from the trigger
    (:mod:`brake_campaign.process.forces.levers`)."""
    k = kin.kinematics
    metrics: Metrics = {}
    t_stop = k.t_standstill_s - t_onset_s if math.isfinite(t_onset_s) else NAN
    s_on = _number(onset.metrics.get("braking_distance_onset_m"), NAN)
    v_on = _number(onset.metrics.get("speed_at_onset_mps"), NAN)
    if math.isfinite(t_stop):
        metrics["stopping_time_onset_s"] = t_stop
        metrics.update(lever_metrics(s_on, v_on, t_stop, origin="onset"))
    metrics.update(lever_metrics(k.braking_distance_m, k.initial_speed_mps, k.stopping_time_s,
                                 origin="trigger"))
    return Part(metrics={name: finite_or_nan(float(x)) for name, x in metrics.items()
                         if isinstance(x, float)})
