"""Every tunable of per-run processing, in one frozen dataclass.

These become pipeline configuration: each name carries its unit (``_s``, ``_mps``, ``_hz``,
``_bar``, ``_kg``, ``_a``, ``_v``) or says it is a fraction of something. A changed option
changes the results, so the pipeline uses the options as part of a step's cache key.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal


@dataclass(frozen=True)
class ProcessOptions:
    """Options of :func:`brake_campaign.process.process_run`; defaults follow the seed."""

    # light barrier (seed 3.2.2): nominal levels and hysteresis thresholds as fractions of
    # the nominal swing; pulses narrower than min_pulse_width_s are glitches, gaps narrower
    # than min_pulse_gap_s inside a pulse are bridged (debounce). A reflector 35-50 mm wide
    # is seen for 1.2-1.8 ms at 104 km/h, i.e. at least two samples above the thresholds.
    # light_barrier_rise_s: 10-90 % rise time of the rising edge (0: linear interpolation)
    light_barrier_low_v: float = 0.2
    light_barrier_high_v: float = 4.5
    light_barrier_rise_s: float = 0.3e-3
    hysteresis_lower_fraction: float = 0.3
    hysteresis_upper_fraction: float = 0.7
    min_pulse_width_s: float = 0.75e-3
    min_pulse_gap_s: float = 1.0e-3

    # 5 m calibration (seed 3.2.2): |k - 1| above k_bound_fraction is flagged, above
    # reflector_gap_tolerance_fraction the pulses are not the reflector pair (failure);
    # dropouts longer than correvit_bridge_max_s are flagged (all are bridged)
    k_bound_fraction: float = 0.03
    reflector_gap_tolerance_fraction: float = 0.15
    reflector_gap_uncertainty_m: float = 0.002
    correvit_bridge_max_s: float = 0.1

    # braking kinematics: crossings are found on the speed smoothed at speed_smoothing_hz and
    # refined by lines fitted over ±crossing_fit_half_window_s; standstill is extrapolated from
    # the line fitted over standstill_fit_window_s before the speed falls below
    # standstill_speed_mps; MFDD between mfdd_start_fraction and mfdd_end_fraction of v0
    speed_smoothing_hz: float = 10.0
    initial_speed_window_s: float = 0.2
    crossing_fit_half_window_s: float = 0.025
    standstill_speed_mps: float = 0.5
    standstill_fit_window_s: float = 0.1
    mfdd_start_fraction: float = 0.8
    mfdd_end_fraction: float = 0.1
    acceleration_tolerance_mps: float = 0.5

    # brake pressure (p_bmc_bar): the rise is the first crossing of the pre-trigger level plus
    # pressure_rise_threshold_bar; the start gradient spans the given fractions of the rise
    pressure_baseline_window_s: float = 0.5
    pressure_rise_threshold_bar: float = 1.0
    pressure_gradient_low_fraction: float = 0.1
    pressure_gradient_high_fraction: float = 0.9
    brake_release_fraction: float = 0.3

    # slip and friction use
    slip_min_speed_mps: float = 1.0
    friction_min_wheel_load_n: float = 500.0

    # dampers (seed 3.1, 3.2.2): 0 A hard, 1.6 A soft, varying current = controlled (wlc)
    damper_lowpass_hz: float = 40.0
    damper_lowpass_order: int = 2
    damper_hard_max_a: float = 0.1
    damper_soft_a: float = 1.6
    damper_soft_tolerance_a: float = 0.15
    damper_varying_std_a: float = 0.05

    # measuring rim to contact patch (seed 3.2.3; see brake_campaign.process.rim_inverse):
    # outboard_mass_kg: rim well and tire outboard of the sensor (an estimate); its inertia is
    # added to F_x always and to F_z only with fz_inertia_term (for a transfer function
    # measured without the outboard mass's motion; the default model and the 4-post rig's
    # response hold it already). rim_min_gain: |H| below which the inversion fades out;
    # rim_pad_s: mirrored padding against FFT wrap-around.
    outboard_mass_kg: float = 16.0
    fz_inertia_term: bool = False
    rim_min_gain: float = 0.1
    rim_pad_s: float = 0.5
    fx_inversion: Literal["inertia_only", "fz_frf"] = "inertia_only"

    # wheel forces at every wheel (process.wheel_forces, process.mu_slip, process.fz_fb_lag):
    # pressure and wheel speed low-passed alike for the braking force; steady driving is the
    # steady_window_s before the trigger (wheel-speed scales, steady loads); the μ-slip fit and
    # the CAN latency use the ABS phase from abs_settle_s after the deceleration onset between
    # the speed fractions of v0; the Fz -> F_B lag the band lag_speed_*; the first ABS cycle
    # ends first_cycle_margin_s after its release; outboard_inertia_kgm2 turns with the wheel
    # outboard of the rim's sensor (My); a wheel turning slower than (1 - wheel_lock_slip)
    # times the vehicle speed is locked: its brake torque then exceeds what the tire carries,
    # eq. 2.30 no longer gives the braking force, which is left NaN; the lag is fitted to the
    # rim's forces and the slip low-passed at lag_lowpass_hz (the lag, ~5-10 ms, shows in the
    # wheel-hop band and above: on simulated campaigns 60 Hz halved the median error of 25 Hz
    # and stays below the rim's noise at 100 Hz and more, seed 3.2.2)
    wheel_force_lowpass_hz: float = 25.0
    steady_window_s: float = 2.0
    abs_settle_s: float = 0.15
    mu_fit_speed_low_fraction: float = 0.3
    mu_fit_speed_high_fraction: float = 0.8
    mu_fit_max_points: int = 800
    can_latency_max_s: float = 0.025
    lag_speed_high_fraction: float = 0.8
    lag_speed_low_fraction: float = 0.4
    lag_lowpass_hz: float = 60.0
    first_cycle_margin_s: float = 0.05
    force_balance_tolerance_fraction: float = 0.05
    outboard_inertia_kgm2: float = 1.0
    wheel_lock_slip: float = 0.9

    # nuisance parameters
    disc_temp_window_s: float = 0.5

    def to_dict(self) -> dict[str, Any]:
        """The options as a plain dict (for config files and cache keys)."""
        return asdict(self)
