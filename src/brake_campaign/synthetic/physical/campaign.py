"""Simulated campaigns: real campaign folders with their ground truth beside them.

:func:`simulate_campaign` draws a campaign's nuisance parameters
(:mod:`brake_campaign.synthetic.physical.nuisance`), simulates every run's physics
(:mod:`brake_campaign.synthetic.physical.physics`), passes the true signals through the sensor
models (:mod:`brake_campaign.synthetic.physical.sensors`) and writes exactly the folder of the
campaign-folder contract::

    <out_dir>/<campaign_id>/campaign.toml, runsheet.csv, weather.csv, can/vehicle.dbc,
                            transfer/rim_fz_frf.csv, runs/<run_id>/{autobox.mf4, rim.csv, can.asc}

(``mdf_version="3.30"``: ``autobox.mdf``, the same channels as an MDF 3 archive)

and the ground truth outside it, where no pipeline code looks::

    <out_dir>/_truth/<campaign_id>/runs.parquet             one row per run
    <out_dir>/_truth/<campaign_id>/signals/<run_id>.parquet true signals on the Autobox clock
    <out_dir>/_truth/<campaign_id>/rim_fz_frf_true.csv      the rim's true response, exact

The truth table holds, per run, every nuisance value drawn
(:func:`brake_campaign.synthetic.physical.nuisance.draw_campaign`), the physics' scalar truth
(``initial_speed_mps`` at the braking reflector, ``braking_distance_m`` from the braking
reflector to standstill, reflector times and
positions, energy terms), the sensor truths (``correvit_scale``, ``rim_clock_offset_s``: the
Autobox time of the rim's t = 0, ``rim_clock_drift_ppm``: positive when the rim clock runs
fast, ``rim_start_error_s`` of its header time, the light-barrier levels), whether a
held-constant window was violated (``violated_keys``) and whether and how the run was spoiled
(``bad_kind``, ``bad_detail``), and the driver's inputs
(:mod:`brake_campaign.synthetic.physical.driver`): ``steering_angle_mean_deg``,
``steering_angle_rms_deg``, ``steering_angle_max_dev_deg`` between the trigger and standstill,
``t_clutch_s`` and ``clutch_time_s`` (relative to the true brake onset ``t_brake_onset_s``) and
``gear_can``, the gear sent on the bus (in gear, the physics couples the engine's inertia to the
front wheels until ``t_clutch_s``; ``engine_inertia_reflected_kgm2``, ``t_clutch_open_s``,
``clutch_release_energy_j``). The car and its tire: ``anti_roll_rate_front_npm`` and
``anti_roll_rate_rear_npm`` (drawn once per campaign, :class:`~.vehicle.VehicleRanges`), the run's
pad friction per axle (``pad_friction_front``, ``pad_friction_rear``, over Table 3.1's) and the
brake factor each wheel had (``brake_factor_{w}_true_nmpbar``: its torque over its pressure
through the braking, the disc temperature's effect included), and the tire
(:func:`~.tire_truth.tire_truth`: ``tire_curve``, ``tire_transient``, the curve's peak per wheel
``mu_max_{w}`` and ``slip_opt_{w}``, the lag ``fz_to_fb_lag_{rise,fall}_true_s``). ``strategy``
is the strategy the physics ran;
``strategy_sheet`` what the run sheet says. The signals files hold ``time_s``, ``x_m`` (rear
bumper from the record start), ``speed_mps``, ``a_x_mps2``, ``fz_contact_fl_n``,
``fx_contact_fl_n`` (the braking force at FL, positive while braking) and ``slip_fl`` ...
``slip_rr``.

The sensors are, by default, as they are (:mod:`brake_campaign.synthetic.physical.realistic`):
drawn per campaign (``sensor_*`` columns: the light barrier's front end and beam, the Correvit's
latency, noise colour and height sensitivity, the CAN and rim front-end latencies), per test day
(``correvit_scale_day``, ``reflector_gap_true_m``, ``trigger_delay_day_s``) and per run
(``correvit_scale``, ``correvit_scale_gap``: the scale the 5 m calibration sees, at the body's
height over the gap; ``light_barrier_sunlight_v``; ``correvit_height_change_mean_m``); with
``ideal_sensors=True`` they are as the estimators assume them (``ideal_sensors`` in every row).
The truth signals add ``p_bmc_bar`` (the true master-cylinder pressure) and
``correvit_height_change_m`` (the Correvit's height above the road from static).

The measuring rim's true dynamics are drawn once per campaign
(:func:`brake_campaign.synthetic.physical.rim_dynamics.draw_rim_dynamics`, deliberately not the
processing's default model) and recorded in every row (``rim_tf_*``: masses, stiffnesses, damping,
delay, resonance); the rim's ``Fx`` uses the same outboard mass. The campaign's
``transfer/rim_fz_frf.csv`` is the 4-post rig's measurement of them
(:func:`brake_campaign.synthetic.physical.rim_dynamics.rig_measurement`: 0.5-80 Hz, with gain, phase
and timing errors; ``rim_frf_gain_bias``, ``rim_frf_skew_s``), never the exact response, which
``rim_fz_frf_true.csv`` beside the truth table holds; ``rim_frf_written`` says whether the campaign
got the file (``write_frf``).

The same seed gives byte-identical files: every timestamp comes from the seed, nothing from
the wall clock. ``bad_run_share`` spoils a share of runs in the ways the pipeline must survive
(:data:`BAD_KINDS`); the truth table says which and how.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import cantools
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from brake_campaign.campaign.config import id_problem, parse_campaign_config
from brake_campaign.core.atomic import atomic_path
from brake_campaign.core.channel_map import ChannelMap, load_channel_map
from brake_campaign.core.resources import resource_dir
from brake_campaign.errors import ConfigError, describe
from brake_campaign.process.wheels.rim_transfer import write_frf_csv
from brake_campaign.synthetic.physical import gnss, realistic, sensors
from brake_campaign.synthetic.physical.driver import clutch_time_s, driver_inputs, driver_truth
from brake_campaign.synthetic.physical.nuisance import (
    CampaignDraws,
    HeldConstant,
    NuisanceConfig,
    draw_campaign,
    run_conditions_kwargs,
)
from brake_campaign.synthetic.physical.physics import PhysicsRun, RunConditions, simulate_run
from brake_campaign.synthetic.physical.rim_dynamics import draw_rim_dynamics, rig_measurement
from brake_campaign.synthetic.physical.tire import TireParams
from brake_campaign.synthetic.physical.tire_truth import tire_truth
from brake_campaign.synthetic.physical.vehicle import VehicleParams, VehicleRanges
from brake_campaign.synthetic.writers.campaign_files import (
    write_campaign_toml,
    write_runsheet,
    write_weather,
)
from brake_campaign.synthetic.writers.can_asc import frames_from_canonical, write_asc
from brake_campaign.synthetic.writers.mdf4 import autobox_file_name, write_autobox_mdf4
from brake_campaign.synthetic.writers.rim_csv import write_rim_from_canonical
from brake_campaign.synthetic.writers.vbox_vbb import write_vbb
from brake_campaign.synthetic.writers.vbox_vbo import write_vbo

if TYPE_CHECKING:
    from cantools.database.can import Database

SAMPLE_RATE_HZ = 2000.0
RIM_SAMPLE_RATE_HZ = 2500.0
#: The Correvit at the rear bumper, behind the body's CG [m] (the simulated vehicle's geometry)
CORREVIT_ARM_M = VehicleParams().body_arm_rear_m + VehicleParams().rear_overhang_m
CAN_PERIOD_S = 0.010
#: send periods of the messages that are not sent every CAN_PERIOD_S (campaign-folder spec)
CAN_PERIODS_S = {"PT_ClutchGear": 0.020}
TRUTH_FOLDER = "_truth"
#: half width of the taped stop position's error [m] (the contract: ±0.01 m)
STOP_TAPE_M = 0.01
SITE = "Standard Road, Griesheim airfield"
VEHICLE = "Opel Astra H 2.0T IDS-plus"
STRATEGY_DESCRIPTIONS = {
    "hard": "CDC hard, I_D = 0 A: series behaviour under ABS",
    "soft": "CDC soft, I_D = 1.6 A",
    "wlc": "wheel-load controller",
}
#: the ways a run is made bad on purpose (``bad_kind`` in the truth table)
BAD_KINDS = ("truncated_mdf4", "garbage_rim_csv", "missing_reflector", "unknown_strategy",
             "invalid_with_remark", "script_remark")
UNKNOWN_STRATEGY = "comfort"
SCRIPT_REMARK = "<script>alert(1)</script>"
INVALID_REMARK = "aborted: driver lifted the foot, braking machine released early"
BENIGN_REMARKS = (
    "gusty cross wind",
    'wheel hop audible at FL, "rattling"',
    "Reifen warmgefahren; alles ok",
    "cones at 5 m mark re-aligned",
    "sun low, Correvit lens cleaned",
)
PROGRESS = Callable[[int, int, str], None]
#: per-wheel true signals written beside FL's (name, unit suffix): wheel load and braking force
#: at the contact patch, the friction used, the true damper velocity (at the damper)
PER_WHEEL_TRUTH: tuple[tuple[str, str], ...] = (
    ("fz_contact", "_n"), ("fx_contact", "_n"), ("mu_used", ""), ("damper_velocity", "_mps"),
    ("brake_factor", "_nmpbar"), ("s_susp", "_m"))


@dataclass(frozen=True)
class CampaignTruth:
    """What :func:`simulate_campaign` wrote and the truth of every run.

    Attributes
    ----------
    campaign_id : str
        The simulated campaign's id.
    campaign_dir : Path
        The campaign folder, exactly as the test track delivers one.
    truth_dir : Path
        ``<out_dir>/_truth/<campaign_id>/``, where no pipeline code looks.
    runs : pandas.DataFrame
        The truth table, one row per run (see the module docstring): nuisance values drawn,
        true initial speed [m/s] and braking distance [m], sensor truths, spoiled runs.
    timings_s : dict of str to float
        Time spent per stage [s].
    rim_model : RimModel or None
        The measuring rim's true dynamics and outboard mass.
    """

    campaign_id: str
    campaign_dir: Path
    truth_dir: Path
    runs: pd.DataFrame
    timings_s: dict[str, float]
    rim_model: sensors.RimModel | None = None   # the rim's true dynamics and outboard mass


def _plan_bad_runs(n_runs: int, share: float, rng: np.random.Generator) -> dict[int, str]:
    """Run index -> bad kind, for ``round(share * n_runs)`` runs, the kinds taken in turn."""
    if not 0.0 <= share <= 1.0:
        raise ConfigError(describe("bad-run share must lie in [0, 1]", found=str(share)))
    n_bad = int(round(share * n_runs))
    runs = np.sort(rng.choice(n_runs, size=n_bad, replace=False))
    kinds = [BAD_KINDS[i] for i in rng.permutation(len(BAD_KINDS))]
    return {int(r): kinds[k % len(kinds)] for k, r in enumerate(rng.permutation(runs))}


def _campaign_config(campaign_id: str, strategies: Sequence[str], config: NuisanceConfig
                     ) -> dict[str, object]:
    return {
        "campaign_id": campaign_id,
        "site": SITE,
        "vehicle": VEHICLE,
        "track_heading_deg": float(config.track_heading_deg),
        "nominal_speed_kmh": float(config.nominal_speed_kmh),
        "reflector_gap_m": float(config.reflector_gap_m),
        "baseline_strategy": strategies[0],
        "can_time_offset_s": 0.0,
        "channel_map": "default",
        "strategies": {s: {"description": STRATEGY_DESCRIPTIONS[s]} for s in strategies},
        "held_constant": config.held_constant.to_toml(),
    }


def _write_parquet(path: Path, df: pd.DataFrame, units: dict[str, str]) -> None:
    table = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_metadata({b"unit": units.get(f.name, "").encode()}) for f in table.schema]
    table = table.cast(pa.schema(fields, metadata=table.schema.metadata))
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def _spoil(kind: str, run_dir: Path, rng: np.random.Generator,
           autobox_name: str = "autobox.mf4") -> str:
    """Damage a written run's files for ``kind``; return how (for the truth table)."""
    if kind == "truncated_mdf4":
        path = run_dir / autobox_name
        data = path.read_bytes()
        keep = int(len(data) * rng.uniform(0.3, 0.8))
        with atomic_path(path) as tmp:
            tmp.write_bytes(data[:keep])
        return f"{autobox_name} cut to {keep} of {len(data)} bytes"
    if kind == "garbage_rim_csv":
        path = run_dir / "rim.csv"
        head = b"".join(path.read_bytes().splitlines(keepends=True)[:2])
        junk = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
        with atomic_path(path) as tmp:
            tmp.write_bytes(head + junk)
        return "rim.csv: two header lines, then 4096 random bytes"
    return {
        "missing_reflector": "light barrier: the first reflector's pulse is absent",
        "unknown_strategy": f"run sheet names strategy {UNKNOWN_STRATEGY!r}, not in campaign.toml",
        "invalid_with_remark": f"valid = 0, remark {INVALID_REMARK!r}",
        "script_remark": f"remark {SCRIPT_REMARK!r}",
    }[kind]


