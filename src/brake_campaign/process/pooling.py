"""What a campaign's runs know together: the Correvit's factor per test day, its latency and
height sensitivity, and the campaign-level QC findings.

Each run is processed alone (:func:`brake_campaign.process.process_run`): its own 5 m factor,
its own estimate of the Correvit's latency and height sensitivity (not applied: one run's
estimates scatter by milliseconds and by a few thousandths per metre), and the budgets of
:mod:`brake_campaign.process.budget.steps`. Some things belong to more than one run and are
better known from all of them:

* the **latency and the height sensitivity** are fixed for a vehicle set-up: the campaign's
  estimate is the generalised least-squares mean of its runs' joint estimates, inflated by the
  Birge ratio where the runs scatter (:mod:`brake_campaign.process.correvit_pool`). Where
  ``vehicle.toml`` gives a calibration of either, it is used with its uncertainty and the other
  is estimated given it; where the campaign cannot estimate the sensitivity (no suspension
  travels, the correction switched off), the speed is not corrected and the data sheet's bound
  over the run's height change is carried as an uncertainty (``correvit_height_source`` says
  which); a latency no run could estimate carries the search's prior range, never zero;
* the **calibration factor** belongs to the mounted sensor, one per test day, at a given height
  above the road: the runs share the factor at the travels' zero, ``k (1 − c h_gap)`` (with the
  campaign's ``c``; :mod:`brake_campaign.process.speed.body_height`), and each run uses the
  day's, brought back to its own height over the gap. The day's factor is the random-effects
  weighted mean (DerSimonian-Laird) of its runs' factors, weights ``1 / (u_i² + τ²)`` with
  ``u_i`` the run's own random uncertainty (edges, the Correvit's noise over the gap; the gap's
  tape is common to the day and stays in every run's budget) and ``τ²`` the between-run
  variance the factors show beyond theirs. A run whose own factor lies more than
  :data:`DEVIATION_LIMIT_U` standard uncertainties from the mean of the others is flagged
  (``k_deviates_from_day``) and left out of the mean. For every run of the day the factor then
  carries ``sqrt(u_day² + τ²)``. A day whose remaining runs disagree beyond their uncertainties
  (the chi-square test of homogeneity at :data:`HOMOGENEITY_P`: the scale is not the mounting's
  alone) keeps each run's own factor, and so does every run of a day with fewer than
  :data:`MIN_POOLED` usable runs (``correvit_calibration`` says ``run`` there);
* the tire's **peak slip** per wheel and strategy and the **lag's symmetry** belong to the
  campaign's tire (:mod:`brake_campaign.process.forces.campaign`);
* the **checks that catch a wrong model**: latency estimates at the search's bound in most
  runs, runs that scatter beyond their uncertainties, a calibration the campaign contradicts,
  taped stop positions that disagree with the distances (:mod:`brake_campaign.process
  .campaign_qc`; the findings name the cause they suggest and say how the intervals were
  widened).

The responses are corrected exactly as the processing would have computed them with that
factor, latency and sensitivity (the speed profile is linear in the factor; a latency ``L``
moves the start of the integrals, ``δs = −v0 L``, ``δVI = −v0² L``, ``δt_d = −L``; a change
``δc`` of the sensitivity adds ``δc E_R``, the response's change per unit sensitivity the run
computed; the levers of :mod:`brake_campaign.process.forces.levers` are computed again from
the corrected distances, speeds and times), and their budgets completed with the pooled
uncertainties
(:func:`brake_campaign.process.budget.uncertainty.latency_height_groups`, :func:`brake_campaign
.process.budget.uncertainty.pooled_total`), each split into what the runs share and what is
their own.

Where runs carry a taped stop position (the run sheet's optional ``stop_position_m``: the
braking distance from the trigger, taped to ±0.01 m), each run's distance is checked against
it (``stop_position_residual_m`` and its standard uncertainty), and with several runs the
campaign's braking scale ``stop_position_scale_rel`` (the weighted mean of ``(taped −
measured) / measured``) is estimated: a finding when it differs from 0 beyond its
uncertainty. The same check takes the GNSS distance of a VBOX beside the Correvit
(``gnss_distance_m`` from the Autobox's trigger, :mod:`brake_campaign.process.speed
.vbox_compare`; :data:`INDEPENDENT_DISTANCES`), and the VBOX's own estimates of the Correvit's
latency and height sensitivity against the GNSS speed (:mod:`brake_campaign.process.speed
.vbox_reference`) are combined with the accelerometer's.

A pure function of the runs table: a run's pooled result depends on every run of its day (the
factor) and of its campaign (the latency and sensitivity), so it is recomputed whenever the
campaign's table is (:func:`brake_campaign.pipeline.campaign.run_campaign`, the nightly's tables
step, which is redone when any run of the campaign changed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.special import gammaincc  # chi2.sf without importing scipy.stats (0.3 s)

from brake_campaign.errors import ProcessingError
from brake_campaign.process import qc
from brake_campaign.process.budget.uncertainty import (
    GROUPS,
    RESPONSES,
    latency_height_groups,
    pooled_total,
    shared_own,
)
from brake_campaign.process.campaign_qc import COLUMN as QC_COLUMN
from brake_campaign.process.campaign_qc import Finding, encode
from brake_campaign.process.correvit_pool import (
    BIRGE_LIMIT,
    JointEstimate,
    given_height,
    given_latency,
    pool_joint,
    with_model_error,
)
from brake_campaign.process.forces.campaign import lag_symmetry_columns, pooled_peak_columns
from brake_campaign.process.forces.levers import lever_columns
from brake_campaign.process.random_effects import random_effects_mean
from brake_campaign.process.speed.vbox_compare import COVERAGE_FACTOR
from brake_campaign.process.speed.vbox_reference import reference_from_runs

#: a run's own factor this many standard uncertainties off its day's is flagged
DEVIATION_LIMIT_U = 3.0
#: fewest usable runs a test day's factor is pooled from
MIN_POOLED = 2
#: a day whose runs' factors disagree beyond their uncertainties at this significance (the
#: chi-square test of their homogeneity) keeps each run's own factor
HOMOGENEITY_P = 0.01
#: the share of runs whose latency at the search's bound makes a finding
AT_BOUND_SHARE = 0.5
#: the taped stop position's standard uncertainty [m] (the contract: ±0.01 m, read as uniform)
STOP_POSITION_U_M = 0.01 / math.sqrt(3.0)
#: independent distances from the trigger to standstill a run may carry: column stem ->
#: what they are (the run sheet's taped stop; a VBOX beside the Correvit, once its distance
#: is a column of the runs table)
INDEPENDENT_DISTANCES: dict[str, tuple[str, str, str]] = {
    "stop_position": ("stop_position_m", "", "taped stop position"),
    "gnss": ("gnss_distance_m", "gnss_distance_u_m", "VBOX GNSS distance"),
}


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
    """The runs table with the pooled factor, latency and height sensitivity applied and the
    campaign's QC findings (module docstring).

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
    findings: list[Finding] = []
    lat_rows = (_text(out, "correvit_latency_mode", "none") == "campaign") & ~own
    inst = _instrument(out, usable & lat_rows, findings)
    c_applied = np.nan_to_num(_num(out, "correvit_height_per_m_applied"))
    c_final = np.where(lat_rows, inst.height_per_m, c_applied)
    # the factor at the travels' zero, with the campaign's sensitivity
    cal_mode = _text(out, "correvit_calibration", "run")
    k_run = _num(out, "calibration_factor")
    u_run = _num(out, "calibration_factor_u_rel")
    h_gap = np.nan_to_num(_num(out, "correvit_height_gap_m"))
    k_static = np.where(np.isfinite(k_run), k_run * (1.0 - c_final * h_gap), np.nan)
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
            if np.isfinite(d[usable[rows]]).sum() >= MIN_POOLED:
                findings.append(Finding(
                    "factor_scatter", f"the calibration factors of test day {day or '?'} "
                    "disagree beyond their uncertainties (chi-square test at "
                    f"{HOMOGENEITY_P:g})", "the Correvit's scale is not the mounting's alone "
                    "(its height over the gap, the tape, a loose mounting)",
                    "Its runs keep their own factors"))
            continue
        k_day[rows], u_day[rows] = m, u_rel
        take = rows[np.isfinite(k_run[rows])]
        k_used[take], u_used[take], pooled[take] = m * to_run[take], u_rel, True
    shift = np.where(lat_rows & np.isfinite(inst.latency_s), inst.latency_s, 0.0)
    d_c = np.where(lat_rows, c_final - c_applied, 0.0)
    ratio = np.where(np.isfinite(k_used / k_run), k_used / k_run, 1.0)
    _correct(out, ratio, shift, np.nan_to_num(d_c))
    out = out.copy()            # one block per dtype again before the budgets' many columns
    _complete_budgets(out, pooled, u_used, lat_rows, inst, c_final)
    out = out.copy()
    out["calibration_factor_day"] = k_day
    out["calibration_factor_day_u_rel"] = u_day
    out["calibration_factor_deviation_u"] = dev
    out["calibration_factor_static"] = k_static
    out["calibration_factor_used"] = np.where(np.isfinite(k_run), k_used, np.nan)
    out["correvit_calibration"] = np.where(pooled, "test_day",
                                           np.where(np.isfinite(k_run), "run", cal_mode))
    out["correvit_latency_s"] = np.where(lat_rows, shift, 0.0)
    out["correvit_latency_u_s"] = np.where(lat_rows, inst.latency_u_s,
                                           _num(out, "correvit_latency_prior_u_s"))
    out["correvit_height_per_m"] = c_final
    out["correvit_height_u_per_m"] = np.where(lat_rows, inst.height_u_per_m,
                                              _num(out, "correvit_height_u_per_m"))
    out["correvit_latency_height_corr"] = np.where(lat_rows, inst.correlation, np.nan)
    out["correvit_latency_birge"] = np.where(lat_rows, inst.birge, np.nan)
    out["correvit_latency_runs_used"] = np.where(lat_rows, inst.n_used, 0)
    out["correvit_latency_source"] = np.where(lat_rows, inst.latency_source,
                                              _text(out, "correvit_latency_source", ""))
    out["correvit_height_source"] = np.where(lat_rows, inst.height_source,
                                             _text(out, "correvit_height_source", ""))
    _independent_distances(out, usable, findings)
    _gnss_check(out, ~own)
    _flag_deviations(out, dev)
    if own.any():
        out.loc[own, kept.columns] = kept
    out[QC_COLUMN] = encode(findings)
    # the levers again, from the pooled distances and times; the tire's pooled figures
    return lag_symmetry_columns(pooled_peak_columns(lever_columns(out)))


