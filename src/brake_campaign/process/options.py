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
    # the edges through the light barrier's analog front end (process/edge_frontend.py):
    # "first_order" fits a beam of light_barrier_beam_width_m through a first-order front end
    # of time constant light_barrier_tau_s (priors: the data sheet's ranges 3-8 mm and
    # 0.1-0.3 ms as normals); "none" takes the midpoint crossing as light_barrier_rise_s says
    light_barrier_frontend: Literal["first_order", "none"] = "first_order"
    light_barrier_beam_width_m: float = 0.0055
    light_barrier_beam_width_u_m: float = 0.00145
    light_barrier_tau_s: float = 0.2e-3
    light_barrier_tau_u_s: float = 0.06e-3

    # 5 m calibration (seed 3.2.2): |k - 1| above k_bound_fraction is flagged, above
    # reflector_gap_tolerance_fraction the pulses are not the reflector pair (failure);
    # dropouts longer than correvit_bridge_max_s are flagged (all are bridged)
    # reflector_gap_uncertainty_m: standard uncertainty of the tape placement, ±5 mm uniform
    k_bound_fraction: float = 0.03
    reflector_gap_tolerance_fraction: float = 0.15
    reflector_gap_uncertainty_m: float = 0.0029
    correvit_bridge_max_s: float = 0.1
    # correvit_calibration: "run" uses each run's own 5 m factor; "test_day" pools the runs'
    # factors per test day (the scale belongs to the mounted sensor; process/pooling.py,
    # after the runs), flags a run whose own factor lies more than 3 standard uncertainties
    # off, and keeps a run's own factor where the day's scatter makes it the better one
    correvit_calibration: Literal["run", "test_day"] = "run"
    # the Correvit's latency (process/latency.py): "campaign" estimates it per run against
    # a_x_body and corrects the runs with the campaign's pooled estimate; "none" leaves it
    correvit_latency: Literal["campaign", "none"] = "campaign"
    correvit_latency_max_s: float = 0.010
    correvit_latency_before_onset_s: float = 0.3
    correvit_latency_before_standstill_s: float = 0.2
    # the Correvit's scale against its height (process/body_height.py): the speed is divided
    # by 1 - correvit_height_per_m * dh, dh from the suspension travels and the load
    # transfer's tire deflection; the geometry is Table 3.1's (the Correvit
    # correvit_behind_rear_axle_m behind the rear axle, ours), the sensitivity the data sheet's
    # 0.1 %/cm with its ±10 % (uniform) as correvit_height_per_m_u, the model's own error
    # correvit_height_model_u (a fraction of the correction, from simulation)
    correvit_height_correction: bool = True
    correvit_height_per_m: float = 0.10
    correvit_height_per_m_u: float = 0.0058
    correvit_height_model_u: float = 0.02
    correvit_behind_rear_axle_m: float = 0.85
    vehicle_mass_kg: float = 1700.0
    cg_height_m: float = 0.52
    wheelbase_m: float = 2.61
    tire_vertical_stiffness_npm: float = 250_000.0

    # braking kinematics: crossings are found on the speed smoothed at speed_smoothing_hz and
    # refined by lines fitted over ±crossing_fit_half_window_s; standstill is extrapolated from
    # the line fitted over standstill_fit_window_s before the speed falls below
    # standstill_speed_mps; MFDD between mfdd_start_fraction and mfdd_end_fraction of v0
    # initial_speed_method: "light_barrier" takes v0 as the reflector gap over the edges'
    # interval, plus the calibrated speed's slope over initial_speed_slope_window_s times half
    # that interval (no Correvit noise, nor its calibration, in v0); "correvit" the line fitted
    # to the calibrated speed over initial_speed_window_s before the trigger
    speed_smoothing_hz: float = 10.0
    initial_speed_method: Literal["light_barrier", "correvit"] = "light_barrier"
    initial_speed_window_s: float = 0.2
    initial_speed_slope_window_s: float = 1.0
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
    # rim_default: without a measured response, "newton" estimates the contact-patch wheel
    # load as F_z,rim + outboard_mass_kg * a_z,wheel low-passed at rim_newton_lowpass_hz
    # (process/rim_inverse.py, QC warning no_measured_frf); "second_order_model" inverts the
    # 45 Hz model of process/rim_transfer.py as before
    rim_default: Literal["newton", "second_order_model"] = "newton"
    rim_newton_lowpass_hz: float = 40.0
    outboard_mass_kg: float = 16.0
    fz_inertia_term: bool = False
    rim_min_gain: float = 0.1
    rim_pad_s: float = 0.5
    fx_inversion: Literal["inertia_only", "fz_frf"] = "inertia_only"

    # wheel load during braking (seed 3.2.2 names 20-30 Hz)
    wheel_load_band_low_hz: float = 20.0
    wheel_load_band_high_hz: float = 30.0

    # nuisance parameters
    disc_temp_window_s: float = 0.5

    @classmethod
    def as_before(cls, **changes: Any) -> ProcessOptions:
        """The processing as it was for ideal sensors: midpoint edges, v0 from the Correvit, no
        latency or height correction, a factor per run, the 45 Hz rim model without a measured
        response (for analytic runs and the comparison with today's method)."""
        base: dict[str, Any] = {
            "light_barrier_frontend": "none", "initial_speed_method": "correvit",
            "correvit_latency": "none", "correvit_height_correction": False,
            "correvit_calibration": "run", "rim_default": "second_order_model"}
        return cls(**{**base, **changes})

    def to_dict(self) -> dict[str, Any]:
        """The options as a plain dict (for config files and cache keys)."""
        return asdict(self)