def _reflector_passes(phys: PhysicsRun, widths_m: np.ndarray, skip_first: bool
                      ) -> tuple[tuple[float, float], ...]:
    truth = phys.truth
    x = np.asarray(phys.signals["x_m"], dtype=np.float64)
    passes = []
    for key, width in zip(("first_reflector", "trigger"), widths_m, strict=True):
        if key == "first_reflector" and skip_first:
            continue
        t_on = float(truth[f"t_{key}_s"])
        t_off = sensors.time_at_position(phys.time_s, x, float(truth[f"x_{key}_m"]) + width)
        passes.append((t_on, t_off))
    return tuple(passes)


@dataclass(frozen=True)
class _RealWorld:
    """The realistic sensors of one run: the campaign's and the run's test day's draws."""

    campaign: realistic.CampaignSensors
    day: realistic.DaySensors
    ranges: realistic.SensorRanges


def _simulate_run(row: pd.Series, bad_kind: str, correvit_base: float, run_dir: Path,
                  rng: np.random.Generator, cmap: ChannelMap, db: Database,
                  timings: dict[str, float], rim_model: sensors.RimModel,
                  mdf_version: str = "4.10", driver_rng: np.random.Generator | None = None,
                  real: _RealWorld | None = None, car: VehicleParams | None = None,
                  vbox: _VboxSetup | None = None
                  ) -> tuple[dict[str, object], pd.DataFrame]:
    """Simulate, instrument and write one run; return its truth row and true signals.

    ``real`` None gives the ideal sensors (:mod:`.sensors` alone), else the realistic ones
    (:mod:`.realistic`); ``car`` is the campaign's car (its tire and its drawn anti-roll rates).
    ``vbox`` adds a VBOX file (and, ``vbox.only``, writes nothing else).
    """
    car = car or VehicleParams()
    t0 = time.perf_counter()
    cond = RunConditions(**run_conditions_kwargs(row))
    driver_rng = driver_rng if driver_rng is not None else np.random.default_rng(0)
    # the clutch time first: in gear, the physics couples the engine until then
    t_clutch = clutch_time_s(cond.pre_trigger_s + cond.trigger_delay_s, driver_rng)
    cond = dataclasses.replace(cond, clutch_open_s=t_clutch)
    phys = simulate_run(cond, sample_rate_hz=SAMPLE_RATE_HZ, vehicle=car)
    t1 = time.perf_counter()
    sig, truth, t = phys.signals, phys.truth, np.asarray(phys.time_s, dtype=np.float64)
    height_change = realistic.bumper_height_change_m(sig["z_body_m"], sig["pitch_body_rad"],
                                                     CORREVIT_ARM_M, sig["road_z_bumper_m"])

    lb = sensors.LightBarrierModel()
    low_v, high_v = sensors.light_barrier_levels(lb, rng)
    widths = rng.uniform(*lb.reflector_width_m, 2)
    scale = (correvit_base * (1.0 + 0.002 * rng.standard_normal()) if real is None
             else real.day.correvit_scale_day * (1.0 + real.ranges.correvit_run_sd
                                                 * rng.standard_normal()))
    setup = sensors.AutoboxSetup(
        correvit_scale=float(scale),
        light_barrier_low_v=low_v, light_barrier_high_v=high_v,
        passes=_reflector_passes(phys, widths, skip_first=bad_kind == "missing_reflector"))
    autobox, dropouts = sensors.autobox_channels(t, sig, setup, rng,
                                                 sample_rate_hz=SAMPLE_RATE_HZ,
                                                 slope_pct=float(row["slope_pct"]))
    real_truth: dict[str, object] = {}
    if real is not None:
        real_truth = _realistic_autobox(autobox, dropouts, t, sig, truth, height_change,
                                        setup, real, rng, float(row["slope_pct"]))
    clock = sensors.RimClock(offset_s=float(rng.uniform(0.05, 0.6)),
                             drift_ppm=float(rng.uniform(-100.0, 100.0)),
                             start_error_s=float(np.clip(rng.normal(0.0, 0.03), -0.08, 0.08)),
                             sample_rate_hz=RIM_SAMPLE_RATE_HZ)
    rim_end_s = t[-1] - rng.uniform(0.1, 0.5)
    n_rim = int(np.floor((rim_end_s - clock.offset_s) * RIM_SAMPLE_RATE_HZ
                         * (1.0 + clock.drift_ppm * 1e-6))) + 1
    t_rim, rim = sensors.rim_channels(
        t, sig["fz_contact_fl_n"], sig["fx_contact_fl_n"], sig["a_x_mps2"],
        sig["speed_wheel_fl_mps"], clock, n_rim, rng, model=rim_model,
        frontend_delay_s=0.0 if real is None else real.campaign.rim_frontend_delay_s,
        a_z_wheel_mps2=None if real is None else sig["a_z_wheel_fl_mps2"])
    can = sensors.can_channels(sig, rng)
    can_phase_s = float(np.round(rng.uniform(0.0, CAN_PERIOD_S), 4))
    # the driver's own draws (steering, clutch): the other draws of the run stay as they were
    hands = driver_inputs(t, float(truth["t_brake_onset_s"]), str(row["gear"]), driver_rng,
                          t_clutch_s=t_clutch)
    can.update(hands.can_channels())
    t2 = time.perf_counter()

    start = row["start_utc"].to_pydatetime()
    rim_start = (row["start_utc"] + pd.Timedelta(seconds=clock.offset_s + clock.start_error_s)
                 ).round("ms").to_pydatetime()
    run_dir.mkdir(parents=True, exist_ok=True)
    autobox_name = autobox_file_name(mdf_version)
    only_vbox = vbox is not None and vbox.only
    if not only_vbox:
        write_autobox_mdf4(run_dir / autobox_name, t, autobox, cmap, start_time_utc=start,
                           version=mdf_version)
        write_rim_from_canonical(run_dir / "rim.csv", t_rim, rim, cmap,
                                 start_time_utc=rim_start, sample_rate_hz=RIM_SAMPLE_RATE_HZ)
    can_sel = t >= can_phase_s
    frames = frames_from_canonical(db, cmap, t[can_sel], {k: v[can_sel] for k, v in can.items()},
                                   period_s=CAN_PERIOD_S, message_periods_s=CAN_PERIODS_S)
    if real is not None:
        late = realistic.late_can_timestamps(frames.timestamps_s, rng,
                                             latency_s=real.campaign.can_latency_s,
                                             jitter_s=real.campaign.can_jitter_s)
        order = np.argsort(late, kind="stable")
        frames = dataclasses.replace(frames.take(order), timestamps_s=late[order])
    if not only_vbox:
        write_asc(run_dir / "can.asc", frames, start_time_utc=start)
    vbox_truth = {} if vbox is None else _write_vbox(vbox, run_dir, t, sig, truth, start, cmap)
    bad_detail = _spoil(bad_kind, run_dir, rng, autobox_name) if bad_kind else ""
    t3 = time.perf_counter()
    timings["physics"] += t1 - t0
    timings["sensors"] += t2 - t1
    timings["writing"] += t3 - t2

    x = np.asarray(sig["x_m"], dtype=np.float64)
    v = np.asarray(sig["speed_mps"], dtype=np.float64)
    invalid = autobox["correvit_valid"] == 0
    truth_row: dict[str, object] = {
        **{k: (float(val) if np.ndim(val) == 0 and not isinstance(val, str) else val)
           for k, val in truth.items()},
        "speed_at_trigger_mps": float(np.interp(truth["t_trigger_s"], t, v)),
        "braking_distance_from_x_m": float(np.interp(truth["t_standstill_s"], t, x)
                                           - truth["x_trigger_m"]),
        "correvit_scale": setup.correvit_scale,
        "correvit_dropouts": len(dropouts),
        "correvit_invalid_share": float(invalid.mean()),
        "correvit_invalid_between_reflectors": bool(invalid[
            (t >= truth["t_first_reflector_s"]) & (t <= truth["t_trigger_s"])].any()),
        "light_barrier_low_v": low_v,
        "light_barrier_high_v": high_v,
        "reflector_width_first_m": float(widths[0]),
        "reflector_width_trigger_m": float(widths[1]),
        "light_barrier_pulses": len(setup.passes),
        "rim_clock_offset_s": clock.offset_s,
        "rim_clock_drift_ppm": clock.drift_ppm,
        "rim_start_error_s": clock.start_error_s,
        "rim_start_utc": pd.Timestamp(rim_start),
        "rim_n_samples": n_rim,
        "can_first_frame_s": can_phase_s,
        **driver_truth(t, hands, t_trigger_s=float(truth["t_trigger_s"]),
                       t_standstill_s=float(truth["t_standstill_s"]),
                       t_brake_onset_s=float(truth["t_brake_onset_s"])),
        "autobox_start_utc": row["start_utc"],
        "duration_s": float(t[-1] - t[0]),
        "n_samples": int(t.size),
        "bad_detail": bad_detail,
        "ideal_sensors": real is None,
        **real_truth,
        **vbox_truth,
    }
    true_signals = pd.DataFrame({
        "time_s": t,
        "x_m": x,
        "speed_mps": v,
        "a_x_mps2": np.asarray(sig["a_x_mps2"], dtype=np.float64),
        "fz_contact_fl_n": np.asarray(sig["fz_contact_fl_n"], dtype=np.float64),
        "fx_contact_fl_n": np.asarray(sig["fx_contact_fl_n"], dtype=np.float64),
        **{f"slip_{w}": np.asarray(sig[f"slip_{w}"], dtype=np.float64) for w in sensors.WHEELS},
        **{f"{name}_{w}{unit}": np.asarray(sig[f"{name}_{w}{unit}"], dtype=np.float64)
           for name, unit in PER_WHEEL_TRUTH for w in sensors.WHEELS
           if f"{name}_{w}{unit}" not in ("fz_contact_fl_n", "fx_contact_fl_n")},
        "p_bmc_bar": np.asarray(sig["p_bmc_bar"], dtype=np.float64),
        "correvit_height_change_m": height_change,
    })
    truth_row.update(tire_truth(cond, sig, t, truth, car.tire))
    truth_row.update({"pad_friction_front": cond.pad_friction_front,
                      "pad_friction_rear": cond.pad_friction_rear,
                      "engine_inertia_reflected_kgm2": car.reflected_engine_inertia_kgm2(
                          cond.gear),
                      "anti_roll_rate_front_npm": car.anti_roll_rate_front_npm,
                      "anti_roll_rate_rear_npm": car.anti_roll_rate_rear_npm})
    return truth_row, true_signals