@dataclass(frozen=True)
class _Instrument:
    """The campaign's latency and height sensitivity as the corrections and budgets use them."""

    latency_s: float
    latency_u_s: float
    height_per_m: float
    height_u_per_m: float
    correlation: float
    birge: float
    n_used: int
    model_u: float
    latency_source: str
    height_source: str


def _first(values: np.ndarray, rows: np.ndarray) -> float:
    """The first finite value of ``values`` among ``rows`` (NaN where none)."""
    finite = values[rows & np.isfinite(values)]
    return float(finite[0]) if finite.size else math.nan


def _first_text(out: pd.DataFrame, column: str, rows: np.ndarray) -> str:
    texts = [t for t in _text(out, column, "")[rows] if t]
    return texts[0] if texts else ""


def _instrument(out: pd.DataFrame, rows: np.ndarray, findings: list[Finding]) -> _Instrument:
    """The campaign's latency and height sensitivity from its runs and the calibrations they
    carry (module docstring), and the findings they give."""
    lat, lat_u = _num(out, "correvit_latency_run_s"), _num(out, "correvit_latency_run_u_s")
    c, c_u = _num(out, "correvit_height_run_per_m"), _num(out, "correvit_height_run_u_per_m")
    rho = _num(out, "correvit_latency_height_corr_run")
    on = _num(out, "correvit_height_correction")
    correction = bool(np.nanmax(on[rows])) if (rows & np.isfinite(on)).any() else True
    sel = lambda x: np.where(rows, x, np.nan)  # noqa: E731
    est = pool_joint(sel(lat), sel(lat_u), sel(c) if correction else np.full(len(out), np.nan),
                     sel(c_u), sel(rho))
    # what the campaign's estimate misses beyond its statistics (process options)
    est = with_model_error(est, _first(_num(out, "correvit_latency_model_u_s"), rows),
                           _first(_num(out, "correvit_height_model_u_per_m"), rows),
                           _first(_num(out, "correvit_model_error_corr"), rows))
    est, with_gnss = _with_gnss(est, out[rows], correction, findings)
    n_rows = int(rows.sum())
    at_bound = int(np.nansum(_num(out, "correvit_latency_run_at_bound")[rows]))
    if n_rows and at_bound / n_rows > AT_BOUND_SHARE:
        cause = ("the latency lies beyond the search range (correvit_latency_max_s) or the "
                 "accelerometer's timing is off" if correction and math.isfinite(
                     est.height_per_m) else "the height model: a height sensitivity the fit "
                 "does not know (the height correction is off or the travels are missing) "
                 "looks like a latency")
        findings.append(Finding("latency_at_bound", f"the latency estimate sits at the search "
                                f"bound in {at_bound} of {n_rows} runs", cause,
                                "Those runs are left out of the campaign's latency"))
    if math.isfinite(est.birge) and est.birge > BIRGE_LIMIT:
        findings.append(Finding(
            "latency_height_scatter", f"the runs' latency and height estimates scatter "
            f"{est.birge:.1f} times beyond their uncertainties (Birge ratio, {est.n_used} "
            "runs)", "a model that does not describe the runs: the height model (the "
            "Correvit's mounting, the suspension travels) or a latency that changes",
            f"The campaign's latency and height uncertainties are widened by {est.birge:.1f}"))
    lat_cal, lat_cal_u = (_first(_num(out, "correvit_latency_cal_s"), rows),
                          _first(_num(out, "correvit_latency_cal_u_s"), rows))
    h_cal_u = _first(_num(out, "correvit_height_cal_u_per_m"), rows)
    h_applied = _first(_num(out, "correvit_height_per_m_applied"), rows)
    model_u = _first(_num(out, "correvit_height_model_u"), rows)
    bound = _first(_num(out, "correvit_height_bound_per_m"), rows)
    prior_u = _first(_num(out, "correvit_latency_prior_u_s"), rows)
    n_est = est.n_used
    h_source = lat_source = ""
    if math.isfinite(h_cal_u) and correction:
        check = est
        if math.isfinite(check.height_per_m):
            z = (check.height_per_m - h_applied) / math.hypot(check.height_u_per_m, h_cal_u)
            if abs(z) > 3:
                findings.append(Finding(
                    "height_calibration_disagrees", f"the campaign estimates the height "
                    f"sensitivity at {check.height_per_m * 100:.3g} ± "
                    f"{check.height_u_per_m * 100:.2g} % per m, the calibration says "
                    f"{h_applied * 100:.3g} ± {h_cal_u * 100:.2g} % per m ({z:+.1f} standard "
                    "uncertainties)", "a calibration that no longer holds (the sensor "
                    "remounted, another ride height) or a height model that does not fit",
                    "The calibration is used"))
        est = given_height(est, h_applied, h_cal_u)
        h_source = _first_text(out, "correvit_height_source", rows)
        model = model_u if math.isfinite(model_u) else 0.0
    elif correction and math.isfinite(est.height_per_m):
        h_source = (f"estimated from the campaign ({n_est} runs, jointly with the latency"
                    + (", with a VBOX beside the Correvit)" if with_gnss else ")"))
        model = 0.0
    else:
        # not corrected: held at 0 within the runs' own account of it (the data sheet's bound,
        # uniform, or assumed nil), the latency given that; where the runs fitted the
        # sensitivity, the latency's path from it is in the covariance (given_height)
        model = 0.0
        u_b = bound / math.sqrt(3.0) if math.isfinite(bound) else math.nan
        est = given_height(est, 0.0, u_b if math.isfinite(u_b) else 0.0)
        if not math.isfinite(u_b):
            cov = np.array(est.cov, dtype=np.float64)
            cov[1, 1] = np.nan
            est = JointEstimate(est.latency_s, 0.0, cov, est.birge, est.n_used, est.used)
        h_source = _first_text(out, "correvit_height_source", rows)
        if not math.isfinite(bound) and n_rows:
            findings.append(Finding(
                "height_unbounded", "the Correvit's height sensitivity is neither "
                "calibrated, estimated from the campaign nor bounded by a data sheet",
                "no vehicle.toml [correvit_height_calibration] or [correvit_datasheet], "
                "and the correction off or the suspension travels missing",
                "The height group of the budgets is unknown (NaN)"))
    if math.isfinite(lat_cal) and math.isfinite(lat_cal_u):
        if math.isfinite(est.latency_s) and est.latency_u_s > 0:
            z = (est.latency_s - lat_cal) / math.hypot(est.latency_u_s, lat_cal_u)
            if abs(z) > 3:
                findings.append(Finding(
                    "latency_calibration_disagrees", f"the campaign estimates the latency at "
                    f"{est.latency_s * 1e3:.2f} ± {est.latency_u_s * 1e3:.2f} ms, the "
                    f"calibration says {lat_cal * 1e3:.2f} ± {lat_cal_u * 1e3:.2f} ms "
                    f"({z:+.1f} standard uncertainties)", "a calibration that no longer holds "
                    "(another sensor firmware, another Autobox model) or the height model",
                    "The calibration is used"))
        est = given_latency(est, lat_cal, lat_cal_u)
        if not math.isfinite(est.height_per_m):
            est = JointEstimate(lat_cal, 0.0, np.array([[lat_cal_u**2, 0.0], [0.0, np.nan]]),
                                est.birge, est.n_used, est.used)
        lat_source = _first_text(out, "correvit_latency_source", rows)
    elif math.isfinite(est.latency_s):
        lat_source = (f"estimated from the campaign ({n_est} runs"
                      + (", with a VBOX beside the Correvit)" if with_gnss else ")"))
    else:
        lat_source = "not estimated: the search's prior range (uniform)"
        cov = np.array(est.cov, dtype=np.float64)
        cov[0, 0], cov[0, 1], cov[1, 0] = prior_u**2, 0.0, 0.0
        est = JointEstimate(0.0, est.height_per_m, cov, est.birge, 0, est.used)
        if n_rows:
            findings.append(Finding(
                "latency_not_estimated", f"no run gave a latency estimate ({n_rows} runs)",
                "no accelerometer or no standstill, or a latency beyond the search range",
                f"Its prior range (±{prior_u * math.sqrt(3.0) * 1e3:.0f} ms, uniform) is "
                "carried as an uncertainty"))
    edge_failed = sum(1 for f in _text(out, "qc_flags", "")[rows] if "edge_fit_failed" in f)
    if n_rows and edge_failed / n_rows > 0.5:
        findings.append(Finding(
            "edge_fit_failed", f"the light barrier's front-end fit failed in {edge_failed} of "
            f"{n_rows} runs", "a beam width or a front-end time constant outside the fit's "
            "prior (vehicle.toml [light_barrier_calibration])",
            "Those runs use the midpoint crossings, late by the front end's delay"))
    prior_off = sum(1 for f in _text(out, "qc_flags", "")[rows]
                    if "light_barrier_prior_off" in f)
    if n_rows and prior_off / n_rows > 0.5:
        findings.append(Finding(
            "light_barrier_prior_off", f"the pulses of {prior_off} of {n_rows} runs contradict "
            "the light barrier's calibration (its beam width or time constant)",
            "a calibration that does not hold for this light barrier or its mounting (another "
            "light spot on the reflector)", "Those runs' edges are fitted with the wide priors"))
    return _Instrument(
        latency_s=est.latency_s, latency_u_s=est.latency_u_s,
        height_per_m=est.height_per_m if math.isfinite(est.height_per_m) else 0.0,
        height_u_per_m=est.height_u_per_m if np.isfinite(est.cov[1, 1]) else math.nan,
        correlation=est.correlation, birge=est.birge, n_used=est.n_used, model_u=model,
        latency_source=lat_source, height_source=h_source)


