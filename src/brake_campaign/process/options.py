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
    """Options of :func:`brake_campaign.process.process_run`; defaults follow the seed.

    Every field's name carries its unit (``light_barrier_rise_s`` [s], ``speed_smoothing_hz``
    [Hz], ``slip_min_speed_mps`` [m/s], ``damper_hard_max_a`` [A]) or says it is a fraction
    (``mfdd_start_fraction`` [1] of the initial speed); the comments in the source group them
    by the step they tune (light barrier, 5 m calibration, braking kinematics, brake pressure,
    slip, damper, wheel load). The nightly batch reads them from the ``[process]`` table of
    ``pipelines/nightly.toml`` or a campaign's ``pipeline.toml``, and a changed option redoes
    the runs it affects.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from brake_campaign.process import ProcessOptions
    >>> options = replace(ProcessOptions(), mfdd_start_fraction=0.9)
    >>> options.mfdd_start_fraction, ProcessOptions().mfdd_start_fraction
    (0.9, 0.8)
    """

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

    # wheel load during braking (seed 3.2.2 names 20-30 Hz)
    wheel_load_band_low_hz: float = 20.0
    wheel_load_band_high_hz: float = 30.0

    # nuisance parameters
    disc_temp_window_s: float = 0.5

    def to_dict(self) -> dict[str, Any]:
        """The options as a plain dict (for config files and cache keys).

        Returns
        -------
        dict of str to Any
            Field name -> value, in declaration order.
        """
        return asdict(self)
