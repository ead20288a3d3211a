"""One ABS full braking of the test car, simulated with known truth.

The model (parameters in :mod:`brake_campaign.synthetic.physical.vehicle`, sub-models in
:mod:`brake_campaign.synthetic.physical.tire`, :mod:`brake_campaign.synthetic.physical.damper`,
:mod:`brake_campaign.synthetic.physical.abs_controller`,
:mod:`brake_campaign.synthetic.physical.road`; equations in
:mod:`brake_campaign.synthetic.physical.integrator`):

* body with heave and pitch (J_B, CG height, l_f, l_r of Table 3.1) on four unsprung masses;
  the load transfer during braking is not prescribed, it comes out of the pitch dynamics and
  the CG height (plus the support angles of the axles);
* springs and CDC dampers with the rear transmission ratios; tires with vertical stiffness
  and damping, on an ISO 8608 profile;
* an anti-roll element per axle (the front anti-roll bar, the rear torsion beam's roll
  stiffness, Table 3.1) between the left and right suspension travels;
* wheels ``J_W dω/dt = F_B r_eff − M_B``; in gear, while the clutch is coupled (before
  ``clutch_open_s``), the engine's inertia acts on the mean of the two front wheels' speeds;
  brake torque from the wheel pressure times the run's pad friction per axle and a
  pad-friction factor of the disc temperature; disc temperatures from the brake work;
* the tire's steady μ–slip curve (a Magic Formula set by default, or Burckhardt's), with its
  transient (carcass force dynamics by default, or the former relaxation) and local friction;
* aerodynamic drag with head or tail wind, rolling resistance, road slope;
* the braking machine's pedal ramp of p_BMC and the ABS control cycle per wheel;
* the damper strategy ``hard``, ``soft`` or ``wlc``.

The car drives steadily (speed held, as by the driver) until the rear bumper passes the
braking reflector at ``t = pre_trigger_s``; then the car is free (in neutral, or in gear with
the clutch coupled until ``clutch_open_s``; the engine's drag torque is not modelled, only its
inertia, which Table 3.1 gives). The
braking machine starts ``trigger_delay_s`` later. The record ends ``post_stop_s`` after
standstill. Everything is deterministic: the same conditions and seed give bit-identical
arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_campaign.errors import ConfigError, describe
from brake_campaign.synthetic.physical import integrator as ig
from brake_campaign.synthetic.physical.damper import strategy_code
from brake_campaign.synthetic.physical.magic_formula import N_COEFFS
from brake_campaign.synthetic.physical.road import ISO8608_GD0_M3, make_track
from brake_campaign.synthetic.physical.tire import (
    BURCKHARDT_COEFFS,
    CURVES,
    TRANSIENTS,
    burckhardt_coeffs,
    optimum_slip,
    road_friction_factor,
)
from brake_campaign.synthetic.physical.vehicle import STANDARD_GRAVITY_MPS2, WHEELS, VehicleParams

#: Target substep rate of the integrator [Hz]: the wheel–tire dynamics need >= 10 kHz.
SUBSTEP_RATE_HZ = 20_000.0
#: Rate of the Autobox that runs the damper controller [Hz] (seed 3.2.2).
ECU_RATE_HZ = 2_000.0
#: Speed below which the slip signal divides by this guard instead of the speed [m/s].
SLIP_SPEED_GUARD_MPS = 0.1


@dataclass(frozen=True)
class RunConditions:
    """Conditions of one braking run (the nuisance values the campaign layer draws)."""

    strategy: str                       # "hard" | "soft" | "wlc"
    initial_speed_mps: float            # true speed when the braking reflector is passed
    road_condition: str = "dry"         # "dry" | "wet"
    mu_peak_scale: float = 1.0          # multiplies the tire's peak friction
    disc_temp_start_degc: float = 90.0
    slope_pct: float = 0.0              # uphill positive
    headwind_mps: float = 0.0           # wind component against the direction of travel
    air_density_kgpm3: float = 1.204
    gear: str = "N"                     # "N", "2", "3"
    pressure_gradient_barps: float = 1500.0   # braking machine pedal ramp of p_bmc
    p_bmc_target_bar: float = 140.0
    trigger_delay_s: float = 0.030      # braking reflector edge -> braking machine starts
    reflector_gap_m: float = 5.0
    pre_trigger_s: float = 3.0          # steady driving before the braking reflector
    post_stop_s: float = 2.0            # standstill kept at the end of the record
    road_class: str = "B"               # ISO 8608 class
    local_friction_cv: float = 0.03     # relative std of the local friction along the track
    seed: int = 0                       # road profile and local friction (deterministic)
    pad_friction_front: float = 1.0     # the run's pad friction over Table 3.1's, front axle
    pad_friction_rear: float = 1.0      # ... rear axle
    clutch_open_s: float | None = None  # time the clutch opens [s]; None: coupled throughout

    def __post_init__(self) -> None:
        strategy_code(self.strategy)
        if self.road_condition not in BURCKHARDT_COEFFS:
            burckhardt_coeffs(self.road_condition)
        if self.road_class not in ISO8608_GD0_M3:
            raise ConfigError(describe("unknown ISO 8608 road class", expected="A … H",
                                       found=repr(self.road_class)))
        positive = {
            "initial_speed_mps": self.initial_speed_mps,
            "mu_peak_scale": self.mu_peak_scale,
            "air_density_kgpm3": self.air_density_kgpm3,
            "pressure_gradient_barps": self.pressure_gradient_barps,
            "p_bmc_target_bar": self.p_bmc_target_bar,
            "reflector_gap_m": self.reflector_gap_m,
            "pad_friction_front": self.pad_friction_front,
            "pad_friction_rear": self.pad_friction_rear,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(describe(f"run condition {name} must be positive",
                                           expected="> 0", found=f"{value}"))
        if self.clutch_open_s is not None and math.isnan(self.clutch_open_s):
            raise ConfigError(describe("run condition clutch_open_s is not a number",
                                       expected="a time [s] or None", found="nan"))
        for name, value in {"trigger_delay_s": self.trigger_delay_s,
                            "post_stop_s": self.post_stop_s,
                            "local_friction_cv": self.local_friction_cv}.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(describe(f"run condition {name} must not be negative",
                                           expected=">= 0", found=f"{value}"))
        if not abs(self.slope_pct) <= 30.0:
            raise ConfigError(describe("road slope out of range", expected="-30 … 30 %",
                                       found=f"{self.slope_pct} %"))
        if not self.pre_trigger_s * self.initial_speed_mps > self.reflector_gap_m:
            raise ConfigError(describe(
                "the first reflector lies before the record start",
                expected=f"pre_trigger_s > reflector_gap_m / initial_speed_mps "
                         f"= {self.reflector_gap_m / self.initial_speed_mps:.3f} s",
                found=f"{self.pre_trigger_s} s"))


@dataclass
class PhysicsRun:
    """True signals and scalar truth of one simulated run.

    ``signals`` (true values, SI, one sample per ``time_s``; ``{w}`` is fl, fr, rl, rr): ``x_m``
    distance of the rear bumper from the record start, ``speed_mps``, ``a_x_mps2``, ``p_bmc_bar``,
    ``p_wbc_{w}_bar``, ``abs_iv_{w}`` / ``abs_ov_{w}`` (uint8), ``s_susp_{w}_m`` (compression
    positive), ``a_z_wheel_{w}_mps2``, ``a_z_body_{w}_mps2`` (strut mount, no sensor filter),
    ``speed_wheel_{w}_mps`` (ω r_eff), ``slip_{w}`` (eq. 2.27 with the speed floored at 0.1 m/s),
    ``fz_contact_{w}_n``, ``fx_contact_{w}_n`` (positive when braking), ``mu_used_{w}``,
    ``t_disc_fl_degc``, ``i_damper_{w}_a`` (set points), ``damper_mode`` (int8: 0 hard, 1 soft, 2
    controlled), ``damper_velocity_{w}_mps``; and, beyond the contract, ``abs_phase_{w}`` (uint8,
    :data:`brake_campaign.synthetic.physical.abs_controller.PHASE_NAMES`), ``v_ref_abs_mps`` (the
    ABS's own speed estimate), ``z_body_m`` (body heave at the CG, up, from static equilibrium)
    and ``pitch_body_rad`` (nose down), which the sensor models need (the Correvit's height),
    and ``brake_factor_{w}_nmpbar``, the brake torque per pressure each wheel has (its pads'
    friction at the disc's temperature).

    ``truth``: see :func:`simulate_run`.
    """

    time_s: np.ndarray                  # uniform, from 0 at the record start
    signals: dict[str, np.ndarray]      # true signals, SI
    truth: dict[str, float]             # scalars


def _pack(cond: RunConditions, v: VehicleParams, dt: float, nsub: int, x0_road: float,
          dx_road: float) -> tuple[np.ndarray, np.ndarray]:
    """Parameter arrays ``p`` (scalars) and ``w`` (per wheel) for the integrator."""
    t, d, a = v.tire, v.damper, v.abs
    alpha = math.atan(cond.slope_pct / 100.0)
    c1, c2, c3 = burckhardt_coeffs(cond.road_condition)
    p = np.zeros(ig.N_P)
    p[ig.P_DT] = dt
    p[ig.P_NSUB] = nsub
    p[ig.P_M] = v.mass_kg
    p[ig.P_MS] = v.sprung_mass_kg
    p[ig.P_J] = v.pitch_inertia_kgm2
    p[ig.P_H] = v.cg_height_m
    p[ig.P_AF] = v.body_arm_front_m
    p[ig.P_AR] = v.body_arm_rear_m
    p[ig.P_GN] = STANDARD_GRAVITY_MPS2 * math.cos(alpha)
    p[ig.P_GS] = STANDARD_GRAVITY_MPS2 * math.sin(alpha)
    p[ig.P_AERO] = 0.5 * cond.air_density_kgpm3 * v.drag_coeff * v.frontal_area_m2
    p[ig.P_WIND] = cond.headwind_mps
    p[ig.P_T_TRIG] = cond.pre_trigger_s
    p[ig.P_T_ONSET] = cond.pre_trigger_s + cond.trigger_delay_s
    p[ig.P_P_GRAD] = cond.pressure_gradient_barps
    p[ig.P_P_TARGET] = cond.p_bmc_target_bar
    p[ig.P_V0] = cond.initial_speed_mps
    p[ig.P_REFF] = v.r_eff_m
    p[ig.P_FZ0] = t.nominal_load_n
    p[ig.P_KDEG] = t.load_degression
    p[ig.P_GMIN] = t.degression_min
    p[ig.P_GMAX] = t.degression_max
    p[ig.P_SIGMA] = t.relaxation_length_m
    p[ig.P_VMIN_RELAX] = t.relaxation_min_speed_mps
    p[ig.P_DXC] = t.carcass_damping_nspm
    p[ig.P_KT] = t.vertical_stiffness_npm
    p[ig.P_CT] = t.vertical_damping_nspm
    p[ig.P_FR] = t.rolling_resistance_coeff
    p[ig.P_C1], p[ig.P_C2], p[ig.P_C3] = c1, c2, c3
    p[ig.P_MUSCALE] = cond.mu_peak_scale
    p[ig.P_SRC] = d.rebound_compression_ratio
    p[ig.P_SHS] = d.hard_soft_spread
    p[ig.P_VKNEE] = d.knee_velocity_mps
    p[ig.P_RDEG] = d.degressive_ratio
    p[ig.P_ISOFT] = d.current_soft_a
    p[ig.P_IHARD] = d.current_hard_a
    p[ig.P_TAU_VALVE] = d.valve_time_constant_s
    p[ig.P_TAU_FILT] = 1.0 / (2.0 * math.pi * d.signal_cutoff_hz)
    p[ig.P_WLC_HOLD] = d.wlc_build_hold_s
    p[ig.P_WLC_TP] = d.wlc_prediction_horizon_s
    p[ig.P_STRATEGY] = strategy_code(cond.strategy)
    p[ig.P_GINC] = a.increase_gradient_barps
    p[ig.P_GREL] = a.release_gradient_barps
    n_abs = max(1, round(a.cycle_s / dt))
    p[ig.P_N_ABS] = n_abs
    p[ig.P_ADEC] = a.decel_threshold_mps2
    p[ig.P_AACC] = a.accel_threshold_mps2
    p[ig.P_AHIGH] = a.accel_threshold_high_mps2
    p[ig.P_LAM1] = a.slip_threshold
    p[ig.P_HOLD_MAX] = a.hold_timeout_s
    p[ig.P_N_ON] = max(1, round(a.step_on_s / (n_abs * dt)))
    p[ig.P_N_OFF] = max(1, round(a.step_off_s / (n_abs * dt)))
    p[ig.P_TAU_AW] = a.wheel_accel_filter_s
    p[ig.P_VREF_DEC] = a.reference_max_decel_mps2
    p[ig.P_VREF_MIN] = a.reference_min_decel_mps2
    p[ig.P_VREF_MARGIN] = a.reference_margin_mps2
    p[ig.P_VREF_PIN] = a.reference_pin_interval_s
    p[ig.P_VREF_GAIN] = a.reference_gain
    p[ig.P_VREF_STALE] = a.reference_stale_s
    p[ig.P_VREF_STALE_RATE] = a.reference_stale_rate_mps3
    p[ig.P_VOFF] = a.switch_off_speed_mps
    p[ig.P_TAU_HYD] = a.hydraulic_time_constant_s
    p[ig.P_PAD_TREF] = v.pad_reference_temp_degc
    p[ig.P_PAD_K] = v.pad_temp_coeff_per_k
    p[ig.P_FADE_T] = v.pad_fade_onset_degc
    p[ig.P_FADE_K] = v.pad_fade_coeff_per_k
    p[ig.P_COOL0] = v.disc_cooling_wpk
    p[ig.P_COOL_V] = v.disc_cooling_per_speed_wpkpmps
    p[ig.P_TAMB] = v.ambient_temp_degc
    p[ig.P_TDISC0] = cond.disc_temp_start_degc
    p[ig.P_SHARE] = v.disc_heat_share
    p[ig.P_ROAD_X0] = x0_road
    p[ig.P_ROAD_DX] = dx_road
    p[ig.P_POST] = cond.post_stop_s
    p[ig.P_N_ECU] = max(1, round(1.0 / (ECU_RATE_HZ * dt)))
    p[ig.P_SLIP_GUARD] = SLIP_SPEED_GUARD_MPS
    p[ig.P_CURVE] = CURVES[t.curve]
    p[ig.P_TRANSIENT] = TRANSIENTS[t.transient]
    p[ig.P_CX] = t.carcass_stiffness_npm(cond.road_condition)
    p[ig.P_ROADMU] = road_friction_factor(cond.road_condition)
    p[ig.P_JENG] = v.reflected_engine_inertia_kgm2(cond.gear)
    p[ig.P_T_CLUTCH] = math.inf if cond.clutch_open_s is None else cond.clutch_open_s
    p[ig.P_MF0:ig.P_MF0 + N_COEFFS] = t.kernel_coefficients()

    g_n = p[ig.P_GN]
    fz_static = v.static_wheel_loads_n(cond.slope_pct)
    m_u = np.array([v.unsprung_front_kg] * 2 + [v.unsprung_rear_kg] * 2)
    w = np.zeros((ig.N_W, 4))
    rear_off = v.rear_overhang_m
    w[ig.W_OFFSET] = [rear_off + v.wheelbase_m] * 2 + [rear_off] * 2
    w[ig.W_SIDE] = [0, 1, 0, 1]
    w[ig.W_MU] = m_u
    w[ig.W_KW] = v.wheel_rates_npm()
    w[ig.W_ID] = [v.damper_ratio_front] * 2 + [v.damper_ratio_rear] * 2
    w[ig.W_CHARD] = [d.c_compression_hard_front_nspm] * 2 + [d.c_compression_hard_rear_nspm] * 2
    kf = math.tan(math.radians(v.support_angle_front_deg))
    kr = -math.tan(math.radians(v.support_angle_rear_deg))
    w[ig.W_KAPPA] = [kf, kf, kr, kr]
    w[ig.W_ARM] = [-v.body_arm_front_m] * 2 + [v.body_arm_rear_m] * 2
    w[ig.W_JW] = v.wheel_inertia_kgm2("N")      # the wheel's own; the engine's apart
    w[ig.W_KBRAKE] = ([v.brake_torque_front_nmpbar * cond.pad_friction_front] * 2
                      + [v.brake_torque_rear_nmpbar * cond.pad_friction_rear] * 2)
    w[ig.W_ARB] = [v.anti_roll_rate_front_npm] * 2 + [v.anti_roll_rate_rear_npm] * 2
    w[ig.W_PARTNER] = [1, 0, 3, 2]
    w[ig.W_FZS] = fz_static
    w[ig.W_FS0] = fz_static - m_u * g_n
    w[ig.W_MBC] = w[ig.W_FS0] / g_n
    w[ig.W_DISC_C] = ([v.disc_mass_front_kg] * 2 + [v.disc_mass_rear_kg] * 2)
    w[ig.W_DISC_C] *= v.disc_specific_heat_jpkgk
    return p, w


def _signals(out: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Named true signals from the integrator's output rows."""
    sig: dict[str, np.ndarray] = {
        "x_m": out[ig.S_X, :n].copy(),
        "speed_mps": out[ig.S_V, :n].copy(),
        "a_x_mps2": out[ig.S_AX, :n].copy(),
        "p_bmc_bar": out[ig.S_PBMC, :n].copy(),
        "t_disc_fl_degc": out[ig.S_TDISC, :n].copy(),
        "damper_mode": out[ig.S_MODE, :n].astype(np.int8),
        "v_ref_abs_mps": out[ig.S_VREF, :n].copy(),
        "z_body_m": out[ig.S_ZB, :n].copy(),
        "pitch_body_rad": out[ig.S_TH, :n].copy(),
    }
    rows = {
        "p_wbc_{w}_bar": ig.S_PW, "s_susp_{w}_m": ig.S_S, "a_z_wheel_{w}_mps2": ig.S_AZW,
        "a_z_body_{w}_mps2": ig.S_AZB, "speed_wheel_{w}_mps": ig.S_VW, "slip_{w}": ig.S_SLIP,
        "fz_contact_{w}_n": ig.S_FZ, "fx_contact_{w}_n": ig.S_FX, "mu_used_{w}": ig.S_MU,
        "i_damper_{w}_a": ig.S_I, "damper_velocity_{w}_mps": ig.S_VD,
        "brake_factor_{w}_nmpbar": ig.S_KB,
    }
    for i, wheel in enumerate(WHEELS):
        for pattern, row in rows.items():
            sig[pattern.format(w=wheel)] = out[row + i, :n].copy()
        sig[f"abs_iv_{wheel}"] = out[ig.S_IV + i, :n].astype(np.uint8)
        sig[f"abs_ov_{wheel}"] = out[ig.S_OV + i, :n].astype(np.uint8)
        sig[f"abs_phase_{wheel}"] = out[ig.S_PHASE + i, :n].astype(np.uint8)
    return sig


def _truth(cond: RunConditions, res: np.ndarray) -> dict[str, float]:
    """Scalar truth of a run, with the energy budget from trigger to standstill."""
    v0 = cond.initial_speed_mps
    t_trig = cond.pre_trigger_s
    x_trig = v0 * t_trig
    works = {
        "clutch_release_energy_j": res[ig.R_W_CLUTCH],
        "brake_work_j": res[ig.R_W_BRAKE],
        "tire_slip_work_j": res[ig.R_W_SLIP],
        "aero_work_j": res[ig.R_W_AERO],
        "rolling_work_j": res[ig.R_W_ROLL],
        "slope_work_j": res[ig.R_W_SLOPE],
        "suspension_dissipation_j": res[ig.R_W_SUSP],
    }
    ke = res[ig.R_KE_TRIG]
    d_vert = res[ig.R_EV_STAND] - res[ig.R_EV_TRIG]
    residual = ke - res[ig.R_KE_STAND] - d_vert - sum(works.values())
    truth = {
        "t_first_reflector_s": t_trig - cond.reflector_gap_m / v0,
        "t_trigger_s": t_trig,
        "x_first_reflector_m": x_trig - cond.reflector_gap_m,
        "x_trigger_m": x_trig,
        "t_brake_onset_s": t_trig + cond.trigger_delay_s,
        "t_standstill_s": res[ig.R_T_STAND],
        "braking_distance_m": res[ig.R_X_STAND] - x_trig,
        "initial_speed_mps": v0,
        "stopping_time_s": res[ig.R_T_STAND] - t_trig,
        "velocity_integral_m2ps": res[ig.R_VINT],
        "kinetic_energy_j": ke,
        **works,
        "vertical_energy_change_j": d_vert,
        "kinetic_energy_at_latch_j": res[ig.R_KE_STAND],
        "energy_residual_rel": abs(residual) / ke,
        "t_clutch_open_s": res[ig.R_T_CLUTCH] if res[ig.R_T_CLUTCH] >= 0.0 else math.nan,
    }
    for i, wheel in enumerate(WHEELS):   # the brake factor the wheel had, pressure-weighted
        den = res[ig.R_KB_PRESSURE + i]
        truth[f"brake_factor_{wheel}_true_nmpbar"] = (res[ig.R_KB_TORQUE + i] / den if den > 0
                                                      else math.nan)
    return {k: float(val) for k, val in truth.items()}


def simulate_run(cond: RunConditions, *, sample_rate_hz: float = 2000.0,
                 vehicle: VehicleParams | None = None) -> PhysicsRun:
    """Simulate one ABS full braking.

    Parameters
    ----------
    cond : RunConditions
        The run's conditions.
    sample_rate_hz : float
        Output sample rate [Hz]; the integrator runs at a multiple of it (>= 20 kHz).
    vehicle : VehicleParams, optional
        The car (Table 3.1 defaults if ``None``).

    Returns
    -------
    PhysicsRun
        True signals from the record start to ``post_stop_s`` after standstill, and the truth.
        The energy budget covers trigger to standstill: ``energy_residual_rel`` is
        ``|KE − KE_latch − ΔE_vert − Σ works| / KE`` with ``KE`` the translational and wheel
        kinetic energy at the trigger, ``KE_latch`` the wheels' energy left when the car is
        latched at rest, ``ΔE_vert`` the change of the vertical energy (body and wheel motion,
        springs, tires, gravity) and the works of brakes, tire slip, drag, rolling
        resistance, slope and suspension damping.

    Raises
    ------
    ConfigError
        For a sample rate that is not positive, or conditions under which the car does not
        stop within the time the record allows.
    """
    v = vehicle or VehicleParams()
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        raise ConfigError(describe("sample rate must be positive", expected="> 0 Hz",
                                   found=f"{sample_rate_hz}"))
    nsub = max(1, math.ceil(SUBSTEP_RATE_HZ / sample_rate_hz))
    dt = 1.0 / (sample_rate_hz * nsub)
    v0 = cond.initial_speed_mps
    _, mu_max = optimum_slip(cond.road_condition)   # Burckhardt's: a bound, either curve
    a_min = 0.3 * mu_max * cond.mu_peak_scale * STANDARD_GRAVITY_MPS2
    t_brake_max = v0 / a_min + 1.0
    t_max = cond.pre_trigger_s + cond.trigger_delay_s + t_brake_max + cond.post_stop_s + 0.5
    n_out_max = math.ceil(t_max * sample_rate_hz) + 1
    x_max = v0 * (cond.pre_trigger_s + cond.trigger_delay_s + t_brake_max)
    dx_road = 0.02
    x0_road = -2.0
    track = make_track(x0_road, x_max + v.rear_overhang_m + v.wheelbase_m + 2.0,
                       road_class=cond.road_class, friction_cv=cond.local_friction_cv,
                       seed=cond.seed, dx_m=dx_road)
    p, w = _pack(cond, v, dt, nsub, x0_road, dx_road)
    road_z = np.ascontiguousarray(np.vstack([track.z_left_m, track.z_right_m]))
    road_mu = np.ascontiguousarray(np.vstack([track.friction_left, track.friction_right]))
    out = np.zeros((ig.N_SIG, n_out_max))
    res = np.zeros(ig.N_R)
    ig.integrate(p, w, road_z, road_mu, n_out_max, out, res)
    if res[ig.R_STOPPED] != 1.0:
        raise ConfigError(describe(
            "the car did not come to a standstill within the record",
            expected=f"standstill within {t_brake_max:.1f} s of the trigger",
            found=f"{cond}"))
    n = int(res[ig.R_N_OUT])
    time_s = np.arange(n) / sample_rate_hz
    signals = _signals(out, n)
    x_track = track.x_m
    signals["road_z_bumper_m"] = 0.5 * (np.interp(signals["x_m"], x_track, track.z_left_m)
                                        + np.interp(signals["x_m"], x_track, track.z_right_m))
    return PhysicsRun(time_s=time_s, signals=signals, truth=_truth(cond, res))