def _gnss_check(out: pd.DataFrame, rows: np.ndarray) -> None:
    """The VBOX's check of the Correvit distance (:mod:`brake_campaign.process.speed
    .vbox_compare`) on the pooled distance, in place: the run's processing compared the GNSS
    distance with the distance before the campaign's corrections; its QC flag follows."""
    if "gnss_distance_m" not in out.columns:
        return
    gnss, gnss_u = _num(out, "gnss_distance_m"), _num(out, "gnss_distance_u_m")
    s, u_s = _num(out, "braking_distance_m"), _num(out, "braking_distance_uncertainty_m")
    ok = rows & np.isfinite(gnss)
    diff = np.where(ok, gnss - s, _num(out, "gnss_minus_correvit_distance_m"))
    u = np.where(ok, np.where(np.isfinite(u_s), np.hypot(gnss_u, u_s), gnss_u),
                 _num(out, "gnss_minus_correvit_distance_u_m"))
    out["gnss_minus_correvit_distance_m"] = diff
    out["gnss_minus_correvit_distance_u_m"] = u
    if "qc_flags" not in out.columns:
        return
    flags = out["qc_flags"].fillna("").astype(str).to_list()
    for i in np.flatnonzero(ok):
        lines = [f for f in flags[i].split("\n")
                 if f and qc.flag_code(f) != "gnss_correvit_distance"]
        if math.isfinite(diff[i]) and u[i] > 0 and abs(diff[i]) > COVERAGE_FACTOR * u[i]:
            lines.append(qc.flag("gnss_correvit_distance",
                                 f"GNSS minus Correvit distance {diff[i]:+.3f} m, beyond "
                                 f"{COVERAGE_FACTOR:g} x {u[i]:.3f} m"))
        flags[i] = "\n".join(lines)
    status = out["qc_status"].to_list() if "qc_status" in out.columns else [None] * len(out)
    for i in np.flatnonzero(ok):
        status[i] = qc.qc_status(flags[i].split("\n")) if flags[i] else "ok"
    out["qc_flags"] = flags
    out["qc_status"] = status


