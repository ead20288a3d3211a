"""What a campaign's runs know together: the Correvit's factor per test day, its latency, the
tire's peak slip and the lag's symmetry.

Each run is processed alone (:func:`brake_campaign.process.process_run`): its own 5 m factor,
its own estimate of the Correvit's latency (not applied: one run's estimate scatters by
milliseconds), and the budgets of :mod:`brake_campaign.process.budget.steps`. Some things
belong to more than one run and are better known from all of them:

* the **calibration factor** belongs to the mounted sensor, one per test day, at a given height
  above the road: the runs share the factor at the travels' zero, ``k (1 − c h_gap)``
  (``calibration_factor_static``; :mod:`brake_campaign.process.speed.body_height`), and each run
  uses the day's, brought back to its own height over the gap. The day's factor
  is the random-effects weighted mean (DerSimonian-Laird) of its runs' factors, weights
  ``1 / (u_i² + τ²)`` with ``u_i`` the run's own random uncertainty (edges, the Correvit's noise
  over the gap; the gap's tape is common to the day and stays in every run's budget) and
  ``τ²`` the between-run variance the factors show beyond theirs. A run whose own factor lies
  more than :data:`DEVIATION_LIMIT_U` standard uncertainties from the mean of the others is
  flagged (``k_deviates_from_day``) and left out of the mean. For every run of the day the
  factor then carries ``sqrt(u_day² + τ²)``. A day whose remaining runs disagree beyond
  their uncertainties (the chi-square test of homogeneity at :data:`HOMOGENEITY_P`: the scale
  is not the mounting's alone) keeps each run's own factor, and so does every run of a day with
  fewer than :data:`MIN_POOLED` usable runs (``correvit_calibration`` says ``run`` there);
* the tire's **peak slip** per wheel and strategy and the **lag's symmetry** belong to the
  campaign's tire (:mod:`brake_campaign.process.forces.campaign`);
* the **latency** is fixed for a vehicle set-up: the campaign's estimate is the weighted mean of
  its runs', its uncertainty the mean's, inflated by the Birge ratio where the runs scatter
  more than their uncertainties say; runs more than 4 standard uncertainties (or 4 times the
  runs' robust spread, whichever is larger) off their median are left out.
  A height sensitivity off the data sheet's moves every run's estimate alike (by
  ``∂L/∂ln c``, about 20 ms per unit, i.e. 1 ms for 5 %), which no pooling removes: the budgets'
  height group carries it together with the height correction's own path, the two partly
  cancelling.

The responses are corrected exactly as the processing would have computed them with that factor
and latency (the speed profile is linear in the factor; a latency ``L`` moves the start of the
integrals, ``δs = −v0 L``, ``δVI = −v0² L``, ``δt_d = −L``; the levers of
:mod:`brake_campaign.process.forces.levers` are computed again from the corrected distances,
speeds and times), and their budgets completed with the
pooled factor's and latency's uncertainties (:func:`brake_campaign.process.budget.uncertainty
.pooled_total`).

A pure function of the runs table: a run's pooled result depends on every run of its day (the
factor) and of its campaign (the latency), so it is recomputed whenever the campaign's table is
(:func:`brake_campaign.pipeline.campaign.run_campaign`, the nightly's tables step, which is
redone when any run of the campaign changed).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.special import gammaincc  # chi2.sf without importing scipy.stats (0.3 s)

from brake_campaign.errors import ProcessingError
from brake_campaign.process import qc
from brake_campaign.process.budget.uncertainty import GROUPS, RESPONSES, height_group, pooled_total
from brake_campaign.process.forces.campaign import lag_symmetry_columns, pooled_peak_columns
from brake_campaign.process.forces.levers import lever_columns

#: a run's own factor this many standard uncertainties off its day's is flagged
DEVIATION_LIMIT_U = 3.0
#: a latency estimate this many standard uncertainties off the campaign's is left out
LATENCY_OUTLIER_U = 4.0
#: fewest usable runs a test day's factor is pooled from
MIN_POOLED = 2
#: a day whose runs' factors disagree beyond their uncertainties at this significance (the
#: chi-square test of their homogeneity) keeps each run's own factor
HOMOGENEITY_P = 0.01


def _num(frame: pd.DataFrame, column: str) -> np.ndarray:
    if column not in frame.columns:
        return np.full(len(frame), np.nan)
    return np.array(pd.to_numeric(frame[column], errors="coerce"), dtype=np.float64)


def _text(frame: pd.DataFrame, column: str, default: str) -> np.ndarray:
    """A text column as str (missing values as ``default``)."""
    if column not in frame.columns:
        return np.full(len(frame), default, dtype=object)
    return np.array([v if isinstance(v, str) and v else default for v in frame[column]],
                    dtype=object)


def _usable(runs: pd.DataFrame) -> np.ndarray:
    ok = np.ones(len(runs), dtype=bool)
    for col, good in (("process_status", "ok"), ("ingest_status", "ok")):
        if col in runs.columns:
            ok &= _text(runs, col, "") == good
    if "qc_status" in runs.columns:
        ok &= _text(runs, "qc_status", "") != "fail"
    return ok


def random_effects_mean(x: np.ndarray, u: np.ndarray) -> tuple[float, float, float]:
    """DerSimonian-Laird mean of ``x`` with standard uncertainties ``u``: mean, its standard
    uncertainty and the between-item standard deviation ``τ``."""
    w = 1.0 / u**2
    mean_fixed = float(np.sum(w * x) / np.sum(w))
    n = x.size
    q = float(np.sum(w * (x - mean_fixed) ** 2))
    denom = float(np.sum(w) - np.sum(w**2) / np.sum(w))
    tau2 = max(0.0, (q - (n - 1)) / denom) if n > 1 and denom > 0 else 0.0
    ws = 1.0 / (u**2 + tau2)
    return float(np.sum(ws * x) / np.sum(ws)), float(1.0 / math.sqrt(np.sum(ws))), \
        math.sqrt(tau2)


def pooled_latency(latency_s: np.ndarray, u_s: np.ndarray
                   ) -> tuple[float, float, np.ndarray]:
    """The campaign's latency [s], its standard uncertainty [s] and the weights of the runs
    (normalised; 0 for the runs left out)."""
    ok = np.isfinite(latency_s) & np.isfinite(u_s) & (u_s > 0)
    weights = np.zeros(latency_s.size)
    if not ok.any():
        return math.nan, math.nan, weights
    if ok.sum() >= 3:       # outliers against the median and the runs' own spread
        centre = float(np.median(latency_s[ok]))
        spread = 1.4826 * float(np.median(np.abs(latency_s[ok] - centre)))
        limit = LATENCY_OUTLIER_U * np.maximum(np.where(ok, u_s, 1.0), spread)
        keep = ok & (np.abs(latency_s - centre) <= limit)
        if keep.sum() >= 2:
            ok = keep
    x, u = latency_s[ok], u_s[ok]
    w = 1.0 / u**2
    mean = float(np.sum(w * x) / np.sum(w))
    u_mean = 1.0 / math.sqrt(float(np.sum(w)))
    if x.size > 1:
        birge = math.sqrt(float(np.sum(w * (x - mean) ** 2)) / (x.size - 1))
        u_mean *= max(1.0, birge)
    weights[ok] = w / np.sum(w)
    return mean, u_mean, weights


def _day_factors(k: np.ndarray, u: np.ndarray, usable: np.ndarray
                 ) -> tuple[float, float, np.ndarray]:
    """A day's pooled factor, its relative uncertainty for any of its runs
    (``sqrt(u_day² + τ²) / k_day``) and every run's deviation from the mean of the others in
    standard uncertainties of the difference (NaN where not tested)."""
    sigma = k * u
    deviation = np.full(k.size, np.nan)
    idx = np.flatnonzero(usable & np.isfinite(k) & np.isfinite(sigma) & (sigma > 0))
    if idx.size < MIN_POOLED:
        return math.nan, math.nan, deviation
    for i in idx:
        others = idx[idx != i]
        m, um, tau = random_effects_mean(k[others], sigma[others])
        deviation[i] = (k[i] - m) / math.sqrt(sigma[i] ** 2 + um**2 + tau**2)
    keep = idx[np.abs(deviation[idx]) <= DEVIATION_LIMIT_U]
    if keep.size < MIN_POOLED:
        return math.nan, math.nan, deviation
    w = 1.0 / sigma[keep] ** 2
    fixed = float(np.sum(w * k[keep]) / np.sum(w))
    q = float(np.sum(w * (k[keep] - fixed) ** 2))
    if gammaincc((keep.size - 1) / 2, q / 2) < HOMOGENEITY_P:  # chi2.sf(q, keep.size - 1)
        return math.nan, math.nan, deviation    # the runs disagree: the scale is not the day's
    m, um, tau = random_effects_mean(k[keep], sigma[keep])
    return m, math.hypot(um, tau) / m, deviation


def pool_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs table with the pooled factor and latency applied (module docstring).

    Rows whose processing did not run, or which say ``correvit_calibration = run`` and
    ``correvit_latency_mode = none``, are returned as they are, and so are VBOX-only runs
    (``distance_source = vbox``); so is a table without the processing's columns. Raises
    :class:`~brake_campaign.errors.ProcessingError` for a table pooled already (the
    corrections are not idempotent).
    """
    if "calibration_factor" not in runs.columns or runs.empty:
        return runs
    if "calibration_factor_used" in runs.columns and \
            pd.to_numeric(runs["calibration_factor_used"], errors="coerce").notna().any():
        raise ProcessingError("pool_runs takes the runs' own results (the processing's "
                              "outcomes); this table is pooled already (calibration_factor_"
                              "used is set): pooling it again would correct it twice")
    out = runs.copy()
    n = len(out)
    # a VBOX-only run has no Correvit to pool: its row stays as its processing left it
    own = _text(out, "distance_source", "") == "vbox"
    kept = out.loc[own].copy()
    usable = _usable(out) & ~own
    cal_mode = _text(out, "correvit_calibration", "run")
    lat_mode = _text(out, "correvit_latency_mode", "none")
    k_run = _num(out, "calibration_factor")
    u_run = _num(out, "calibration_factor_u_rel")
    # the factor at the travels' zero is the mounting's: pool that, map back per run
    k_static = _num(out, "calibration_factor_static")
    k_static = np.where(np.isfinite(k_static), k_static, k_run)
    to_run = k_run / k_static
    k_used, u_used = k_run.copy(), np.full(n, np.nan)
    k_day, u_day, dev = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    pooled = np.zeros(n, dtype=bool)
    days = _text(out, "test_day", "")
    for day in np.unique(days):
        rows = np.flatnonzero((days == day) & (cal_mode == "test_day"))
        if rows.size == 0:
            continue
        m, u_rel, d = _day_factors(k_static[rows], u_run[rows], usable[rows])
        dev[rows] = d
        if not math.isfinite(m):
            continue
        k_day[rows], u_day[rows] = m, u_rel
        take = rows[np.isfinite(k_run[rows])]
        k_used[take], u_used[take], pooled[take] = m * to_run[take], u_rel, True
    lat_rows = lat_mode == "campaign"
    lat, lat_u, weights = pooled_latency(np.where(lat_rows & usable,
                                                  _num(out, "correvit_latency_run_s"), np.nan),
                                         _num(out, "correvit_latency_run_u_s"))
    dl_dc = float(np.sum(weights * np.nan_to_num(_num(out, "correvit_latency_run_dlnc_s"))))
    shift = np.where(lat_rows & np.isfinite(lat), lat, 0.0)
    shift_u = np.where(lat_rows & np.isfinite(lat_u), lat_u, 0.0)
    _correct(out, np.where(np.isfinite(k_used / k_run), k_used / k_run, 1.0), shift)
    _complete_budgets(out, pooled, u_used, shift_u, lat_rows & np.isfinite(lat), dl_dc)
    out["calibration_factor_day"] = k_day
    out["calibration_factor_day_u_rel"] = u_day
    out["calibration_factor_deviation_u"] = dev
    out["calibration_factor_used"] = np.where(np.isfinite(k_run), k_used, np.nan)
    out["correvit_calibration"] = np.where(pooled, "test_day",
                                           np.where(np.isfinite(k_run), "run", cal_mode))
    out["correvit_latency_s"] = np.where(lat_rows, lat, 0.0)
    out["correvit_latency_u_s"] = np.where(lat_rows, lat_u, 0.0)
    out["correvit_latency_dlnc_s"] = np.where(lat_rows, dl_dc, 0.0)
    _flag_deviations(out, dev)
    if own.any():
        out.loc[own, kept.columns] = kept
    # the levers again, from the pooled distances and times; the tire's pooled figures
    return lag_symmetry_columns(pooled_peak_columns(lever_columns(out)))


