"""Every tunable of per-run processing, in one frozen dataclass.

These become pipeline configuration: each name carries its unit (``_s``, ``_mps``, ``_hz``,
``_bar``, ``_kg``, ``_a``, ``_v``) or says it is a fraction of something. A changed option
changes the results, so the pipeline uses the options as part of a step's cache key.

Every numeric option has an allowed range (:data:`OPTION_RANGES`), always finite, and a few
pairs must be ordered (:data:`ORDERED_PAIRS`): a NaN bound would switch a check off, a negative
one flag every run. :class:`ProcessOptions` refuses values outside them, and the pipeline file's
validation (:mod:`brake_campaign.pipeline.config`) reports them with the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

from brake_campaign.errors import ConfigError


@dataclass(frozen=True)
class OptionRange:
    """The allowed values of a numeric option: between ``lo`` and ``hi``, each bound open
    (excluded) or closed (included), and always finite."""

    lo: float
    hi: float
    lo_open: bool = True
    hi_open: bool = True

    def contains(self, value: float) -> bool:
        """Whether ``value`` is finite and inside the range."""
        if not math.isfinite(value):
            return False
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    def text(self) -> str:
        """``"(0, 1)"``, ``"[0, 10]"``: the interval in the usual notation."""
        return (f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}"
                f"{')' if self.hi_open else ']'}")


def _open(lo: float, hi: float) -> OptionRange:
    return OptionRange(lo, hi)


def _closed(lo: float, hi: float) -> OptionRange:
    return OptionRange(lo, hi, lo_open=False, hi_open=False)


def _positive(hi: float) -> OptionRange:
    """The range (0, hi]."""
    return OptionRange(0.0, hi, lo_open=True, hi_open=False)


FRACTION = _open(0.0, 1.0)
#: Range of a low-pass cutoff on the 2 kHz grid [Hz]: below its Nyquist frequency, and from
#: 0.01 Hz (a time constant of 16 s, longer than any run) up: a Butterworth section's initial
#: state is a singular system below about 1e-6 Hz on that grid (measured: 1e-6 Hz fails,
#: 1e-4 Hz works at every order up to 10), so (0, 1000) let 1e-300 Hz crash processing
CUTOFF_HZ = OptionRange(0.01, 1000.0, lo_open=False, hi_open=True)
#: Allowed range of every numeric option [in the option's unit]. Upper bounds are far beyond
#: any sensible value; they catch a unit mistake (ms for s) and keep every value finite.
OPTION_RANGES: dict[str, OptionRange] = {
    "light_barrier_low_v": _closed(0.0, 30.0),
    "light_barrier_high_v": _closed(0.0, 30.0),
    "light_barrier_rise_s": _closed(0.0, 0.01),       # 0: linear interpolation of the edge
    "hysteresis_lower_fraction": FRACTION,
    "hysteresis_upper_fraction": FRACTION,
    "min_pulse_width_s": _positive(0.1),
    "min_pulse_gap_s": _closed(0.0, 0.1),             # 0: no bridging
    "k_bound_fraction": FRACTION,
    "reflector_gap_tolerance_fraction": FRACTION,
    "reflector_gap_uncertainty_m": _closed(0.0, 1.0),
    "correvit_bridge_max_s": _closed(0.0, 10.0),
    "speed_smoothing_hz": CUTOFF_HZ,
    "initial_speed_window_s": _positive(10.0),
    "crossing_fit_half_window_s": _positive(1.0),
    "standstill_speed_mps": _positive(10.0),
    "standstill_fit_window_s": _positive(5.0),
    "mfdd_start_fraction": FRACTION,
    "mfdd_end_fraction": FRACTION,
    "acceleration_tolerance_mps": _positive(10.0),
    "pressure_baseline_window_s": _positive(10.0),
    "pressure_rise_threshold_bar": _positive(100.0),
    "pressure_gradient_low_fraction": FRACTION,
    "pressure_gradient_high_fraction": FRACTION,
    "brake_release_fraction": FRACTION,
    "slip_min_speed_mps": _positive(50.0),
    "friction_min_wheel_load_n": _positive(20000.0),
    "damper_lowpass_hz": CUTOFF_HZ,
    "damper_lowpass_order": _closed(1, 10),
    "damper_hard_max_a": _closed(0.0, 5.0),
    "damper_soft_a": _closed(0.0, 5.0),
    "damper_soft_tolerance_a": _positive(5.0),
    "damper_varying_std_a": _positive(5.0),
    "outboard_mass_kg": _closed(0.0, 100.0),
    "rim_min_gain": FRACTION,
    "rim_pad_s": _closed(0.0, 10.0),
    "disc_temp_window_s": _positive(60.0),
    "clutch_window_before_s": _closed(0.0, 10.0),   # 0: only edges after the pressure rise
    "wheel_force_lowpass_hz": CUTOFF_HZ,
    "steady_window_s": _positive(30.0),
    "abs_settle_s": _closed(0.0, 5.0),
    "mu_fit_speed_low_fraction": FRACTION,
    "mu_fit_speed_high_fraction": FRACTION,
    "mu_fit_max_points": _closed(20, 1_000_000),
    "can_latency_max_s": _positive(1.0),
    "lag_speed_low_fraction": FRACTION,
    "lag_speed_high_fraction": FRACTION,
    "lag_lowpass_hz": CUTOFF_HZ,
    "first_cycle_margin_s": _closed(0.0, 1.0),
    "force_balance_tolerance_fraction": FRACTION,
    "outboard_inertia_kgm2": _closed(0.0, 50.0),
    "wheel_lock_slip": FRACTION,
    "light_barrier_beam_width_m": _positive(0.1),
    "light_barrier_beam_width_u_m": _closed(0.0, 0.1),
    "light_barrier_tau_s": _positive(0.01),
    "light_barrier_tau_u_s": _closed(0.0, 0.01),
    "correvit_latency_max_s": _positive(0.1),
    "correvit_latency_before_onset_s": _positive(5.0),
    "correvit_latency_before_standstill_s": _positive(5.0),
    "correvit_height_model_u": FRACTION,
    "correvit_latency_model_u_s": _closed(0.0, 0.01),
    "correvit_height_model_u_per_m": _closed(0.0, 1.0),
    "correvit_model_error_corr": _closed(-1.0, 1.0),
    "initial_speed_slope_window_s": _positive(10.0),
    "rim_newton_lowpass_hz": CUTOFF_HZ,
}
#: Options that must be smaller than their partner: (smaller, larger).
ORDERED_PAIRS: tuple[tuple[str, str], ...] = (
    ("light_barrier_low_v", "light_barrier_high_v"),
    ("hysteresis_lower_fraction", "hysteresis_upper_fraction"),
    ("mfdd_end_fraction", "mfdd_start_fraction"),
    ("pressure_gradient_low_fraction", "pressure_gradient_high_fraction"),
    ("mu_fit_speed_low_fraction", "mu_fit_speed_high_fraction"),
    ("lag_speed_low_fraction", "lag_speed_high_fraction"),
)


def option_problems(values: dict[str, Any]) -> list[tuple[str, str]]:
    """``(key, problem)`` for every numeric option of ``values`` outside its range and every
    ordered pair out of order (keys absent from ``values`` are not checked)."""
    problems = []
    for key, value in values.items():
        rng = OPTION_RANGES.get(key)
        if rng is None or isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not rng.contains(float(value)):
            problems.append((key, f"expected a finite number in {rng.text()}, found {value!r}"))
    for small, large in ORDERED_PAIRS:
        if small in values and large in values and not values[small] < values[large]:
            problems.append((small, f"must be smaller than {large} ({values[large]!r}), "
                                    f"found {values[small]!r}"))
    return problems


@dataclass(frozen=True)
class ProcessOptions:
    """Options of :func:`brake_campaign.process.process_run`; defaults follow [Thesis]_.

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
    # the edges through the light barrier's analog front end (process/speed/edge_frontend.py):
    # "first_order" fits a beam of light_barrier_beam_width_m through a first-order front end
    # of time constant light_barrier_tau_s, each with its prior as a normal; "none" takes the
    # midpoint crossing as light_barrier_rise_s says. The priors are wide on purpose, an
    # assumption and no data sheet's (none of the light barrier is at hand): beams of 0-60 mm
    # on the reflector (a 40 mm light spot happens) and front ends of 0.05-1 ms; a bench
    # calibration in vehicle.toml ([light_barrier_calibration]) replaces them. On simulated
    # pulses (beams 2-40 mm, front ends 0.05-0.6 ms) the edges came within 15-60 us
    light_barrier_frontend: Literal["first_order", "none"] = "first_order"
    light_barrier_beam_width_m: float = 0.020
    light_barrier_beam_width_u_m: float = 0.020
    light_barrier_tau_s: float = 0.4e-3
    light_barrier_tau_u_s: float = 0.25e-3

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
    # the Correvit's latency (process/speed/latency.py): "campaign" estimates it per run against
    # a_x_body and corrects the runs with the campaign's pooled estimate (or the vehicle.toml
    # calibration); "none" assumes it nil (ideal sensors; the runs table says so). The search
    # spans +-correvit_latency_max_s, which is also the prior range (uniform) a latency that
    # cannot be estimated carries as its uncertainty
    correvit_latency: Literal["campaign", "none"] = "campaign"
    correvit_latency_max_s: float = 0.010
    correvit_latency_before_onset_s: float = 0.3
    correvit_latency_before_standstill_s: float = 0.2
    # the Correvit's scale against its height (process/speed/body_height.py): the speed is
    # divided by 1 - c dh, dh from the suspension travels and the load transfer's tire
    # deflection (the geometry and masses are the vehicle's: vehicle.toml). The sensitivity c
    # is no option: the vehicle.toml calibration where the lab measured it, else estimated
    # from the campaign together with the latency, else (too few runs, or this switch off) no
    # correction and the data sheet's bound over the run's height change carried as an
    # uncertainty (vehicle.toml [correvit_datasheet]). Off keeps the pitch correction of the
    # accelerometer. correvit_height_model_u: the height model's own error as a fraction of
    # the correction, for a calibrated c (an estimated c absorbs the model's scale; 2 %,
    # estimated on simulated campaigns, where the model follows the true height to 4 %)
    # correvit_height_assumed_nil: the sensor is taken to have no height sensitivity at all
    # (ideal sensors, analytic runs): no correction and nothing carried, and the source says so
    # correvit_latency_model_u_s, correvit_height_model_u_per_m, correvit_model_error_corr:
    # what the campaign's joint estimate misses beyond its statistics, shared by its runs (the
    # height model's shape, the vehicle's own parameters): on 31 simulated campaigns of 12-16
    # runs the estimates scattered about the truth by 0.82 ms and 0.0030 per metre rms, against
    # a stated 0.55 ms and 0.0022 per metre, the two errors correlated by +0.84
    # (benchmarks/accuracy_realistic.py --worlds); the excess, with its correlation, is added
    # to the campaign's covariance where it estimates them
    correvit_height_correction: bool = True
    correvit_height_model_u: float = 0.02
    correvit_height_assumed_nil: bool = False
    correvit_latency_model_u_s: float = 0.6e-3
    correvit_height_model_u_per_m: float = 0.002
    correvit_model_error_corr: float = 0.8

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

    # measuring rim to contact patch (seed 3.2.3; see brake_campaign.process.wheels.rim_inverse):
    # outboard_mass_kg: rim well and tire outboard of the sensor (an estimate); its inertia is
    # added to F_x always and to F_z only with fz_inertia_term (for a transfer function
    # measured without the outboard mass's motion; the default model and the 4-post rig's
    # response hold it already). rim_min_gain: |H| below which the inversion fades out;
    # rim_pad_s: mirrored padding against FFT wrap-around.
    # rim_default: without a measured response, "newton" estimates the contact-patch wheel
    # load as F_z,rim + outboard_mass_kg * a_z,wheel low-passed at rim_newton_lowpass_hz
    # (process/wheels/rim_inverse.py, QC warning no_measured_frf); "second_order_model" inverts the
    # 45 Hz model of process/wheels/rim_transfer.py as before
    rim_default: Literal["newton", "second_order_model"] = "newton"
    rim_newton_lowpass_hz: float = 40.0
    outboard_mass_kg: float = 16.0
    fz_inertia_term: bool = False
    rim_min_gain: float = 0.1
    rim_pad_s: float = 0.5
    fx_inversion: Literal["inertia_only", "fz_frf"] = "inertia_only"

    # wheel forces at every wheel (process.forces.wheel_forces, .mu_slip, .fz_fb_lag):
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
    # the clutch's uncoupling: its first edge from clutch_window_before_s before the brake
    # pressure rise to standstill, relative to the pressure rise
    clutch_window_before_s: float = 1.0

    def __post_init__(self) -> None:
        problems = option_problems(self.to_dict())
        if problems:
            raise ConfigError("; ".join(f"process option {key}: {text}"
                                        for key, text in problems))

    @classmethod
    def for_ideal_sensors(cls, **changes: Any) -> ProcessOptions:
        """The processing for ideal sensors, as it was before the sensors were modelled as they
        are: midpoint edges, v0 from the Correvit, no latency or height correction, a factor
        per run, the 45 Hz rim model without a measured response. For analytic runs (whose
        Correvit does not see the body's pitch) and for the comparison with that method."""
        base: dict[str, Any] = {
            "light_barrier_frontend": "none", "initial_speed_method": "correvit",
            "correvit_latency": "none", "correvit_height_correction": False,
            "correvit_height_assumed_nil": True,
            "correvit_calibration": "run", "rim_default": "second_order_model"}
        return cls(**{**base, **changes})

    def to_dict(self) -> dict[str, Any]:
        """The options as a plain dict (for config files and cache keys).

        Returns
        -------
        dict of str to Any
            Field name -> value, in declaration order.
        """
        return asdict(self)


def _check_table() -> None:
    """Every numeric option has a range (a new option without one fails at import)."""
    numeric = {f.name for f in fields(ProcessOptions) if f.type in ("float", "int")}
    missing = numeric - set(OPTION_RANGES)
    if missing or set(OPTION_RANGES) - numeric:
        raise ConfigError(f"OPTION_RANGES and ProcessOptions differ: {sorted(missing)}, "
                          f"{sorted(set(OPTION_RANGES) - numeric)}")


_check_table()