def _with_gnss(est: JointEstimate, runs: pd.DataFrame, correction: bool,
               findings: list[Finding]) -> tuple[JointEstimate, bool]:
    """The accelerometer's joint estimate combined with the VBOX's reference of the Correvit
    (:func:`brake_campaign.process.speed.vbox_reference.reference_from_runs`: its latency and,
    where the correction is on, its height sensitivity against the GNSS speed, each the runs'
    random-effects mean) by generalised least squares, the two taken independent; a finding
    where they disagree beyond three standard uncertainties. Unchanged without a VBOX."""
    ref = reference_from_runs(runs)
    x_g = np.array([ref.latency_s, ref.height_per_m if correction else math.nan])
    u_g = np.array([ref.latency_u_s, ref.height_per_m_u if correction else math.nan])
    has = np.isfinite(x_g) & np.isfinite(u_g) & (u_g > 0)
    x_a = np.array([est.latency_s, est.height_per_m])
    cov_a = np.array(est.cov, dtype=np.float64)
    has_a = np.isfinite(x_a) & np.isfinite(np.diag(cov_a))
    if not (has & has_a).any():
        return est, False
    idx = np.flatnonzero(has_a)
    sub_cov = cov_a[np.ix_(idx, idx)]
    w_a = np.zeros((2, 2))
    w_a[np.ix_(idx, idx)] = np.linalg.inv(sub_cov)
    w_g = np.diag(np.where(has, 1.0 / np.where(has, u_g, 1.0) ** 2, 0.0))
    both = has & has_a
    diff = (x_a - x_g)[both]
    d_cov = (cov_a[np.ix_(both, both)] + np.diag(u_g[both] ** 2))
    chi2 = float(diff @ np.linalg.solve(d_cov, diff))
    if chi2 > 9.0 * both.sum():
        findings.append(Finding(
            "vbox_disagrees", f"the accelerometer's estimate (latency {est.latency_s * 1e3:.2f} "
            f"ms, sensitivity {est.height_per_m * 100:.3g} % per m) and the VBOX's (latency "
            f"{ref.latency_s * 1e3:.2f} ms, sensitivity {ref.height_per_m * 100:.3g} % per m) "
            f"disagree (chi-square {chi2:.1f} on {int(both.sum())})", "the height model, the "
            "VBOX's alignment on the Autobox clock, or the accelerometer's pitch correction",
            "The two are combined as they are"))
    cov = np.linalg.inv(w_a + w_g) if np.all(np.diag(w_a + w_g) > 0) else cov_a
    x_a0, x_g0 = np.nan_to_num(x_a), np.nan_to_num(x_g)
    mean = cov @ (w_a @ x_a0 + w_g @ x_g0)
    if not has_a[1]:            # no sensitivity from the accelerometer: the latency only
        cov = np.array([[1.0 / (w_a[0, 0] + w_g[0, 0]), 0.0], [0.0, np.nan]])
        mean = np.array([cov[0, 0] * (w_a[0, 0] * x_a0[0] + w_g[0, 0] * x_g0[0]), np.nan])
    return JointEstimate(float(mean[0]), float(mean[1]), cov, est.birge, est.n_used,
                         est.used), True