@dataclass(frozen=True)
class _VboxSetup:
    """The simulated VBOX of a run: its file's format, whether it is the run's only
    instrument, its parameters and its own random draws."""

    fmt: str
    only: bool
    params: gnss.GnssParams
    rng: np.random.Generator


def draw_gnss_params(rng: np.random.Generator, rate_hz: float, heading_deg: float
                     ) -> gnss.GnssParams:
    """A campaign's VBOX: its white noise from 0.015 to 0.04 m/s per sample (around the 0.027
    m/s of Racelogic's example file), a wandering part up to 0.008 m/s, the antenna 0.8 to
    1.1 m above the pitch axis, on the campaign's track heading."""
    return gnss.GnssParams(rate_hz=rate_hz, white_noise_mps=float(rng.uniform(0.015, 0.04)),
                           correlated_noise_mps=float(rng.uniform(0.0, 0.008)),
                           antenna_height_m=float(rng.uniform(0.8, 1.1)),
                           satellites=int(rng.integers(9, 21)), heading_deg=heading_deg)


def _write_vbox(vbox: _VboxSetup, run_dir: Path, t: np.ndarray, sig: dict[str, np.ndarray],
                truth: dict[str, float], start: datetime, cmap: ChannelMap
                ) -> dict[str, object]:
    """Write the run's VBOX file (its trigger input sees the braking reflector, as the
    Autobox's light barrier does); return its truth columns."""
    rec = gnss.vbox_signals(t, np.asarray(sig["speed_mps"], np.float64),
                            np.asarray(sig["pitch_body_rad"], np.float64),
                            np.asarray(sig["a_x_mps2"], np.float64), record_start_utc=start,
                            t_trigger_s=float(truth["t_trigger_s"]),
                            t_standstill_s=float(truth["t_standstill_s"]),
                            params=vbox.params, rng=vbox.rng)
    write = write_vbo if vbox.fmt == "vbo" else write_vbb
    write(run_dir / f"vbox.{vbox.fmt}", rec.time_s, rec.channels,
          start_time_utc=rec.start_time_utc, channel_map=cmap)
    p = vbox.params
    return {"vbox_format": vbox.fmt, "vbox_only": vbox.only,
            "vbox_start_utc": pd.Timestamp(rec.start_time_utc),
            "vbox_trigger_true_s": rec.truth["t_trigger_s"],
            "vbox_antenna_distance_m": rec.truth["antenna_distance_m"],
            "vbox_antenna_pitch_distance_m": rec.truth["antenna_pitch_distance_m"],
            "vbox_rate_hz": p.rate_hz, "vbox_white_noise_mps": p.white_noise_mps,
            "vbox_correlated_noise_mps": p.correlated_noise_mps,
            "vbox_antenna_height_m": p.antenna_height_m}


