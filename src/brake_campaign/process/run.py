"""One entry point: a run's canonical signals in, its metrics, QC flags and events out.

:func:`process_run` strings the pure steps of the chain (the ``steps`` module of every folder of
:mod:`brake_campaign.process`) together, each a function of the run's inputs and the frozen results
of the steps before it, in the manner of pvlib's ModelChain. It reads nothing from disk except a
transfer-function CSV when given its path. Channels that are absent or all NaN are skipped with a QC
flag saying what could not be computed; only an unusable time base raises.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from brake_campaign.campaign.vehicle import VehicleConfig, default_vehicle
from brake_campaign.process import qc
from brake_campaign.process.base import Metrics, Part, RunInputs
from brake_campaign.process.budget.steps import uncertainty_step
from brake_campaign.process.columns import WHEELS, empty_metrics
from brake_campaign.process.conditions.nuisance import NuisanceValue
from brake_campaign.process.conditions.steps import driver_step, nuisance_step
from brake_campaign.process.forces.steps import (
    force_balance_step,
    force_inputs,
    front_brake_factor_step,
    lag_step,
    levers_step,
    load_dynamics_step,
    mu_slip_step,
    rim_check_step,
    wheel_forces_step,
    wheel_speed_step,
)
from brake_campaign.process.options import ProcessOptions
from brake_campaign.process.speed.steps import (
    calibration_step,
    force_calibration,
    kinematics_step,
    latency_step,
    light_barrier_step,
    onset_step,
    pressure_step,
)
from brake_campaign.process.wheels.rim_inverse import RimFrfArg
from brake_campaign.process.wheels.steps import abs_step, damper_step, rim_step, slip_step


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


def process_run(
    signals: pd.DataFrame, *, reflector_gap_m: float, nominal_speed_mps: float,
    runsheet_row: Mapping[str, Any], weather: Mapping[str, Any] | None,
    held_constant: Mapping[str, Any], track_heading_deg: float, rim_frf: RimFrfArg = None,
    options: ProcessOptions | None = None, vehicle: VehicleConfig | None = None,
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
        Weather at the run start (see
        :func:`brake_campaign.process.conditions.nuisance.weather_values`).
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

    >>> from brake_campaign.process import ProcessOptions, process_run
    >>> from brake_campaign.synthetic.analytic_run import analytic_run
    >>> signals, truth = analytic_run()  # ideal sensors: processed as such
    >>> result = process_run(
    ...     signals, reflector_gap_m=5.0, nominal_speed_mps=100 / 3.6,
    ...     runsheet_row={"run_id": "r001", "strategy": "hard", "gear": "N"}, weather=None,
    ...     held_constant={}, track_heading_deg=72.0,
    ...     options=ProcessOptions.for_ideal_sensors())
    >>> round(result.metrics["braking_distance_m"], 2), round(truth.braking_distance_m, 2)
    (44.78, 44.78)
    >>> result.qc_status, [flag.split(":")[0] for flag in result.qc_flags]
    ('warn', ['weather_missing', 'anti_roll_unknown'])
    >>> sorted(e["kind"] for e in result.events)[:3]
    ['abs_first_release_fl', 'abs_first_release_fr', 'abs_first_release_rl']
    """
    o = options or ProcessOptions()
    veh = vehicle or default_vehicle()
    run_id = runsheet_row.get("run_id")
    signals, dead = _without_dead_wheel_speeds(signals)
    inp = RunInputs.from_frame(signals, o, None if run_id is None else str(run_id))
    edges = light_barrier_step(inp, reflector_gap_m=reflector_gap_m, vehicle=veh)
    cal = calibration_step(inp, edges, reflector_gap_m=reflector_gap_m, vehicle=veh)
    kin = kinematics_step(inp, edges, cal, nominal_speed_mps=nominal_speed_mps,
                          reflector_gap_m=reflector_gap_m)
    pressure = pressure_step(inp, kin)
    onset = onset_step(inp, cal, kin, pressure, nominal_speed_mps=nominal_speed_mps)
    latency = latency_step(inp, cal, kin, pressure)
    # the kinematics and budgets stay the run's own (the campaign's pooling corrects them);
    # the slips, the rim and the forces read the speed corrected for the Correvit's height
    cal_f = force_calibration(inp, cal, latency, vehicle=veh)
    abs_ = abs_step(inp, kin)
    slip = slip_step(inp, cal_f, kin)
    dampers = damper_step(inp, kin, strategy=str(runsheet_row.get("strategy") or ""),
                          damper_ratios=tuple(float(x) for x in veh.damper_ratios()))
    rim = rim_step(inp, cal_f, kin, rim_frf=rim_frf)
    budget = uncertainty_step(inp, edges, cal, kin, pressure, abs_, latency,
                              reflector_gap_m=reflector_gap_m,
                              nominal_speed_mps=nominal_speed_mps, vehicle=veh)
    driver = driver_step(inp, kin, pressure, runsheet_row=runsheet_row)
    parts: list[Part] = [dead, edges, cal, kin, pressure, onset, latency, abs_, slip, dampers,
                         rim, budget, driver]
    metrics = _merged_metrics(parts)
    nuisance = nuisance_step(inp, kin, metrics, runsheet_row=runsheet_row, weather=weather,
                             held_constant=held_constant, track_heading_deg=track_heading_deg)
    parts.append(nuisance)
    metrics.update(nuisance.metrics)
    shared = force_inputs(inp, cal_f, kin, rim, driver, vehicle=veh, runsheet_row=runsheet_row)
    speeds = wheel_speed_step(inp, shared, front_brake_factor_step(inp, shared, abs_, None,
                                                                   vehicle=veh), vehicle=veh)
    brakes = front_brake_factor_step(inp, shared, abs_, speeds, vehicle=veh)
    forces = wheel_forces_step(inp, cal_f, shared, speeds, dampers, brakes, vehicle=veh,
                               runsheet_row=runsheet_row, conditions=metrics)
    mu_slip = mu_slip_step(inp, cal_f, kin, abs_, shared, forces, vehicle=veh)
    force_parts: list[Part] = [
        brakes, speeds, forces, load_dynamics_step(inp, cal_f, shared, forces, vehicle=veh),
        rim_check_step(inp, shared, forces, vehicle=veh),
        force_balance_step(inp, cal_f, shared, forces, vehicle=veh, conditions=metrics),
        mu_slip, lag_step(inp, cal_f, kin, abs_, shared, forces, mu_slip, vehicle=veh),
        levers_step(kin, onset, pressure.features.t_rise_s)]
    parts += force_parts
    for part in force_parts:
        metrics.update(part.metrics)
    flags = [f for part in parts for f in part.flags]
    metrics["transfer_function"] = rim.transfer_function_used
    metrics["correvit_calibration"] = o.correvit_calibration
    metrics["correvit_latency_mode"] = o.correvit_latency
    metrics["qc_status"] = qc.qc_status(flags)
    metrics["qc_flags"] = "\n".join(flags)
    events = sorted((e for part in parts for e in part.events), key=lambda e: e["time_s"])
    derived = {"time_s": inp.t}
    for part in parts:
        derived.update(part.derived)
    return RunResult(metrics=metrics, qc_flags=flags, events=events,
                     derived=pd.DataFrame(derived),
                     transfer_function_used=rim.transfer_function_used,
                     nuisance=dict(nuisance.values))