def _correct(out: pd.DataFrame, ratio: np.ndarray, latency_s: np.ndarray,
             height_change: np.ndarray) -> None:
    """Scale the speed profile by ``ratio`` (v0 too where it is the Correvit's), add the
    height sensitivity's change ``height_change`` [1/m] times each response's sensitivity to
    it, and move the start of the integrals by the latency, in place."""
    v0 = _num(out, "initial_speed_mps")
    s, vi = _num(out, "braking_distance_m"), _num(out, "velocity_integral_m2ps")
    s_c = _num(out, "braking_distance_corrected_m")
    v_nom = v0 * np.sqrt(s_c / s)
    r0 = v_nom / v0
    dc = np.nan_to_num(height_change)
    e_s = np.nan_to_num(_num(out, "braking_distance_height_sensitivity_m"))
    e_vi = np.nan_to_num(_num(out, "velocity_integral_corrected_height_sensitivity_m2ps")
                         / r0**3)
    e_mfdd = np.nan_to_num(_num(out, "mfdd_height_sensitivity_mps2"))
    t_d, t_stop = _num(out, "delay_to_deceleration_s"), _num(out, "stopping_time_s")
    s_on, v_on = _num(out, "braking_distance_onset_m"), _num(out, "speed_at_onset_mps")
    v0_scaled = v0 * np.where(_v0_from_correvit(out), ratio, 1.0)
    v_on_new = v_on + (v0_scaled - v0)
    s_new = ratio * (s + dc * e_s) - v0_scaled * latency_s
    vi_new = ratio**2 * (vi + dc * e_vi) - v0_scaled**2 * latency_s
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
    out["mfdd_mps2"] = ratio * (_num(out, "mfdd_mps2") + dc * e_mfdd)
    out["braking_distance_corrected_m"] = s_new * r_n**2
    out["braking_distance_corrected_delay_m"] = (v_nom * td_new
                                                 + (s_new - v0_scaled * td_new) * r_n**2)
    out["velocity_integral_corrected_m2ps"] = (v_nom**2 * td_new
                                               + (vi_new - v0_scaled**2 * td_new) * r_n**3)
    if "braking_distance_onset_m" in out.columns:
        s_on_new = ratio * (s_on + dc * e_s) - v_on_new * latency_s
        out["braking_distance_onset_m"] = s_on_new
        out["speed_at_onset_mps"] = v_on_new
        out["braking_distance_onset_corrected_m"] = s_on_new * (v_nom / v_on_new) ** 2