def _realistic_autobox(autobox: dict[str, np.ndarray], dropouts: list[sensors.Dropout],
                       t: np.ndarray, sig: dict[str, np.ndarray], truth: dict[str, float],
                       height: np.ndarray, setup: sensors.AutoboxSetup, real: _RealWorld,
                       rng: np.random.Generator, slope_pct: float) -> dict[str, object]:
    """Replace the ideal light barrier and Correvit of ``autobox`` by the realistic ones (in
    place, with ``dropouts``); return their truth-table columns."""
    c, r = real.campaign, real.ranges
    lb = sensors.LightBarrierModel()
    speeds = [float(np.interp(t_on, t, sig["speed_mps"])) for t_on, _ in setup.passes]
    autobox["light_barrier_v"], sun_v = realistic.light_barrier_v(
        t, setup.passes, speeds, rng, low_v=setup.light_barrier_low_v,
        high_v=setup.light_barrier_high_v, tau_s=c.lb_tau_s, beam_width_m=c.lb_beam_width_m,
        noise_sd_v=lb.noise_sd_v, sunlight_max_v=r.lb_sunlight_max_v,
        sunlight_period_s=r.lb_sunlight_period_s)
    speed, valid, drops = realistic.correvit(
        t, sig["speed_mps"], height, rng, scale=setup.correvit_scale,
        latency_s=c.correvit_latency_s, height_per_m=c.correvit_height_per_m,
        noise_sd_mps=c.correvit_noise_sd_mps, noise_tau_s=c.correvit_noise_tau_s,
        sample_rate_hz=SAMPLE_RATE_HZ)
    autobox["speed_correvit_mps"], autobox["correvit_valid"] = speed, valid
    dropouts[:] = drops
    # the accelerometer tilts with the body's true pitch (tires included), not the pitch the
    # suspension travels alone give
    autobox["a_x_body_mps2"] = sensors.analog("a_x_body_mps2", sensors.longitudinal_specific_force(
        np.asarray(sig["a_x_mps2"]), np.asarray(sig["pitch_body_rad"]), slope_pct), rng)
    braking = (t >= truth["t_trigger_s"]) & (t <= truth["t_standstill_s"])
    gap = (t >= truth["t_first_reflector_s"]) & (t <= truth["t_trigger_s"])
    return {"light_barrier_sunlight_v": sun_v,
            # the scale the 5 m calibration sees: at the body's height over the gap
            "correvit_scale_gap": setup.correvit_scale * (1.0 - c.correvit_height_per_m
                                                          * float(height[gap].mean())),
            "correvit_height_change_mean_m": float(height[braking].mean()),
            "correvit_height_change_max_m": float(height[braking].max()),
            "reflector_gap_true_m": real.day.reflector_gap_true_m,
            "correvit_scale_day": real.day.correvit_scale_day,
            "trigger_delay_day_s": real.day.trigger_delay_day_s,
            **c.truth()}


