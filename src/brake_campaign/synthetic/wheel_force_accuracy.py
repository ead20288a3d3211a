"""The wheel-force analysis measured against a simulated campaign's ground truth.

:func:`wheel_force_errors` processes every run of a simulated campaign again from its warehouse
signals, with a known CAN latency added to the wheel speeds (to the simulated CAN's own, which
the truth table states when the sensors are realistic), and lines the results up with the
simulator's truth; the campaign's pooled figures (the peak slip per wheel and strategy, the
lag's symmetry) come from the processing's pooling of those runs. Used by the slow accuracy
tests and ``benchmarks/accuracy_wheel_load.py``. Errors are estimate minus truth (relative
where named ``_rel``); a figure named ``covered_*`` is 1 where the stated interval holds the
truth, 0 where not (NaN where none is stated):

* ``fz_dyn_rel``: RMS error of the 0.5-20 Hz part of each wheel's load over the RMS of that
  part, MFDD window; ``fz_abs_std_rel``: the ABS band's (3-8 Hz) std of each wheel's load, the
  load transfer low-passed at the pitch mode removed, against the same of the true load
  (``fz_abs_std_instantaneous_rel``: with the instantaneous transfer removed instead, as
  before);
* ``steady_sum_rel``: the four mean loads in steady driving against m g (Σ F_z);
* ``anti_roll_front_rel``: the front anti-roll rate estimated from the rim against the drawn;
* ``bf_front_rel`` / ``bf_rear_rel``: the brake factors against the ones the wheels had over
  the calibration's window (the ABS phase at the front, the MFDD window at the rear; the pads'
  friction with the disc's temperature), ``covered_bf_*`` within 1.96 u;
* ``fb_rel``: each wheel's mean braking force in the MFDD window against the true one;
  ``sum_fb_rel``: Σ F_B against the true sum; ``force_balance_rel``: against m a + drag (0 by
  construction where the rear factor comes from the balance);
* ``mu_max_rel``, ``covered_mu_max``: the fitted peak and its 95 % interval against the tire's
  curve at the wheel's load; ``slip_opt_abs``, ``covered_slip_opt`` (an open end counts as
  unbounded), ``slip_opt_open`` (1 where the interval is open on a side);
* ``slip_opt_pooled_abs``, ``covered_slip_opt_pooled``: per wheel and strategy, the pooled peak
  slip against the mean of its runs' true ones;
* ``lag_rise_err_s``, ``lag_fall_err_s``: the Fz -> F_B lags at FL against the tire's;
  ``covered_lag_*_profile`` (the profile's 95 % interval), ``covered_lag_*_u`` (within 1.96
  of the stated u: the profile's, or the block bootstrap's where larger; NaN where the lag is
  a bound only); ``lag_asymmetry_p`` the campaign's p of rise = fall and
  ``lag_asymmetry_true_s`` the truth's rise − fall;
* ``dlc_steady_abs``: each wheel's dynamic load coefficient in steady driving against the same
  of the true contact-patch load, ``dlc_steady_true``;
* ``can_latency_err_s``: the latency estimate against the true one (:func:`true_can_latency_s`).
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign.campaign.config import load_campaign_config
from brake_campaign.campaign.vehicle import VehicleConfig, default_vehicle
from brake_campaign.process import ProcessOptions, process_run
from brake_campaign.process._signal import lowpass
from brake_campaign.process.forces.campaign import lag_symmetry_columns, pooled_peak_columns
from brake_campaign.process.forces.load_dynamics import (
    band_std,
    body_pitch_frequency_hz,
    load_dynamics_rows,
    load_transfer_n,
)
from brake_campaign.synthetic.physical.campaign import read_true_signals, read_truth
from brake_campaign.warehouse import open_warehouse

WHEELS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
#: the goals, as bounds on the absolute figures (issue 15's; the pads' 3 %)
GOALS: dict[str, float] = {
    "fz_dyn_rel": 0.25, "steady_sum_rel": 0.02, "mu_max_rel": 0.05, "slip_opt_abs": 0.02,
    "lag_rise_err_s": 1e-3, "lag_fall_err_s": 1e-3, "force_balance_rel": 0.05,
    "can_latency_err_s": 1e-3, "bf_front_rel": 0.03, "bf_rear_rel": 0.03,
}
#: the coverage a stated 95 % interval should reach where the quantity is identifiable
COVERAGE_GOAL = (0.90, 0.99)


def true_can_latency_s(truth: pd.Series, added_s: float) -> float:
    """The wheel speeds' true latency [s]: the one added here plus the simulated world's own
    (the realistic CAN's fixed latency and the mean of its uniform jitter; none when the
    sensors are ideal)."""
    own = float(truth.get("sensor_can_latency_s", 0.0))
    jitter = float(truth.get("sensor_can_jitter_s", 0.0))
    return added_s + (own if np.isfinite(own) else 0.0) \
        + (jitter / 2 if np.isfinite(jitter) else 0.0)


def _covered(truth: float, lo: float, hi: float) -> float:
    """1 where ``[lo, hi]`` holds ``truth`` (a NaN end is open), NaN where neither is given."""
    if not (math.isfinite(truth)) or (not math.isfinite(lo) and not math.isfinite(hi)):
        return math.nan
    return float((not math.isfinite(lo) or truth >= lo) and (not math.isfinite(hi)
                                                              or truth <= hi))


def _within(err: float, u: float, k: float = 1.96) -> float:
    return float(abs(err) <= k * u) if math.isfinite(err) and math.isfinite(u) and u > 0 \
        else math.nan


def _weighted(x: np.ndarray, weight: np.ndarray, sel: np.ndarray) -> float:
    w = np.asarray(weight)[sel]
    return float(np.sum(np.asarray(x)[sel] * w) / np.sum(w)) if np.sum(w) > 0 else math.nan


def run_errors(frame: pd.DataFrame, truth: pd.Series, true_signals: pd.DataFrame,
               latency_s: float, options: ProcessOptions | None = None,
               vehicle: VehicleConfig | None = None, track_heading_deg: float = 0.0
               ) -> tuple[dict[str, list[float]], dict]:
    """The figures of one run (module docstring) and its processed metrics; ``frame`` its
    warehouse signals with ``time_s`` as a column, ``truth`` its row of the truth table (named
    by the run id), whose weather at the run start the processing gets."""
    veh = vehicle or default_vehicle()
    t = frame["time_s"].to_numpy()
    frame = frame.copy()
    for w in WHEELS:
        col = f"speed_wheel_{w}_mps"
        x = frame[col].to_numpy(dtype=float)
        ok = np.isfinite(x)
        frame[col] = np.interp(t - latency_s, t[ok], x[ok])
    row = {"run_id": truth.name, "strategy": truth["strategy"], "gear": truth["gear"],
           "slope_pct": truth["slope_pct"]}
    weather = {k: truth.get(k) for k in ("wind_speed_mps", "wind_dir_deg", "air_temp_degc",
                                         "air_pressure_hpa", "rel_humidity_pct")}
    r = process_run(frame, reflector_gap_m=float(truth["reflector_gap_m"]),
                    nominal_speed_mps=100 / 3.6, runsheet_row=row, weather=weather,
                    held_constant={}, track_heading_deg=track_heading_deg, options=options,
                    vehicle=veh)
    d = r.derived
    m = {k: float(v) if isinstance(v, int | float) else np.nan for k, v in r.metrics.items()}
    ev = {e["kind"]: e["time_s"] for e in r.events}
    sel = (t >= ev.get("mfdd_start", np.nan)) & (t <= ev.get("mfdd_end", np.nan))
    fs = 1.0 / float(np.median(np.diff(t)))
    v = true_signals["speed_mps"].to_numpy()
    v0 = float(truth["initial_speed_mps"])
    out: dict[str, list[float]] = {k: [] for k in (
        "fz_dyn_rel", "fz_abs_std_rel", "fz_abs_std_instantaneous_rel", "mu_max_rel",
        "covered_mu_max", "slip_opt_abs", "covered_slip_opt", "slip_opt_open", "fb_rel")}
    # the load transfer as the body passes it on, from the true deceleration
    passed = lowpass(-true_signals["a_x_mps2"].to_numpy(), fs, body_pitch_frequency_hz(veh))
    for k, w in enumerate(WHEELS):
        est = d[f"fz_{w}_n"].to_numpy()[sel]
        ref = true_signals[f"fz_contact_{w}_n"].to_numpy()[sel]
        out["fz_dyn_rel"].append(band_std(est - ref, fs, 0.5, 20) / band_std(ref, fs, 0.5, 20))
        transfer = load_transfer_n(passed[sel], mass_kg=veh.mass_kg, cg_height_m=veh.cg_height_m,
                                   wheelbase_m=veh.wheelbase_m, front=k < 2)
        instantaneous = load_transfer_n(-true_signals["a_x_mps2"].to_numpy()[sel],
                                        mass_kg=veh.mass_kg, cg_height_m=veh.cg_height_m,
                                        wheelbase_m=veh.wheelbase_m, front=k < 2)
        rows = load_dynamics_rows(np.vstack((est - transfer, ref - transfer,
                                             est - instantaneous)), fs, np.ones(3))
        out["fz_abs_std_rel"].append(rows[0].band_std_n["abs"] / rows[1].band_std_n["abs"] - 1)
        out["fz_abs_std_instantaneous_rel"].append(rows[2].band_std_n["abs"]
                                                   / rows[1].band_std_n["abs"] - 1)
        mu_true, lam_true = float(truth[f"mu_max_{w}"]), float(truth[f"slip_opt_{w}"])
        out["mu_max_rel"].append(m[f"mu_max_{w}"] / mu_true - 1)
        out["covered_mu_max"].append(_covered(mu_true, m[f"mu_max_lo_{w}"], m[f"mu_max_hi_{w}"]))
        out["slip_opt_abs"].append(m[f"slip_opt_{w}"] - lam_true)
        lo, hi = m[f"slip_opt_lo_{w}"], m[f"slip_opt_hi_{w}"]
        out["covered_slip_opt"].append(_covered(lam_true, lo, hi))
        out["slip_opt_open"].append(float(not (math.isfinite(lo) and math.isfinite(hi))))
        fb_est = d[f"fb_{w}_n"].to_numpy()[sel]
        fb_true = true_signals[f"fx_contact_{w}_n"].to_numpy()[sel]
        out["fb_rel"].append(float(np.nanmean(fb_est) / np.mean(fb_true) - 1))
    fb_sum = sum(d[f"fb_{w}_n"].to_numpy()[sel] for w in WHEELS)
    fx_sum = sum(true_signals[f"fx_contact_{w}_n"].to_numpy()[sel] for w in WHEELS)
    out["sum_fb_rel"] = [float(np.nanmean(fb_sum) / np.mean(fx_sum) - 1)]
    # brake factors against those the wheels had over the calibration's windows
    o = options or ProcessOptions()
    abs_win = ((t > float(truth["t_brake_onset_s"]) + o.abs_settle_s)
               & (v <= o.mu_fit_speed_high_fraction * v0)
               & (v >= o.mu_fit_speed_low_fraction * v0))
    p = {w: frame[f"p_wbc_{w}_bar"].to_numpy() for w in WHEELS}
    k_front = _weighted(true_signals["brake_factor_fl_nmpbar"].to_numpy(), p["fl"], abs_win)
    k_rear = _weighted(0.5 * (true_signals["brake_factor_rl_nmpbar"].to_numpy()
                              + true_signals["brake_factor_rr_nmpbar"].to_numpy()),
                       p["rl"] + p["rr"], sel)
    for axle, k_true in (("front", k_front), ("rear", k_rear)):
        err = m[f"brake_factor_{axle}_nmpbar"] / k_true - 1
        out[f"bf_{axle}_rel"] = [err]
        out[f"covered_bf_{axle}"] = [_within(err * k_true, m[f"brake_factor_{axle}_u_nmpbar"])]
    k_arb = float(truth.get("anti_roll_rate_front_npm", np.nan))
    est_arb = m.get("anti_roll_rate_front_npm", np.nan)
    out["anti_roll_front_rel"] = [est_arb / k_arb - 1 if k_arb > 0 else np.nan]
    out["covered_anti_roll_front"] = [_within(est_arb - k_arb,
                                              m.get("anti_roll_rate_front_u_npm", np.nan))]
    # the steady-driving DLC (0.5-20 Hz std over the static load) before the true trigger
    steady = (t >= truth["t_trigger_s"] - o.steady_window_s) & (t < truth["t_trigger_s"])
    true_steady = np.vstack([true_signals[f"fz_contact_{w}_n"].to_numpy()[steady]
                             for w in WHEELS])
    dyn = load_dynamics_rows(true_steady, fs, true_steady.mean(axis=1))
    out["dlc_steady_true"] = [x.dlc for x in dyn]
    out["dlc_steady_abs"] = [m[f"fz_{w}_dlc_steady"] - x.dlc
                             for w, x in zip(WHEELS, dyn, strict=True)]
    out["steady_sum_rel"] = [m["fz_sum_steady_rel"]]
    out["force_balance_rel"] = [m["braking_force_balance_rel"]]
    for dname in ("rise", "fall"):
        true_lag = float(truth[f"fz_to_fb_lag_{dname}_true_s"])
        err = m[f"fz_to_fb_lag_{dname}_s"] - true_lag
        out[f"lag_{dname}_err_s"] = [err]
        out[f"lag_{dname}_s"] = [m[f"fz_to_fb_lag_{dname}_s"]]
        out[f"lag_{dname}_u_s"] = [m[f"fz_to_fb_lag_{dname}_u_s"]]
        out[f"covered_lag_{dname}_profile"] = [_covered(true_lag, m[f"fz_to_fb_lag_{dname}_lo_s"],
                                                        m[f"fz_to_fb_lag_{dname}_hi_s"])]
        out[f"covered_lag_{dname}_u"] = [_within(err, m[f"fz_to_fb_lag_{dname}_u_s"])]
    out["can_latency_err_s"] = [m["can_latency_s"] - true_can_latency_s(truth, latency_s)]
    metrics = {**r.metrics, "run_id": truth.name, "strategy": truth["strategy"]}
    return out, metrics


def wheel_force_errors(campaigns_dir: str | PathLike[str], warehouse: str | PathLike[str],
                       campaign_id: str, *, latency_s: float = 0.005,
                       options: ProcessOptions | None = None,
                       vehicle: VehicleConfig | None = None) -> dict[str, list[float]]:
    """Every run's figures (:func:`run_errors`), pooled per figure over runs and wheels, and
    the campaign's pooled ones (module docstring)."""
    wh = open_warehouse(warehouse)
    truth = read_truth(Path(campaigns_dir), campaign_id).set_index("run_id")
    heading = load_campaign_config(Path(campaigns_dir) / campaign_id / "campaign.toml"
                                   ).track_heading_deg
    pooled: dict[str, list[float]] = {}
    rows = []
    for run_id, tr in truth.iterrows():
        sig = wh.signals(str(run_id), campaign_id=campaign_id).reset_index()
        ts = read_true_signals(Path(campaigns_dir), campaign_id, str(run_id))
        figures, metrics = run_errors(sig, tr, ts, latency_s, options, vehicle, heading)
        rows.append(metrics)
        for k, v in figures.items():
            pooled.setdefault(k, []).extend(v)
    table = lag_symmetry_columns(pooled_peak_columns(pd.DataFrame(rows)))
    pooled["lag_asymmetry_p"] = [float(table["fz_to_fb_lag_asymmetry_p"].iloc[0])]
    pooled["lag_asymmetry_s"] = [float(table["fz_to_fb_lag_asymmetry_s"].iloc[0])]
    pooled["lag_asymmetry_true_s"] = [float(np.mean(truth["fz_to_fb_lag_rise_true_s"]
                                                    - truth["fz_to_fb_lag_fall_true_s"]))]
    for k in ("slip_opt_pooled_abs", "covered_slip_opt_pooled", "slip_opt_pooled_open"):
        pooled[k] = []
    for strategy, group in table.groupby("strategy"):
        tr = truth[truth["strategy"] == strategy]
        for w in WHEELS:
            lam_true = float(tr[f"slip_opt_{w}"].mean())
            g = group.iloc[0]
            est, lo, hi = (float(g[f"slip_opt_pooled{k}_{w}"]) for k in ("", "_lo", "_hi"))
            pooled["slip_opt_pooled_abs"].append(est - lam_true)
            pooled["covered_slip_opt_pooled"].append(_covered(lam_true, lo, hi))
            pooled["slip_opt_pooled_open"].append(float(not (math.isfinite(lo)
                                                             and math.isfinite(hi))))
    return pooled


def summary(pooled: dict[str, list[float]]) -> pd.DataFrame:
    """Median and worst absolute figure per goal, and whether the worst meets it."""
    rows = []
    for k, goal in GOALS.items():
        a = np.abs(np.asarray(pooled.get(k, []), dtype=float))
        med = float(np.nanmedian(a)) if a.size else np.nan
        worst = float(np.nanmax(a)) if a.size else np.nan
        rows.append({"figure": k, "median_abs": med, "worst_abs": worst, "goal": goal,
                     "met": bool(worst <= goal)})
    return pd.DataFrame(rows)


def coverage(pooled: dict[str, list[float]]) -> pd.DataFrame:
    """Per stated interval: the share of runs (or wheels) whose interval holds the truth, and
    how many stated one."""
    rows = []
    for k, values in pooled.items():
        if not k.startswith("covered_"):
            continue
        a = np.asarray(values, dtype=float)
        ok = np.isfinite(a)
        rows.append({"interval": k.removeprefix("covered_"), "coverage": float(a[ok].mean())
                     if ok.any() else np.nan, "stated": int(ok.sum()), "of": int(a.size)})
    return pd.DataFrame(rows)
