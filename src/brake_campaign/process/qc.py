"""QC flags of a processed run: short machine-readable codes with a human sentence.

A flag reads ``"<code>: <text>"``, e.g. ``"k_out_of_bounds: calibration factor 1.041
outside ±3 %"``. :data:`QC_CODES` lists every code with its severity: ``fail`` means the
braking metrics of the run cannot be trusted (the run is not compared), ``warn`` that a value
is doubtful or a part of the processing could not be done, ``note`` what a value means that
the reader must know (a peak slip that is only a lower bound): a note does not change the run's
status.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

Severity = Literal["fail", "warn", "note"]

QC_CODES: dict[str, tuple[Severity, str]] = {
    "light_barrier_missing": ("fail", "no light-barrier signal"),
    "pulse_count": ("fail", "not exactly two reflector pulses"),
    "reflector_gap_mismatch": ("fail", "second pulse not reflector_gap_m after the first"),
    "k_out_of_bounds": ("warn", "calibration factor outside its bound"),
    "correvit_missing": ("fail", "no Correvit speed"),
    "correvit_dropout_in_gap": ("warn", "Correvit dropout between the reflector edges"),
    "correvit_dropout_long": ("warn", "Correvit dropout longer than the bridging limit"),
    "no_standstill": ("fail", "the vehicle does not come to a standstill in the recording"),
    "no_mfdd_window": ("warn", "speed never crosses the MFDD window"),
    "pressure_missing": ("warn", "no brake-pressure signal"),
    "abs_missing": ("warn", "ABS valve bits absent"),
    "abs_impossible_state": ("warn", "inlet open and outlet open at once"),
    "wheel_speed_missing": ("warn", "CAN wheel speed absent; no slip"),
    "wheel_speed_dead": ("warn", "a CAN wheel speed constant through a run in which the car "
                                 "moves (a dead sensor, a DBC scale of 0): left out"),
    "rim_missing": ("warn", "measuring-rim channels absent; no wheel-load estimate"),
    "rim_gaps": ("warn", "measuring-rim channels have gaps inside the recording"),
    "rim_start_corrected": ("warn", "the rim's start time was off by whole seconds and was "
                                    "corrected from the brake onset and the wheel vibration"),
    "out_of_range": ("warn", "samples outside their channel's valid range "
                             "(data_schema/channels.toml) were set to NaN"),
    "start_mismatch": ("warn", "the run sheet's start_utc is far from the recording's start "
                               "(local time for UTC?): the weather is taken at the run "
                               "sheet's time"),
    "wheel_accel_missing": ("warn", "vertical wheel acceleration absent; no inertia term"),
    "damper_missing": ("warn", "damper displacement absent; no damper velocity"),
    "damper_can_missing": ("warn", "CAN damper currents and mode absent; strategy unchecked"),
    "damper_fault": ("warn", "damper controller reported a fault"),
    "damper_mode_current_mismatch": ("warn", "damper mode and currents disagree"),
    "strategy_mismatch": ("fail", "the strategy run differs from the run sheet"),
    "gear_mismatch": ("warn", "the gear engaged on the CAN bus differs from the run sheet"),
    "held_constant_violation": ("warn", "a held-constant parameter outside its window"),
    "held_constant_unknown": ("warn", "a held-constant parameter could not be determined"),
    "weather_missing": ("warn", "no weather values at the run start"),
    "disc_temp_missing": ("warn", "no disc temperature"),
    "wheel_load_missing": ("warn", "suspension travel absent; no wheel load at that wheel"),
    "wheel_inertia_gear": ("warn", "no wheel inertia for the run's gear; the neutral one used"),
    "braking_force_balance": ("warn", "sum of the braking forces off m a + drag beyond 5 %"),
    "brake_factor_table": ("warn", "a brake factor is vehicle.toml's constant, not calibrated "
                                   "on the run: braking forces and mu carry the pads' friction"),
    "anti_roll_unknown": ("note", "an axle's anti-roll rate neither in vehicle.toml nor "
                                  "estimated: its wheel loads carry no anti-roll term"),
    "slip_opt_unbracketed": ("note", "the run's slips do not bracket the fitted peak: "
                                     "slip_opt's interval is a bound only"),
    "edge_fit_failed": ("warn", "light-barrier front-end fit not usable; midpoint crossings"),
    "light_barrier_prior_off": ("warn", "the pulses contradict the light barrier's "
                                        "calibration; refitted with the wide priors"),
    "correvit_height_uncorrected": ("warn", "no suspension travels: neither the Correvit's "
                                            "height nor the pitch known"),
    "latency_not_estimated": ("warn", "no estimate of the Correvit's latency from this run"),
    "correvit_height_unbounded": ("warn", "the Correvit's height sensitivity neither "
                                          "calibrated, estimated nor bounded"),
    "k_deviates_from_day": ("warn", "the run's own factor lies off the test day's pooled one"),
    "no_measured_frf": ("warn", "no measured rim response: Newton at the wheel instead"),
    "vbox_only": ("warn", "a run of a VBOX alone: no wheel loads, ABS cycles, pressure or 5 m "
                          "calibration"),
    "vbox_no_stop": ("fail", "the VBOX file holds no brake stop to standstill"),
    "vbox_several_stops": ("warn", "the VBOX file holds several brake stops; the fastest is the "
                                   "run's"),
    "vbox_not_aligned": ("warn", "the VBOX could not be put on the Autobox's clock by the trigger "
                                 "edge"),
    "gnss_correvit_distance": ("warn", "the GNSS and the Correvit distance differ beyond twice "
                                       "their combined uncertainty"),
}


def flag(code: str, text: str) -> str:
    """One flag string ``"<code>: <text>"``; ``code`` must be in :data:`QC_CODES`."""
    if code not in QC_CODES:
        raise KeyError(f"unknown QC code {code!r}; known: {sorted(QC_CODES)}")
    return f"{code}: {text}"


def flag_code(flag_text: str) -> str:
    """The code of a flag string."""
    return flag_text.split(":", 1)[0]


def qc_status(flags: Iterable[str]) -> str:
    """``"fail"`` if any flag fails the run, ``"warn"`` if any warns, else ``"ok"`` (notes
    do not count)."""
    severities = {QC_CODES[flag_code(f)][0] for f in flags}
    if "fail" in severities:
        return "fail"
    return "warn" if "warn" in severities else "ok"