def _realistic_conditions(runs: pd.DataFrame, days: list[realistic.DaySensors],
                          ranges: realistic.SensorRanges, rng: np.random.Generator) -> None:
    """The physics' conditions the realistic world changes, in place: the day's true reflector
    gap, and the braking machine's start after the trigger (the day's delay and its scatter)."""
    day = runs["day_index"].to_numpy()
    runs["reflector_gap_m"] = [days[d].reflector_gap_true_m for d in day]
    delay = np.array([days[d].trigger_delay_day_s for d in day])
    runs["trigger_delay_s"] = np.clip(
        delay + ranges.trigger_delay_run_sd_s * rng.standard_normal(len(runs)), 0.005, None)


def _runsheet(draws: CampaignDraws, bad: dict[int, str], rng: np.random.Generator
              ) -> pd.DataFrame:
    r = draws.runs
    remarks = np.where(rng.uniform(size=len(r)) < 0.15,
                       np.array(BENIGN_REMARKS, dtype=object)[
                           rng.integers(0, len(BENIGN_REMARKS), len(r))], "")
    sheet = pd.DataFrame({
        "run_id": r["run_id"],
        "start_utc": r["start_utc"],
        "strategy": r["strategy"],
        "driver": r["driver"],
        "gear": r["gear"],
        "tire_pressure_bar": r["tire_pressure_sheet_bar"],
        "tire_temp_degc": r["tire_temp_sheet_degc"],
        "road_condition": r["road_condition"],
        "road_type": r["road_type"],
        "pavement_temp_degc": r["pavement_temp_sheet_degc"],
        "slope_pct": r["slope_sheet_pct"],
        "valid": 1,
        "remarks": remarks,
    })
    for i, kind in bad.items():
        if kind == "unknown_strategy":
            sheet.loc[i, "strategy"] = UNKNOWN_STRATEGY
        elif kind == "invalid_with_remark":
            sheet.loc[i, ["valid", "remarks"]] = [0, INVALID_REMARK]
        elif kind == "script_remark":
            sheet.loc[i, "remarks"] = SCRIPT_REMARK
    return sheet


