"""One entry point: a run's canonical signals in, its metrics, QC flags and events out.

:func:`process_run` strings the pure steps of this package together. It reads nothing from
disk except a transfer-function CSV when given its path. Channels that are absent or all NaN
are skipped with a QC flag saying what could not be computed; only an unusable time base
raises.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from brake_campaign.errors import ProcessingError, describe
from brake_campaign.process import qc
from brake_campaign.process._signal import derivative, lowpass, window
from brake_campaign.process.abort import abort_reason
from brake_campaign.process.abs_state import AbsCycles, abs_cycles
from brake_campaign.process.calibration import Dropout, calibrate
from brake_campaign.process.columns import WHEELS, empty_metrics
from brake_campaign.process.damper import check_strategy, damper_velocity, rms
from brake_campaign.process.events import Pulse, check_pulse_count, find_pulses
from brake_campaign.process.metrics import (
    BrakingKinematics,
    braking_kinematics,
    corrected_distance,
    corrected_distance_with_delay,
)
from brake_campaign.process.nuisance import (
    NuisanceValue,
    assemble_nuisance,
    check_held_constant,
    weather_values,
)
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.pressure import PressureFeatures, pressure_features
from brake_campaign.process.rim_inverse import (
    RimFrfArg,
    contact_patch_fx,
    contact_patch_fz,
    transfer_function,
)
from brake_campaign.process.slip import braking_slip, friction_use
from brake_campaign.process.uncertainty import braking_distance_uncertainty
from brake_campaign.process.wheel_load import wheel_load_stats

Metrics = dict[str, float | int | str | None]


@dataclass
class RunResult:
    """What :func:`process_run` returns.

    Attributes
    ----------
    metrics : dict
        Runs-table columns (:data:`brake_campaign.process.columns.RUN_COLUMNS` and the
        nuisance columns): float (NaN where not computed), int (None where unknown) or str.
    qc_flags : list of str
        ``"<code>: <text>"`` (:mod:`brake_campaign.process.qc`).
    events : list of dict
        Rows ``{"kind", "time_s", "value"}`` (kinds in
        :data:`brake_campaign.process.columns.EVENT_KINDS`).
    derived : pandas.DataFrame
        Derived signals on the run's grid (``time_s`` first).
    transfer_function_used : str
        The rim transfer function inverted, or why none was.
    nuisance : dict of NuisanceValue
        The Table 2.1 parameters with their classification, by column.
    """

    metrics: Metrics
    qc_flags: list[str]
    events: list[dict[str, Any]]
    derived: pd.DataFrame
    transfer_function_used: str
    nuisance: dict[str, NuisanceValue] = field(default_factory=dict)

    @property
    def qc_status(self) -> str:
        """``"ok"``, ``"warn"`` or ``"fail"``: the worst severity among :attr:`qc_flags`."""
        return qc.qc_status(self.qc_flags)


class _Signals:
    """Float64 views of the canonical channels; absent or all-NaN channels read as None."""

    def __init__(self, frame: pd.DataFrame) -> None:
        self._frame = frame

    def get(self, name: str) -> np.ndarray | None:
        if name not in self._frame.columns:
            return None
        col = self._frame[name]
        if isinstance(col.dtype, np.dtype):
            x = np.asarray(col.to_numpy(), dtype=np.float64)
        else:   # pandas extension dtypes (nullable integers, Arrow) carry pd.NA
            x = col.to_numpy(dtype=np.float64, na_value=np.nan)
        return x if np.isfinite(x).any() else None


def _time_base(signals: pd.DataFrame, run_id: str | None) -> np.ndarray:
    if "time_s" not in signals.columns:
        raise ProcessingError(describe("no time base", run_id=run_id, channel="time_s",
                                       expected="a time_s column", found=str(list(signals)[:8])))
    t = signals["time_s"].to_numpy(dtype=np.float64, na_value=np.nan)
    if t.size < 100:
        raise ProcessingError(describe("recording too short to process", run_id=run_id,
                                       channel="time_s", expected=">= 100 samples",
                                       found=str(t.size)))
    d = np.diff(t)
    if not np.isfinite(t).all() or not (d > 0).all():
        bad = int(np.argmax(~(d > 0))) if not (d > 0).all() else -1
        raise ProcessingError(describe("time base not strictly increasing and finite",
                                       run_id=run_id, channel="time_s",
                                       found=f"first bad step at sample {bad}"))
    return t


def _f(x: float) -> float:
    return float(x) if x is not None and math.isfinite(x) else math.nan


def process_run(
    signals: pd.DataFrame, *, reflector_gap_m: float, nominal_speed_mps: float,
    runsheet_row: Mapping[str, Any], weather: Mapping[str, Any] | None,
    held_constant: Mapping[str, Any], track_heading_deg: float, rim_frf: RimFrfArg = None,
    options: ProcessOptions | None = None,
) -> RunResult:
    """Process one run's canonical signals into its runs-table row, QC flags and events.

    Parameters
    ----------
    signals : pandas.DataFrame
        ``time_s`` [s since the Autobox start] and canonical channels on the run's grid.
    reflector_gap_m : float
        First reflector to the braking reflector [m].
    nominal_speed_mps : float
        Speed the distances are corrected to [m/s].
    runsheet_row : mapping
        The run's run-sheet row (``run_id``, ``strategy``, ``gear`` ...).
    weather : mapping or None
        Weather at the run start (see :func:`brake_campaign.process.nuisance.weather_values`).
    held_constant : mapping
        ``campaign.toml`` ``[held_constant]`` windows.
    track_heading_deg : float
        Direction of travel [deg from north].
    rim_frf : path, MeasuredFrf, RimTransferModel or None
        The campaign's measured rim transfer function; None: the default model.
    options : ProcessOptions, optional
        Thresholds, windows and filter frequencies of every step; default
        ``ProcessOptions()``.

    Returns
    -------
    RunResult
        The run's metrics (braking distance raw and corrected to ``nominal_speed_mps`` [m],
        MFDD [m/s^2], VI [m^2/s], delays [s], ABS cycles, slip [1], wheel-load statistics
        [N], nuisance parameters, ...), QC flags, events and derived channels. A run that
        cannot be measured (no reflector pulses, say) still returns every column, NaN where
        not computed, with the QC flags that say why.

    Raises
    ------
    ProcessingError
        No usable time base: no ``time_s``, fewer than 100 samples, or times not strictly
        increasing and finite.

    See Also
    --------
    brake_campaign.pipeline.campaign.run_campaign : every run of a campaign folder, read from
        its files and stored in the warehouse.

    Examples
    --------
    An analytic run (constant speed, then a constant deceleration to standstill) whose
    braking distance is known in closed form:

    >>> from brake_campaign.process import process_run
    >>> from brake_campaign.synthetic.analytic_run import analytic_run
    >>> signals, truth = analytic_run()
    >>> result = process_run(
    ...     signals, reflector_gap_m=5.0, nominal_speed_mps=100 / 3.6,
    ...     runsheet_row={"run_id": "r001", "strategy": "hard"}, weather=None,
    ...     held_constant={}, track_heading_deg=72.0)
    >>> round(result.metrics["braking_distance_m"], 2), round(truth.braking_distance_m, 2)
    (44.78, 44.78)
    >>> result.qc_status, result.qc_flags
    ('warn', ['weather_missing: no weather values at the run start'])
    >>> sorted(e["kind"] for e in result.events)[:3]
    ['abs_first_release_fl', 'abs_first_release_fr', 'abs_first_release_rl']
    """
    o = options or ProcessOptions()
    run_id = runsheet_row.get("run_id")
    run_id = None if run_id is None else str(run_id)
    t = _time_base(signals, run_id)
    n = t.size
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    sig = _Signals(signals)
    flags: list[str] = []
    m = empty_metrics()
    events: list[dict[str, Any]] = []
    derived: dict[str, np.ndarray] = {"time_s": t}

    def event(kind: str, time_s: float, value: float = math.nan) -> None:
        if math.isfinite(time_s):
            events.append({"kind": kind, "time_s": float(time_s), "value": _f(value)})

    # 1 light barrier
    pulses: list[Pulse] = []
    lb = sig.get("light_barrier_v")
    if lb is None:
        flags.append(qc.flag("light_barrier_missing", "light_barrier_v absent or all NaN"))
    else:
        pulses = find_pulses(t, lb, o)
        flags += check_pulse_count(pulses)
    e1 = e2 = math.nan
    if len(pulses) == 2:
        e1, e2 = pulses[0].edge_time_s, pulses[1].edge_time_s
        m.update(reflector_edge_1_s=e1, reflector_edge_2_s=e2,
                 reflector_edge_1_u_s=pulses[0].edge_uncertainty_s,
                 reflector_edge_2_u_s=pulses[1].edge_uncertainty_s)
        event("reflector_edge_1", e1, pulses[0].edge_uncertainty_s)
        event("reflector_edge_2", e2, pulses[1].edge_uncertainty_s)

    # 2 calibration
    speed = np.full(n, np.nan)
    k = math.nan
    dropouts: list[Dropout] = []
    ax_body = sig.get("a_x_body_mps2")
    vc = sig.get("speed_correvit_mps")
    if vc is None:
        flags.append(qc.flag("correvit_missing", "speed_correvit_mps absent or all NaN"))
        bridged = np.zeros(n, dtype=bool)
    else:
        cal = calibrate(t, vc, sig.get("correvit_valid"), e1, e2,
                        reflector_gap_m=reflector_gap_m, accel_mps2=ax_body, options=o)
        flags += cal.flags
        k, speed, bridged = cal.factor, cal.speed_calibrated_mps, cal.bridged
        durations = [d.duration_s for d in cal.dropouts]
        m.update(calibration_factor=_f(k), correvit_distance_gap_m=_f(cal.correvit_distance_m),
                 correvit_dropouts=len(cal.dropouts), correvit_invalid_s=float(sum(durations)),
                 correvit_longest_dropout_s=max(durations) if durations else 0.0)
        for d in cal.dropouts:
            event("correvit_dropout", d.start_s, d.duration_s)
        dropouts = cal.dropouts
    calibrated = math.isfinite(k)
    finite_speed = bool(np.isfinite(speed).all())
    smoothed = lowpass(speed, fs, o.speed_smoothing_hz) if finite_speed else speed
    decel = -derivative(smoothed, t) if finite_speed else np.full(n, np.nan)
    derived.update(speed_calibrated_mps=speed if calibrated else np.full(n, np.nan),
                   correvit_bridged=bridged, deceleration_mps2=decel)

    # 3 braking kinematics
    t_trig = e2 if calibrated else math.nan
    kin = (braking_kinematics(t, speed, t_trig, o, smoothed) if calibrated and finite_speed
           else BrakingKinematics(t_trig))
    flags += kin.flags
    v0, s = kin.initial_speed_mps, kin.braking_distance_m
    t_stop = kin.t_standstill_s
    t_d = kin.delay_to_deceleration_s
    braking_from = kin.t_trigger_s + t_d if math.isfinite(t_d) else kin.t_trigger_s
    if calibrated and finite_speed:
        dist = np.cumsum(np.concatenate(([0.0], np.diff(t) * 0.5 * (speed[1:] + speed[:-1]))))
        derived["distance_m"] = dist - np.interp(t_trig, t, dist)
    else:
        derived["distance_m"] = np.full(n, np.nan)
    m.update(initial_speed_mps=_f(v0), braking_distance_m=_f(s),
             stopping_time_s=_f(kin.stopping_time_s), mfdd_mps2=_f(kin.mfdd_mps2),
             mean_deceleration_mps2=_f(kin.mean_deceleration_mps2),
             delay_to_deceleration_s=_f(t_d), velocity_integral_m2ps=_f(kin.velocity_integral_m2ps),
             initial_speed_kmh=_f(v0) * 3.6)
    if math.isfinite(s) and v0 > 0:
        m["braking_distance_corrected_m"] = corrected_distance(s, v0, nominal_speed_mps)
        if math.isfinite(t_d):
            m["braking_distance_corrected_delay_m"] = corrected_distance_with_delay(
                s, v0, nominal_speed_mps, t_d)
    event("deceleration_onset", braking_from if math.isfinite(t_d) else math.nan, t_d)
    event("mfdd_start", kin.t_mfdd_start_s, o.mfdd_start_fraction * _f(v0))
    event("mfdd_end", kin.t_mfdd_end_s, o.mfdd_end_fraction * _f(v0))
    event("standstill", t_stop, s)
    t_end = t_stop if math.isfinite(t_stop) else float(t[-1])

    # 4 brake pressure
    pf = PressureFeatures()
    p_bmc = sig.get("p_bmc_bar")
    if p_bmc is None:
        flags.append(qc.flag("pressure_missing", "p_bmc_bar absent or all NaN: no delay to "
                             "pressure, no pressure gradient, no release check"))
    elif math.isfinite(t_trig):
        pf = pressure_features(t, p_bmc, t_trig, t_end, o)
        m.update(delay_to_pressure_s=_f(pf.t_rise_s - t_trig),
                 pressure_gradient_start_barps=_f(pf.gradient_start_barps),
                 brake_pressure_level_bar=_f(pf.level_bar))
        event("pressure_rise", pf.t_rise_s, pf.level_bar)
        if math.isfinite(pf.t_release_s):
            event("brake_release", pf.t_release_s, float(np.interp(pf.t_release_s, t, p_bmc)))

    # 5 ABS
    releases: list[int | None] = []
    missing_abs = []
    for w in WHEELS:
        iv, ov = sig.get(f"abs_iv_{w}"), sig.get(f"abs_ov_{w}")
        if iv is None or ov is None:
            missing_abs.append(w)
            releases.append(None)
            derived[f"p_abs_{w}"] = np.full(n, np.nan)
            continue
        p_abs, cyc = abs_cycles(t, iv, ov, t_trig, t_end)
        derived[f"p_abs_{w}"] = p_abs
        releases.append(cyc.release_phases)
        _abs_metrics(m, w, cyc)
        event(f"abs_first_release_{w}", cyc.first_release_s, cyc.time_to_first_release_s)
        if cyc.impossible_samples:
            flags.append(qc.flag("abs_impossible_state",
                                 f"{w.upper()}: {cyc.impossible_samples} samples with inlet "
                                 "open and outlet open"))
    if missing_abs:
        flags.append(qc.flag("abs_missing", "valve bits absent at "
                             + ", ".join(w.upper() for w in missing_abs)))

    # 6 slip
    mfdd_win = (kin.t_mfdd_start_s, kin.t_mfdd_end_s)
    missing_ws = []
    for w in WHEELS:
        vw = sig.get(f"speed_wheel_{w}_mps")
        if vw is None or not calibrated:
            if vw is None:
                missing_ws.append(w)
            derived[f"slip_{w}"] = np.full(n, np.nan)
            continue
        slip = braking_slip(speed, vw, o.slip_min_speed_mps)
        derived[f"slip_{w}"] = slip
        m[f"slip_mean_{w}"] = _window_mean(t, slip, *mfdd_win)
    if missing_ws:
        flags.append(qc.flag("wheel_speed_missing", "CAN wheel speed absent at "
                             + ", ".join(w.upper() for w in missing_ws)))

    # 7 dampers
    missing_d = []
    for w in WHEELS:
        s_susp = sig.get(f"s_susp_{w}_m")
        if s_susp is None:
            missing_d.append(w)
            derived[f"v_damper_{w}_mps"] = np.full(n, np.nan)
            continue
        vd = damper_velocity(t, s_susp, o.damper_lowpass_hz, o.damper_lowpass_order)
        derived[f"v_damper_{w}_mps"] = vd
        if math.isfinite(t_trig):
            m[f"damper_velocity_rms_{w}_mps"] = rms(vd[window(t, braking_from, t_end)])
    if missing_d:
        flags.append(qc.flag("damper_missing", "damper displacement absent at "
                             + ", ".join(w.upper() for w in missing_d)))
    strat_win = window(t, t_trig, t_end) if math.isfinite(t_trig) else slice(0, n)
    currents = [c[strat_win] for c in (sig.get(f"i_damper_{w}_a") for w in WHEELS)
                if c is not None]
    mode = sig.get("damper_mode")
    check = check_strategy(str(runsheet_row.get("strategy") or ""), currents,
                           mode[strat_win] if mode is not None else None, o)
    flags += check.flags
    m["strategy_detected"] = check.detected

    # 8 rim -> contact patch, wheel load
    tf_used = _rim(sig, t, fs, speed, smoothed, calibrated, ax_body, rim_frf, o, m, flags,
                   derived, mfdd_win, braking_from, t_end)

    # 9 uncertainty, abort
    if math.isfinite(s):
        in_braking = _overlaps_s(dropouts, t_trig, t_stop)
        u = braking_distance_uncertainty(
            distance_m=s, initial_speed_mps=v0, reflector_gap_m=reflector_gap_m,
            reflector_gap_u_m=o.reflector_gap_uncertainty_m,
            edge1_u_s=pulses[0].edge_uncertainty_s, edge2_u_s=pulses[1].edge_uncertainty_s,
            speed_noise_mps=kin.speed_noise_mps, sample_interval_s=dt,
            gap_duration_s=e2 - e1, braking_duration_s=kin.stopping_time_s,
            standstill_speed_mps=kin.standstill_threshold_speed_mps,
            standstill_speed_u_mps=kin.standstill_speed_u_mps,
            standstill_deceleration_mps2=kin.standstill_deceleration_mps2,
            dropout_durations_s=in_braking,
            deceleration_spread_mps2=float(np.std(decel[window(t, braking_from, t_stop)])))
        m.update(braking_distance_uncertainty_m=u.total_m,
                 braking_distance_u_calibration_m=u.calibration_m,
                 braking_distance_u_edge_m=u.edge_m, braking_distance_u_sampling_m=u.sampling_m)
    m["abort_reason"] = abort_reason(
        trigger_found=math.isfinite(t_trig) and math.isfinite(v0),
        standstill_found=math.isfinite(t_stop), t_standstill_s=t_stop,
        t_release_s=pf.t_release_s, max_speed_rise_mps=kin.max_speed_rise_mps,
        acceleration_tolerance_mps=o.acceleration_tolerance_mps, abs_release_phases=releases)

    # 10 nuisance parameters
    t_disc = sig.get("t_disc_fl_degc")
    if t_disc is None:
        flags.append(qc.flag("disc_temp_missing", "t_disc_fl_degc absent or all NaN"))
    else:
        ref = t_trig if math.isfinite(t_trig) else float(t[0]) + o.disc_temp_window_s
        seg = t_disc[window(t, ref - o.disc_temp_window_s, ref)]
        if np.isfinite(seg).any():
            m["disc_temp_start_degc"] = float(np.nanmedian(seg))
    if weather is None:
        flags.append(qc.flag("weather_missing", "no weather values at the run start"))
    wx = weather_values(weather, track_heading_deg)
    nuisance = assemble_nuisance(runsheet_row=runsheet_row, weather=wx, signal_values=m)
    flags += check_held_constant(nuisance, held_constant, run_id=run_id)
    for col_name, value in wx.items():
        m[col_name] = value
    for col_name, nv in nuisance.items():
        m.setdefault(col_name, nv.value)

    m["transfer_function"] = tf_used
    m["qc_status"] = qc.qc_status(flags)
    m["qc_flags"] = "\n".join(flags)
    events.sort(key=lambda e: e["time_s"])
    return RunResult(metrics=m, qc_flags=flags, events=events, derived=pd.DataFrame(derived),
                     transfer_function_used=tf_used, nuisance=nuisance)


def _abs_metrics(m: Metrics, w: str, cyc: AbsCycles) -> None:
    m[f"abs_cycles_{w}"] = cyc.release_phases
    m[f"abs_cycle_frequency_{w}_hz"] = _f(cyc.cycle_frequency_hz)
    m[f"abs_time_to_first_release_{w}_s"] = _f(cyc.time_to_first_release_s)
    m[f"abs_impossible_samples_{w}"] = cyc.impossible_samples


def _window_mean(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> float:
    if not (math.isfinite(t0) and math.isfinite(t1)):
        return math.nan
    seg = x[window(t, t0, t1)]
    seg = seg[np.isfinite(seg)]
    return float(seg.mean()) if seg.size else math.nan


def _overlaps_s(dropouts: list[Dropout], t0: float, t1: float) -> list[float]:
    """Durations [s] of the parts of ``dropouts`` inside ``[t0, t1]``."""
    return [min(d.end_s, t1) - max(d.start_s, t0) for d in dropouts
            if d.start_s < t1 and d.end_s > t0]


def _rim(sig: _Signals, t: np.ndarray, fs: float, speed: np.ndarray, smoothed: np.ndarray,
         calibrated: bool, ax_body: np.ndarray | None, rim_frf: RimFrfArg, o: ProcessOptions,
         m: Metrics, flags: list[str], derived: dict[str, np.ndarray],
         mfdd_win: tuple[float, float], t_from: float, t_to: float) -> str:
    n = t.size
    nan = np.full(n, np.nan)
    fz_rim, fx_rim = sig.get("fz_rim_fl_n"), sig.get("fx_rim_fl_n")
    if fz_rim is None:
        flags.append(qc.flag("rim_missing", "fz_rim_fl_n absent or all NaN: no contact-patch "
                             "wheel load, no friction use"))
        derived.update(fz_contact_fl_n=nan, fx_contact_fl_n=nan, friction_use_fl=nan)
        return "none: no measuring-rim channels"
    frf, name = transfer_function(rim_frf)
    a_z = sig.get("a_z_wheel_fl_mps2")
    if o.fz_inertia_term and a_z is None:
        flags.append(qc.flag("wheel_accel_missing", "a_z_wheel_fl_mps2 absent: contact-patch "
                             "wheel load without the outboard inertia term"))
    fz_c, gaps = contact_patch_fz(fz_rim, a_z if o.fz_inertia_term else None, fs, frf,
                                  outboard_mass_kg=o.outboard_mass_kg if o.fz_inertia_term
                                  else 0.0, min_gain=o.rim_min_gain, pad_s=o.rim_pad_s)
    if gaps:
        flags.append(qc.flag("rim_gaps", f"{gaps} rim samples interpolated inside the "
                             "recording"))
    a_x: np.ndarray | None = ax_body
    if calibrated and np.isfinite(smoothed).all():
        a_x = derivative(smoothed, t)
    if fx_rim is not None:
        fx_c = contact_patch_fx(fx_rim, a_x, fs, frf if o.fx_inversion == "fz_frf" else None,
                                outboard_mass_kg=o.outboard_mass_kg, min_gain=o.rim_min_gain,
                                pad_s=o.rim_pad_s)
        mu = friction_use(fx_c, fz_c, o.friction_min_wheel_load_n)
    else:
        fx_c, mu = nan, nan
    derived.update(fz_contact_fl_n=fz_c, fx_contact_fl_n=fx_c, friction_use_fl=mu)
    m["friction_use_fl_mean"] = _window_mean(t, mu, *mfdd_win)
    if all(math.isfinite(x) for x in mfdd_win):
        seg = mu[window(t, *mfdd_win)]
        if seg.size >= 20 and np.isfinite(seg).all():
            m["friction_use_fl_max"] = float(np.convolve(seg, np.ones(20) / 20, "valid").max())
    lo, hi = o.wheel_load_band_low_hz, o.wheel_load_band_high_hz
    for label, x in (("rim", fz_rim), ("contact", fz_c)):
        st = wheel_load_stats(t, x, t_from, t_to, lo, hi)
        m[f"fz_{label}_fl_mean_n"] = st.mean_n
        m[f"fz_{label}_fl_std_n"] = st.std_n
        m[f"fz_{label}_fl_cv"] = st.cv
        m[f"fz_{label}_fl_share_20_30hz"] = st.band_share
    return name