def _v0_from_correvit(out: pd.DataFrame) -> np.ndarray:
    """Rows whose v0 is the Correvit's (its budget's sensitivity says so: with the light
    barrier's v0 the corrected distance grows with the factor)."""
    sens = _num(out, "braking_distance_corrected_calibration_sensitivity_m")
    return np.isfinite(sens) & (sens < 0)


def _complete_budgets(out: pd.DataFrame, pooled: np.ndarray, u_factor: np.ndarray,
                      latency_rows: np.ndarray, inst: _Instrument, c_final: np.ndarray
                      ) -> None:
    """The budgets with the pooled factor, latency and height sensitivity, in place; every
    response's shared and own parts."""
    for name, unit in RESPONSES.items():
        cols = {g: f"{name}_u_{g}_{unit}" for g in GROUPS}
        if not all(c in out.columns for c in cols.values()):
            continue
        groups = {g: _num(out, c) for g, c in cols.items()}
        sens = _num(out, f"{name}_calibration_sensitivity_{unit}")
        edge_pooled = _num(out, f"{name}_u_edge_pooled_{unit}")
        e_r = _num(out, f"{name}_height_sensitivity_{unit}")
        j_l = _num(out, f"{name}_latency_sensitivity_{unit}")
        shared_u, own_u = np.full(len(out), np.nan), np.full(len(out), np.nan)
        for i in range(len(out)):
            g_i = {g: float(v[i]) for g, v in groups.items()}
            if not math.isfinite(g_i["noise"]):
                continue
            if latency_rows[i]:
                g_i["latency"], g_i["height"] = latency_height_groups(
                    float(j_l[i]), float(e_r[i]), inst.latency_u_s, inst.height_u_per_m,
                    inst.correlation, inst.model_u * abs(float(c_final[i] * e_r[i])))
                if not math.isfinite(inst.height_u_per_m):
                    g_i["height"] = math.nan
            if pooled[i]:
                g_i = pooled_total(g_i, float(sens[i]), float(edge_pooled[i]),
                                   float(u_factor[i]))
            for g in GROUPS:
                groups[g][i] = g_i[g]
            shared_u[i], own_u[i] = shared_own(g_i, pooled_factor=bool(pooled[i]))
            if not math.isfinite(g_i["height"]):
                shared_u[i] = math.nan
        for g, c in cols.items():
            out[c] = groups[g]
        out[f"{name}_uncertainty_{unit}"] = np.sqrt(sum(groups[g] ** 2 for g in GROUPS))
        out[f"{name}_u_shared_{unit}"] = shared_u
        out[f"{name}_u_own_{unit}"] = own_u
        out[f"{name}_height_correction_{unit}"] = np.where(np.isfinite(e_r), c_final * e_r,
                                                           np.nan)
    if "braking_distance_u_sampling_m" in out.columns:
        out["braking_distance_u_sampling_m"] = np.hypot(
            _num(out, "braking_distance_u_noise_m"), _num(out, "braking_distance_u_standstill_m"))