_TRUTH_UNITS = {
    "time_s": "s", "x_m": "m", "speed_mps": "m/s", "a_x_mps2": "m/s^2", "fz_contact_fl_n": "N",
    "fx_contact_fl_n": "N", "slip_fl": "1", "slip_fr": "1", "slip_rl": "1", "slip_rr": "1",
}


def _units_of(columns: Sequence[str]) -> dict[str, str]:
    """Units of truth columns from their suffixes (``_mps`` -> m/s ...)."""
    suffixes = {"_mps": "m/s", "_kmh": "km/h", "_mps2": "m/s^2", "_m": "m", "_s": "s",
                "_degc": "degC", "_deg": "deg", "_bar": "bar", "_barps": "bar/s", "_pct": "%",
                "_hpa": "hPa", "_kgpm3": "kg/m^3", "_ppm": "ppm", "_v": "V", "_n": "N",
                "_m2ps": "m^2/s", "_j": "J", "_kg": "kg", "_npm": "N/m", "_nspm": "N s/m",
                "_hz": "Hz"}
    out = {}
    for c in columns:
        for suf, unit in sorted(suffixes.items(), key=lambda kv: -len(kv[0])):
            if c.endswith(suf):
                out[c] = unit
                break
    return out


def simulate_campaign(
    out_dir: str | PathLike[str],
    *,
    n_runs: int,
    strategies: Sequence[str] = ("hard", "soft", "wlc"),
    seed: int,
    road_condition: str | Sequence[str] = "dry",
    days: int = 1,
    nuisance_spread: float = 1.0,
    bad_run_share: float = 0.0,
    order: str = "interleaved",
    campaign_id: str | None = None,
    violation_share: float = 0.05,
    write_frf: bool = True,
    mdf_version: str = "4.10",
    ideal_sensors: bool = False,
    gear: str = "N",
    tire: TireParams | None = None,
    vehicle_ranges: VehicleRanges | None = None,
    pad_friction_range: float = 0.15,
    vbox: str | None = None,
    vbox_only: bool = False,
    vbox_rate_hz: float = 100.0,
    sensor_ranges: realistic.SensorRanges | None = None,
    stop_position_share: float = 0.0,
    overwrite: bool = False,
    progress: PROGRESS | None = None,
) -> CampaignTruth:
    """Simulate a campaign and write it, with its ground truth, below ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Folder that receives ``<campaign_id>/`` and ``_truth/<campaign_id>/``.
    n_runs : int
        Number of runs, spread evenly over ``days`` test days.
    strategies : sequence of str
        Damper strategies (``hard``, ``soft``, ``wlc``); the first is the baseline.
    seed : int
        Seed of every draw; the same seed gives byte-identical files.
    road_condition : str or sequence of str
        ``dry`` or ``wet`` for all days, or one per day.
    days : int
        Number of test days.
    nuisance_spread : float
        Factor on every nuisance scatter and drift (0: only the strategy varies).
    bad_run_share : float
        Share of runs spoiled on purpose, one of :data:`BAD_KINDS` each, in turn.
    order : str
        ``interleaved`` (randomised complete blocks) or ``blocked`` (strategies one after the
        other each day, confounded with the drift).
    campaign_id : str, optional
        Defaults to ``<first day>_griesheim-sim<seed>``.
    violation_share : float
        Share of runs (among those not spoiled) with a held-constant value outside its window.
    write_frf : bool
        Write ``transfer/rim_fz_frf.csv``, the 4-post rig's measurement of the rim's true
        dynamics (else the folder has none and the processing falls back to its default).
    mdf_version : str
        ``"4.10"`` (``autobox.mf4``) or an MDF 3 version such as ``"3.30"`` (``autobox.mdf``,
        the archive format of older ControlDesk versions): the same channels, samples and
        start time either way, so that the same seed gives twin campaigns.
    ideal_sensors : bool
        The sensors as the estimators assume them (:mod:`.sensors` alone: logistic light-barrier
        edges, a Correvit of white noise without latency, exactly the nominal reflector gap, CAN
        frames on time, the rim's delay in its dynamics); default False, the sensors as they
        are (:mod:`.realistic`), with every drawn sensor parameter in the truth table.
    gear : str
        The gear the campaign brakes in (its held-constant window): ``"N"``, or ``"3"`` /
        ``"2"``, where the engine's inertia acts on the front wheels until the driver opens the
        clutch (at a drawn time around the brake onset, sent on CAN).
    tire : TireParams, optional
        The simulated tire (default: the Magic Formula set with the carcass transient; with
        ``TireParams(curve="burckhardt", transient="relaxation")`` the world of the
        estimators' own models).
    vehicle_ranges : VehicleRanges, optional
        What is drawn of the car once per campaign (the anti-roll rates of the front bar and
        the rear torsion beam); the draws are in the truth table.
    pad_friction_range : float
        Each run's pad friction, per axle, is Table 3.1's times a factor uniform in
        ``1 ± pad_friction_range`` (times ``nuisance_spread``) [1].
    vbox : str, optional
        ``"vbo"`` or ``"vbb"``: every run also gets a VBOX file (``vbox.vbo``, ``vbox.vbb``),
        its trigger input wired to the braking reflector's light barrier
        (:mod:`brake_campaign.synthetic.physical.gnss`; the campaign's VBOX drawn by
        :func:`draw_gnss_params`, the ``vbox_*`` columns of the truth).
    vbox_only : bool
        The VBOX is the runs' only instrument: no Autobox recording, rim export nor CAN log
        (a lab that tests with a VBOX alone); needs ``vbox`` and no ``bad_run_share``.
    vbox_rate_hz : float
        The VBOX's rate [Hz] (100: a VBOX 3i).
    sensor_ranges : SensorRanges, optional
        The ranges the realistic sensors are drawn from (default :class:`.realistic
        .SensorRanges`; :func:`.sensor_file.load_sensor_ranges` reads them from a TOML file).
    stop_position_share : float
        Share of runs whose stop position the team taped (the run sheet's optional column
        ``stop_position_m``: the true distance from the braking reflector to standstill, off
        by up to ±0.01 m, uniform); 0 leaves the column out.
    overwrite : bool
        Replace an existing campaign folder and truth of the same id (else it is an error).
    progress : callable, optional
        Called as ``progress(done, total, run_id)`` after every run.

    Returns
    -------
    CampaignTruth
        The folders written, the truth table and the time spent per stage [s].
    """
    unknown = [s for s in strategies if s not in STRATEGY_DESCRIPTIONS]
    if unknown:
        raise ConfigError(describe("unknown strategy", expected=", ".join(STRATEGY_DESCRIPTIONS),
                                   found=", ".join(unknown)))
    strategies = tuple(strategies)
    autobox_file_name(mdf_version)  # an unknown version fails before anything is written
    if vbox not in (None, "vbo", "vbb") or (vbox_only and (vbox is None or bad_run_share)):
        raise ConfigError(describe("a VBOX file is vbo or vbb; a VBOX-only campaign needs one "
                                   "and no spoiled runs", found=f"vbox={vbox!r}, "
                                   f"vbox_only={vbox_only}, bad_run_share={bad_run_share}"))
    seq = np.random.SeedSequence(seed)
    # the first four children are those of spawn(4): the driver's draws came later, and the
    # sensors' after them
    plan_seq, nuisance_seq, runs_seq, rim_seq, driver_seq = seq.spawn(5)
    (sensor_seq,) = seq.spawn(1)
    (vehicle_seq,) = seq.spawn(1)
    car = (vehicle_ranges or VehicleRanges()).draw(np.random.default_rng(vehicle_seq),
                                                   VehicleParams(tire=tire or TireParams()))
    (vbox_seq,) = seq.spawn(1)  # after the others: a campaign without a VBOX stays as it was
    plan_rng = np.random.default_rng(plan_seq)
    bad = _plan_bad_runs(n_runs, bad_run_share, plan_rng)
    config = NuisanceConfig(
        n_runs=n_runs, strategies=strategies, days=days,
        road_condition=road_condition if isinstance(road_condition, str) else tuple(road_condition),
        spread=nuisance_spread, violation_share=violation_share, order=order,
        excluded_from_violations=frozenset(bad), held_constant=HeldConstant(gear=(gear,)),
        pad_friction_range=pad_friction_range)
    draws = draw_campaign(config, np.random.default_rng(nuisance_seq))
    sensor_rng = np.random.default_rng(sensor_seq)
    ranges = sensor_ranges or realistic.SensorRanges()
    real_campaign = None if ideal_sensors else realistic.draw_campaign_sensors(sensor_rng, ranges)
    cid = campaign_id or f"{draws.days[0].isoformat()}_griesheim-sim{seed}"
    problem = id_problem(cid)
    if problem:
        raise ConfigError(describe(f"bad campaign id: {problem}"))

    out_dir = Path(out_dir)
    campaign_dir = out_dir / cid
    truth_dir = out_dir / TRUTH_FOLDER / cid
    for d in (campaign_dir, truth_dir):
        if d.exists():
            if not overwrite:
                raise ConfigError(describe("campaign already exists (overwrite=True, or "
                                           "--overwrite, replaces it)", file=d))
            shutil.rmtree(d)
    (campaign_dir / "can").mkdir(parents=True)
    (campaign_dir / "runs").mkdir()
    (truth_dir / "signals").mkdir(parents=True)

    cmap = load_channel_map("default")
    dbc = resource_dir("data_schema") / "vehicle.dbc"
    with atomic_path(campaign_dir / "can" / "vehicle.dbc") as tmp:
        shutil.copyfile(dbc, tmp)
    db = cantools.database.load_file(str(dbc), strict=True)
    if not isinstance(db, cantools.database.can.Database):
        raise ConfigError(describe("not a CAN database", file=dbc))
    toml_path = campaign_dir / "campaign.toml"
    write_campaign_toml(toml_path, parse_campaign_config(_campaign_config(cid, strategies, config),
                                                         file=toml_path))
    write_weather(campaign_dir / "weather.csv", draws.weather)
    rim_rng = np.random.default_rng(rim_seq)
    dynamics = draw_rim_dynamics(rim_rng)
    if real_campaign is not None:   # the delay is the front end's, common to Sync and forces
        dynamics = dataclasses.replace(dynamics, delay_s=0.0)
    rig = rig_measurement(dynamics, rim_rng)
    # the rim turns with the FL wheel: its torque is the force times that wheel's radius
    rim_model = sensors.RimModel(outboard_mass_kg=dynamics.outboard_mass_kg, transfer=dynamics,
                                 r_eff_m=car.r_eff_m)
    if write_frf:
        (campaign_dir / "transfer").mkdir()
        with atomic_path(campaign_dir / "transfer" / "rim_fz_frf.csv") as tmp:
            write_frf_csv(tmp, rig.frequency_hz, rig.h)
    f_true = np.arange(0.0, 200.0 + 1e-9, 0.25)
    with atomic_path(truth_dir / "rim_fz_frf_true.csv") as tmp:
        write_frf_csv(tmp, f_true, dynamics.frf(f_true))
    rim_truth = {**dynamics.truth(), **rig.truth(), "rim_frf_written": bool(write_frf)}
    sheet = _runsheet(draws, bad, plan_rng)

    correvit_base = float(plan_rng.uniform(0.97, 1.03))
    real_days: list[realistic.DaySensors] = []
    if real_campaign is not None:
        real_days = realistic.draw_day_sensors(len(draws.days), correvit_base,
                                               config.reflector_gap_m, sensor_rng, ranges)
        _realistic_conditions(draws.runs, real_days, ranges, sensor_rng)
    timings = {"physics": 0.0, "sensors": 0.0, "writing": 0.0}
    run_seqs = runs_seq.spawn(n_runs)
    driver_seqs = driver_seq.spawn(n_runs)
    vbox_campaign_seq, *vbox_seqs = vbox_seq.spawn(n_runs + 1)
    gnss_params = None if vbox is None else draw_gnss_params(
        np.random.default_rng(vbox_campaign_seq), vbox_rate_hz, config.track_heading_deg)
    rows = []
    for i, row in draws.runs.iterrows():
        rid = str(row["run_id"])
        kind = bad.get(int(i), "")
        real = (None if real_campaign is None else
                _RealWorld(real_campaign, real_days[int(row["day_index"])], ranges))
        truth_row, true_signals = _simulate_run(row, kind, correvit_base,
                                                campaign_dir / "runs" / rid,
                                                np.random.default_rng(run_seqs[int(i)]),
                                                cmap, db, timings, rim_model, mdf_version,
                                                np.random.default_rng(driver_seqs[int(i)]),
                                                real, car, None if gnss_params is None
                                                else _VboxSetup(vbox or "vbo", vbox_only,
                                                                gnss_params, np.random
                                                                .default_rng(vbox_seqs[int(i)])))
        t0 = time.perf_counter()
        _write_parquet(truth_dir / "signals" / f"{rid}.parquet", true_signals, _TRUTH_UNITS)
        timings["writing"] += time.perf_counter() - t0
        rows.append({**truth_row, **rim_truth, "bad_kind": kind,
                     "strategy_sheet": sheet.loc[i, "strategy"],
                     "valid_sheet": int(sheet.loc[i, "valid"]),
                     "remarks_sheet": sheet.loc[i, "remarks"]})
        if progress is not None:
            progress(int(i) + 1, n_runs, rid)

    if stop_position_share > 0:
        taped = plan_rng.uniform(size=n_runs) < stop_position_share
        error = plan_rng.uniform(-STOP_TAPE_M, STOP_TAPE_M, n_runs)
        sheet["stop_position_m"] = [float(r["braking_distance_m"]) + e if t else np.nan
                                    for r, t, e in zip(rows, taped, error, strict=True)]
    write_runsheet(campaign_dir / "runsheet.csv", sheet)
    physics_truth = pd.DataFrame(rows)
    overlap = [c for c in physics_truth.columns if c in draws.runs.columns]
    runs = pd.concat([draws.runs.reset_index(drop=True),
                      physics_truth.drop(columns=overlap)], axis=1).copy()   # one block a dtype
    runs.insert(0, "campaign_id", cid)
    runs["correvit_scale_campaign"] = correvit_base
    runs["nominal_speed_mps"] = config.nominal_speed_kmh / 3.6
    runs["bad"] = runs["bad_kind"] != ""
    _write_parquet(truth_dir / "runs.parquet", runs, _units_of(list(runs.columns)))
    return CampaignTruth(campaign_id=cid, campaign_dir=campaign_dir, truth_dir=truth_dir,
                         runs=runs, timings_s=timings, rim_model=rim_model)


def read_truth(out_dir: str | PathLike[str], campaign_id: str) -> pd.DataFrame:
    """The truth table ``<out_dir>/_truth/<campaign_id>/runs.parquet``."""
    return pd.read_parquet(Path(out_dir) / TRUTH_FOLDER / campaign_id / "runs.parquet")


def read_true_signals(out_dir: str | PathLike[str], campaign_id: str, run_id: str
                      ) -> pd.DataFrame:
    """A run's true signals ``<out_dir>/_truth/<campaign_id>/signals/<run_id>.parquet``."""
    return pd.read_parquet(Path(out_dir) / TRUTH_FOLDER / campaign_id / "signals"
                           / f"{run_id}.parquet")