def _correct(out: pd.DataFrame, ratio: np.ndarray, latency_s: np.ndarray) -> None:
    """Scale the speed profile by ``ratio`` (v0 too where it is the Correvit's) and move the
    start of the integrals by the latency, in place."""
    v0 = _num(out, "initial_speed_mps")
    s, vi = _num(out, "braking_distance_m"), _num(out, "velocity_integral_m2ps")
    s_c = _num(out, "braking_distance_corrected_m")
    v_nom = v0 * np.sqrt(s_c / s)
    t_d, t_stop = _num(out, "delay_to_deceleration_s"), _num(out, "stopping_time_s")
    s_on, v_on = _num(out, "braking_distance_onset_m"), _num(out, "speed_at_onset_mps")
    v0_scaled = v0 * np.where(_v0_from_correvit(out), ratio, 1.0)
    v_on_new = v_on + (v0_scaled - v0)
    s_new = ratio * s - v0_scaled * latency_s
    vi_new = ratio**2 * vi - v0_scaled**2 * latency_s
    td_new = t_d - latency_s
    r_n = v_nom / v0_scaled
    out["initial_speed_mps"] = v0_scaled
    out["initial_speed_kmh"] = v0_scaled * 3.6
    out["braking_distance_m"] = s_new
    out["velocity_integral_m2ps"] = vi_new
    out["delay_to_deceleration_s"] = td_new
    out["stopping_time_s"] = t_stop - latency_s
    if "stopping_time_onset_s" in out.columns:    # the onset is the pressure's: not moved
        out["stopping_time_onset_s"] = _num(out, "stopping_time_onset_s") - latency_s
    out["mean_deceleration_mps2"] = v0_scaled / (t_stop - latency_s)
    out["mfdd_mps2"] = ratio * _num(out, "mfdd_mps2")
    out["braking_distance_corrected_m"] = s_new * r_n**2
    out["braking_distance_corrected_delay_m"] = (v_nom * td_new
                                                 + (s_new - v0_scaled * td_new) * r_n**2)
    out["velocity_integral_corrected_m2ps"] = (v_nom**2 * td_new
                                               + (vi_new - v0_scaled**2 * td_new) * r_n**3)
    if "braking_distance_onset_m" in out.columns:
        s_on_new = ratio * s_on - v_on_new * latency_s
        out["braking_distance_onset_m"] = s_on_new
        out["speed_at_onset_mps"] = v_on_new
        out["braking_distance_onset_corrected_m"] = s_on_new * (v_nom / v_on_new) ** 2