def _independent_distances(out: pd.DataFrame, usable: np.ndarray,
                           findings: list[Finding]) -> None:
    """Check every run's distance from the trigger against its independent ones, in place:
    ``<stem>_residual_m`` (independent − measured) with its standard uncertainty, and the
    campaign's braking scale ``<stem>_scale_rel`` with its uncertainty where several runs have
    one (module docstring)."""
    s = _num(out, "braking_distance_m")
    u_own = _num(out, "braking_distance_u_own_m")
    u_total = _num(out, "braking_distance_uncertainty_m")
    for stem, (col, u_col, label) in INDEPENDENT_DISTANCES.items():
        if col not in out.columns:
            continue
        ref = _num(out, col)
        ref_u = _num(out, u_col) if u_col else np.full(len(out), STOP_POSITION_U_M)
        ok = usable & np.isfinite(ref) & np.isfinite(ref_u) & np.isfinite(s)
        resid = np.where(ok, ref - s, np.nan)
        if stem == "stop_position":     # the GNSS one is the VBOX comparison's own column
            out[f"{stem}_residual_m"] = resid
            out[f"{stem}_residual_u_m"] = np.where(ok, np.hypot(u_total, ref_u), np.nan)
        if ok.sum() < 2:
            continue
        # the scale: the runs' own errors and the reference's are independent between runs,
        # the shared ones are what the scale measures
        sig = np.hypot(np.nan_to_num(u_own), ref_u)[ok] / s[ok]
        x = resid[ok] / s[ok]
        w = 1.0 / sig**2
        scale = float(np.sum(w * x) / np.sum(w))
        u_scale = 1.0 / math.sqrt(float(np.sum(w)))
        chi2 = float(np.sum(w * (x - scale) ** 2))
        birge = math.sqrt(chi2 / (x.size - 1))
        u_scale *= max(1.0, birge)
        out[f"{stem}_scale_rel"] = scale
        out[f"{stem}_scale_u_rel"] = u_scale
        shared = float(np.nanmedian((np.sqrt(np.maximum(u_total**2 - u_own**2, 0.0))
                                     / s)[ok]))
        z = scale / math.hypot(u_scale, shared)
        if abs(z) > 3:
            findings.append(Finding(
                "stop_position_check", f"the {label}s of {int(ok.sum())} runs differ from the "
                f"measured braking distances by {scale * 100:+.2f} ± {u_scale * 100:.2f} % "
                f"({z:+.1f} times the shared uncertainty {shared * 100:.2f} %)",
                "a shared error the budget does not hold: the reflector gap's tape, the "
                "height sensitivity or the latency", "The distances are not changed; the "
                f"scale is in the column {stem}_scale_rel"))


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