#: the Correvit's speed must span more than this [m/s] for a constant wheel speed to be a dead
#: sensor rather than a car at rest (any braking run spans tens of m/s)
_MOVING_SPAN_MPS = 1.0


def _without_dead_wheel_speeds(signals: pd.DataFrame) -> tuple[pd.DataFrame, Part]:
    """``signals`` without the CAN wheel speeds that do not change through a run in which the
    car moves (a dead sensor, a DBC scale of 0: slip 1.0 and a negative CAN latency with the
    run ok), and the Part whose flag says which; they then read as absent."""
    moving = True
    if "speed_correvit_mps" in signals.columns:
        v = signals["speed_correvit_mps"].to_numpy(dtype=np.float64, na_value=np.nan)
        moving = bool(np.isfinite(v).any()) and float(np.nanmax(v) - np.nanmin(v)) > \
            _MOVING_SPAN_MPS
    dead = []
    for w in WHEELS:
        name = f"speed_wheel_{w}_mps"
        if moving and name in signals.columns:
            x = signals[name].to_numpy(dtype=np.float64, na_value=np.nan)
            if np.isfinite(x).any() and np.nanmax(x) == np.nanmin(x):
                dead.append((name, float(np.nanmax(x))))
    if not dead:
        return signals, Part()
    text = ", ".join(f"{name} constant at {value:g} m/s" for name, value in dead)
    return (signals.drop(columns=[name for name, _ in dead]),
            Part(flags=(qc.flag("wheel_speed_dead", f"{text} while the car moves: left out"),)))


def _merged_metrics(parts: list[Part]) -> Metrics:
    """The runs-table row so far: every column of the registry, then what the steps found."""
    m = empty_metrics()
    for part in parts:
        m.update(part.metrics)
    return m