def _v0_from_correvit(out: pd.DataFrame) -> np.ndarray:
    """Rows whose v0 is the Correvit's (its budget's sensitivity says so: with the light
    barrier's v0 the corrected distance grows with the factor)."""
    sens = _num(out, "braking_distance_corrected_calibration_sensitivity_m")
    return np.isfinite(sens) & (sens < 0)


def _complete_budgets(out: pd.DataFrame, pooled: np.ndarray, u_factor: np.ndarray,
                      latency_u: np.ndarray, latency_rows: np.ndarray,
                      latency_per_height_s: float) -> None:
    """The budgets with the pooled factor and latency, in place: the height group with the
    latency's path (:func:`brake_campaign.process.budget.uncertainty.height_group`)."""
    v0 = _num(out, "initial_speed_mps")
    r_n = np.sqrt(_num(out, "braking_distance_corrected_m") / _num(out, "braking_distance_m"))
    start = {"braking_distance": v0, "braking_distance_corrected": v0 * r_n**2,
             "velocity_integral_corrected": (v0 * r_n) ** 2, "mfdd": np.zeros(len(out))}
    for name, unit in RESPONSES.items():
        cols = {g: f"{name}_u_{g}_{unit}" for g in GROUPS}
        if not all(c in out.columns for c in cols.values()):
            continue
        groups = {g: _num(out, c) for g, c in cols.items()}
        sens = _num(out, f"{name}_calibration_sensitivity_{unit}")
        edge_pooled = _num(out, f"{name}_u_edge_pooled_{unit}")
        effect = _num(out, f"{name}_height_correction_{unit}")
        height_u = _num(out, "correvit_height_u_rel")
        for i in range(len(out)):
            g_i = {g: float(v[i]) for g, v in groups.items()}
            if not math.isfinite(g_i["noise"]):
                continue
            if latency_rows[i]:
                g_i["latency"] = abs(float(start[name][i])) * float(latency_u[i])
                if math.isfinite(effect[i]) and math.isfinite(height_u[i]):
                    g_i["height"] = height_group(float(effect[i]), -float(start[name][i]),
                                                 latency_per_height_s, float(height_u[i]))
            if pooled[i]:
                g_i = pooled_total(g_i, float(sens[i]), float(edge_pooled[i]),
                                   float(u_factor[i]))
            for g in GROUPS:
                groups[g][i] = g_i[g]
        for g, c in cols.items():
            out[c] = groups[g]
        total = np.sqrt(sum(groups[g] ** 2 for g in GROUPS))
        out[f"{name}_uncertainty_{unit}"] = total
    if "braking_distance_u_sampling_m" in out.columns:
        out["braking_distance_u_sampling_m"] = np.hypot(
            _num(out, "braking_distance_u_noise_m"), _num(out, "braking_distance_u_standstill_m"))


def _flag_deviations(out: pd.DataFrame, deviation: np.ndarray) -> None:
    """A QC warning on every run whose own factor lies off its day's, in place."""
    if "qc_flags" not in out.columns:
        return
    flags = out["qc_flags"].fillna("").astype(str).to_list()
    changed = False
    for i, d in enumerate(deviation):
        if math.isfinite(d) and abs(d) > DEVIATION_LIMIT_U:
            line = qc.flag("k_deviates_from_day",
                           f"the run's own factor lies {d:+.1f} standard uncertainties off "
                           "the mean of its test day's other runs (left out of the day's "
                           "factor)")
            flags[i] = "\n".join(f for f in (flags[i], line) if f)
            changed = True
    if changed:
        out["qc_flags"] = flags
        out["qc_status"] = [qc.qc_status(f.split("\n")) if f else "ok" for f in flags]
