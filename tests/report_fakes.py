"""A fake warehouse of the right shape for the report tests and benchmark.

Writes, with :class:`WarehouseWriter`, a campaign whose runs table has the run-sheet,
weather, alignment, metric and QC columns the pipeline produces, per-run signals on a 2 kHz
grid (Correvit, light barrier, wheel speeds, ABS valve bits, rim Fz, damper currents) with a
full braking and ABS cycling, derived channels (calibrated speed, deceleration, slip and
p_ABS per wheel, contact-patch Fz, wheel load, braking force, friction and corrected slip per
wheel), an events table with both reflector edges and an ingest log with a failed file. Run 2
carries a hostile remark; the last run failed to ingest.

The levers (seed 2.4) have known effects: ``wlc`` moves braking force earlier (phi lower by
:data:`EFFECT_PHI`), its mean deceleration follows from ``s = phi v0^2 / a``; the wheel-load
band columns and the friction metrics carry per-strategy offsets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from brake_campaign.warehouse.writer import WarehouseWriter

#: a driver's name with a NUL byte and a terminal escape, as a run sheet may hold one
HOSTILE_DRIVER = "B. Dr\x00iver\x1b[31m"
HOSTILE_REMARK = '<script>alert(1)</script> wet patch & "cones" <img src=x onerror=alert(2)>'
STRATEGIES = ("hard", "soft", "wlc")
EFFECT_M = {"hard": 0.0, "soft": 0.4, "wlc": -0.9}
FS_HZ = 2000.0
WHEELS = ("fl", "fr", "rl", "rr")
#: relative change of phi = t_c / T per strategy
EFFECT_PHI = {"hard": 0.0, "soft": 0.0, "wlc": -0.024}
#: the Burckhardt curve of the fake tire, and the wheel-load std per band [N] per strategy
CURVE = (1.2801, 23.99, 0.52)
BAND_STD_N = {"hard": (120.0, 90.0, 200.0), "soft": (300.0, 70.0, 450.0),
              "wlc": (180.0, 110.0, 240.0)}
BANDS = ("body", "abs", "hop")


@dataclass(frozen=True)
class FakeCampaign:
    root: Path
    campaign_id: str
    runs: pd.DataFrame
    failed_run: str
    hostile_run: str


def _signals(rng: np.random.Generator, v0: float, strategy: str, k_true: float,
             duration_s: float) -> tuple[np.ndarray, dict, dict, list[tuple[str, float]]]:
    t = np.arange(int(duration_s * FS_HZ)) / FS_HZ
    t_b = 0.45 * duration_s
    a_mean = 9.6 + 0.15 * EFFECT_M[strategy]
    tau = np.clip(t - t_b, 0.0, None)
    decel = np.where(t >= t_b, a_mean * (1 + 0.08 * np.sin(2 * np.pi * 7.5 * tau)), 0.0)
    v = np.clip(v0 - np.cumsum(decel) / FS_HZ, 0.0, None)
    decel = np.where(v > 0, decel, 0.0)
    x = np.cumsum(v) / FS_HZ
    x_b = np.interp(t_b, t, x)
    t_r1 = float(np.interp(x_b - 5.0, x, t))
    t_stop = float(t[np.argmax(v <= 0)]) if (v <= 0).any() else float(t[-1])
    correvit = (v / k_true + rng.normal(0, 0.03, t.size)).astype(np.float32)
    barrier = np.full(t.size, 0.2, np.float32)
    for te in (t_r1, t_b):
        barrier[(t >= te) & (t < te + 0.0015)] = 4.5
    barrier += rng.normal(0, 0.01, t.size).astype(np.float32)
    braking = (t >= t_b) & (v > 1.0)
    sig: dict[str, np.ndarray] = {"speed_correvit_mps": correvit, "light_barrier_v": barrier}
    der: dict[str, np.ndarray] = {"speed_calibrated_mps": v.astype(np.float32),
                                  "deceleration_mps2": decel.astype(np.float32)}
    for k, w in enumerate(WHEELS):
        phase = 2 * np.pi * (7.5 + 0.4 * k) * tau + k
        slip = np.where(braking, 0.12 + 0.07 * np.sin(phase), 0.0)
        sig[f"speed_wheel_{w}_mps"] = (v * (1 - slip)).astype(np.float32)
        release = braking & (np.sin(phase) > 0.55)
        hold = braking & ~release & (np.sin(phase) > 0.1)
        sig[f"abs_iv_{w}"] = (release | hold).astype(np.uint8)
        sig[f"abs_ov_{w}"] = release.astype(np.uint8)
        der[f"slip_{w}"] = np.where(v > 1.0, slip, np.nan).astype(np.float32)
        der[f"p_abs_{w}"] = np.where(release, -1.0, np.where(hold, 0.0, 1.0)).astype(np.float32)
        if strategy == "wlc":
            current = 0.8 + 0.6 * np.sin(2 * np.pi * 3.0 * t + k)
        else:
            current = np.full(t.size, 0.0 if strategy == "hard" else 1.6)
        sig[f"i_damper_{w}_a"] = np.clip(current + rng.normal(0, 0.01, t.size), 0,
                                         4.0).astype(np.float32)
    moving = v > 0.3
    for k, w in enumerate(WHEELS):
        front = k < 2
        fz_w = ((4700.0 if front else 3630.0) + (1 if front else -1) * 850 * decel / 9.6
                + 300 * np.sin(2 * np.pi * (6 + k) * t + k))
        slip = der[f"slip_{w}"].astype(np.float64)
        mu_w = np.where(braking, CURVE[0] * (1 - np.exp(-CURVE[1] * np.nan_to_num(slip)))
                        - CURVE[2] * np.nan_to_num(slip), 0.0)
        der[f"fz_{w}_n"] = fz_w.astype(np.float32)
        der[f"fb_{w}_n"] = np.where(moving, mu_w * fz_w, 0.0).astype(np.float32)
        der[f"mu_{w}"] = np.where(moving, mu_w, np.nan).astype(np.float32)
        der[f"slip_corrected_{w}"] = der[f"slip_{w}"]
    fz_cp = 4300 + 900 * (decel / 9.6) + 350 * np.sin(2 * np.pi * 24 * t) * braking
    sig["fz_rim_fl_n"] = (fz_cp + 120 * np.sin(2 * np.pi * 60 * t)
                          + rng.normal(0, 40, t.size)).astype(np.float32)
    der["fz_contact_fl_n"] = fz_cp.astype(np.float32)
    events = [("reflector_1_edge", t_r1), ("reflector_2_edge", t_b), ("standstill", t_stop)]
    return t, sig, der, events


def write_fake_campaign(root: Path, campaign_id: str = "2026-06-03_fake", *, n_runs: int = 10,
                        seed: int = 0, duration_s: float = 8.0,
                        with_signals: bool = True) -> FakeCampaign:
    """Write a fake campaign of ``n_runs`` runs (the last one failed) below ``root``."""
    rng = np.random.default_rng(seed)
    writer = WarehouseWriter(root)
    rows, events, log = [], [], []
    days = ["2026-06-03", "2026-06-04"]
    n_ok = n_runs - 1
    for i in range(n_runs):
        run_id = f"r{i + 1:03d}"
        strategy = STRATEGIES[i % len(STRATEGIES)]
        day = days[0] if i < n_runs // 2 else days[1]
        order = i if day == days[0] else i - n_runs // 2
        v0 = (100.0 + rng.normal(0.5 * STRATEGIES.index(strategy), 1.2)) / 3.6
        k_true = 1.0 + rng.normal(0, 0.006)
        disc = 70 + 1.5 * order + rng.normal(0, 4)
        dist = (38.0 + EFFECT_M[strategy] + 0.015 * (disc - 90) + rng.normal(0, 0.35))
        start = pd.Timestamp(f"{day}T08:00:00Z") + pd.Timedelta(minutes=6 * order)
        phi = 0.5 * (1 + EFFECT_PHI[strategy]) + rng.normal(0, 0.001)
        distance = dist * (v0 * 3.6 / 100) ** 2
        a_mean = phi * v0**2 / distance                       # s = phi v0^2 / a (seed 2.4)
        util = 0.93 + (0.02 if strategy == "wlc" else 0.0) + rng.normal(0, 0.004)
        slip_opt = float(np.log(CURVE[0] * CURVE[1] / CURVE[2]) / CURVE[1])
        mu_max = CURVE[0] * (1 - np.exp(-CURVE[1] * slip_opt)) - CURVE[2] * slip_opt
        row = {
            "run_id": run_id, "start_utc": start, "strategy": strategy,
            "driver": "A. Driver", "gear": "N", "tire_pressure_bar": 2.3,
            "tire_temp_degc": 28 + 0.3 * order + rng.normal(0, 1.5), "road_condition": "dry",
            "road_type": "asphalt", "pavement_temp_degc": 22 + 0.2 * order + rng.normal(0, 1),
            "slope_pct": 0.0, "valid": True, "remarks": "", "run_order": order,
            "test_day": day, "wind_speed_mps": abs(rng.normal(2, 1)),
            "wind_dir_deg": rng.uniform(0, 360), "wind_along_track_mps": rng.normal(0, 1.2),
            "air_temp_degc": 20 + rng.normal(0, 1), "air_pressure_hpa": 1013 + rng.normal(0, 2),
            "rel_humidity_pct": 55 + rng.normal(0, 5),
            "air_density_kgpm3": 1.2 + rng.normal(0, 0.004),
            "duration_s": duration_s, "n_samples": int(duration_s * FS_HZ),
            "rim_clock_offset_s": 0.0123 + rng.normal(0, 1e-4),
            "rim_clock_drift_ppm": rng.normal(20, 3),
            "rim_alignment_residual_s": abs(rng.normal(5e-5, 2e-5)), "rim_sync_edges": 9,
            "ingest_status": "ok", "ingest_error": "", "ingest_warnings": "",
            "process_status": "ok", "process_error": "",
            "calibration_factor": k_true, "initial_speed_mps": v0,
            "initial_speed_kmh": v0 * 3.6, "braking_distance_m": dist * (v0 * 3.6 / 100) ** 2,
            "braking_distance_corrected_m": dist, "mfdd_mps2": (100 / 3.6) ** 2 / (2 * dist),
            "velocity_integral_m2ps": 2 * dist * (100 / 3.6) / 3,
            "mean_deceleration_mps2": a_mean, "stopping_time_s": v0 / a_mean,
            "mean_deceleration_onset_mps2": a_mean,
            "deceleration_centroid_ratio": phi, "deceleration_centroid_s": phi * v0 / a_mean,
            "mu_utilisation": util,
            **{f"mu_utilisation_{w}": util + rng.normal(0, 0.01) for w in WHEELS},
            **{f"mu_max_{w}": mu_max + rng.normal(0, 0.01) for w in WHEELS},
            **{f"slip_opt_{w}": slip_opt for w in WHEELS},
            **{f"slip_beyond_peak_share_{w}": float(rng.uniform(0.2, 0.5)) for w in WHEELS},
            **{f"mu_slip_c{j + 1}_{w}": c for w in WHEELS for j, c in enumerate(CURVE)},
            **{f"fz_{w}_std_{b}_n": BAND_STD_N[strategy][j] * (1 + rng.normal(0, 0.08))
               for w in WHEELS for j, b in enumerate(BANDS)},
            "velocity_integral_corrected_m2ps": 2 * dist * (100 / 3.6) / 3,
            "delay_to_pressure_s": 0.05 + rng.normal(0, 0.005),
            "braking_distance_uncertainty_m": 0.03, "abort_reason": "",
            "disc_temp_start_degc": disc, "pressure_gradient_start_barps": rng.normal(1200, 120),
            **{f"abs_cycles_{w}": int(rng.integers(18, 26)) for w in WHEELS},
            "qc_flags": "", "qc_status": "ok",
        }
        for axle, pair in (("front", ("fl", "fr")), ("rear", ("rl", "rr"))):
            for b in BANDS:
                row[f"fz_{axle}_std_{b}_n"] = float(np.sqrt(np.mean(
                    [row[f"fz_{w}_std_{b}_n"] ** 2 for w in pair])))
        if i == 1:
            row["remarks"] = HOSTILE_REMARK
            row["driver"] = HOSTILE_DRIVER
            row["qc_flags"] = ("held_constant_violation: disc_temp_start_degc 121.0 degC "
                               "outside [60, 120]\nk_out_of_bounds: calibration factor 1.041 "
                               "outside ±3 %")
            row["qc_status"] = "warn"
        if i == 4:
            row["valid"] = False
            row["remarks"] = "driver braked late"
        if i == 5:
            row["abort_reason"] = "brake released before standstill"
        if i == n_runs - 1:
            row.update({key: np.nan for key in ("calibration_factor", "initial_speed_mps",
                                                "braking_distance_m", "mfdd_mps2",
                                                "braking_distance_corrected_m",
                                                "velocity_integral_m2ps",
                                                "velocity_integral_corrected_m2ps")})
            row.update(ingest_status="failed", process_status="",
                       ingest_error=f"runs/{run_id}/rim.csv (run {run_id}): truncated <file>")
            log.append({"run_id": run_id, "time_utc": start, "step": "ingest",
                        "status": "failed", "duration_s": 0.1,
                        "error": row["ingest_error"], "file": f"runs/{run_id}/rim.csv"})
        else:
            log.append({"run_id": run_id, "time_utc": start, "step": "ingest", "status": "ok",
                        "duration_s": 0.4, "error": "", "file": ""})
            if with_signals:
                t, sig, der, ev = _signals(rng, v0, strategy, k_true, duration_s)
                writer.write_signals(campaign_id, run_id, t, sig)
                writer.write_derived(campaign_id, run_id, pd.DataFrame({"time_s": t, **der}))
                events += [{"run_id": run_id, "event": n, "time_s": te} for n, te in ev]
        rows.append(row)
    runs = pd.DataFrame(rows)
    runs["run_order"] = runs["run_order"].astype("int32")
    writer.write_table("runs", campaign_id, runs)
    if events:
        writer.write_table("events", campaign_id, pd.DataFrame(events))
    writer.append_log(campaign_id, log)
    assert n_ok >= 1
    return FakeCampaign(root=Path(root), campaign_id=campaign_id, runs=runs,
                        failed_run=f"r{n_runs:03d}", hostile_run="r002")
