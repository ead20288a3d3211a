"""Read a campaign's optional ``vehicle.toml``: the vehicle's parameters beyond the channels.

Every key, its unit and its default are documented in ``data_schema/vehicle.toml`` (the seed's
testing vehicle of Table 3.1; the physical simulator's parameters where the table is silent).
A campaign's file holds only what differs.

Instrument constants that a lab measured are tables of their own, each with its value, its
standard uncertainty, the date and the procedure (:class:`CorrevitHeightCalibration`,
:class:`CorrevitLatencyCalibration`, :class:`LightBarrierCalibration`), and a sensor's data
sheet is cited by its title and figure (:class:`CorrevitDataSheet`). None of them has a default:
where a table is absent the processing estimates the constant from the campaign or carries it
as an uncertainty, and says which (``docs/instruments.md``).

The file is validated strictly like ``campaign.toml``: an unknown key, a wrong type or an
impossible value is one
:class:`~brake_campaign.errors.ConfigError` naming the file, the key and, for a misspelled key,
the key that was probably meant.
"""

from __future__ import annotations

import math
import tomllib
from functools import cache
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from brake_campaign.core.resources import resource_dir
from brake_campaign.core.toml_file import read_toml
from brake_campaign.errors import ConfigError, describe, did_you_mean, quote

VEHICLE_FILE = "vehicle.toml"
GRAVITY_MPS2 = 9.80665
#: how far the mass may lie from the sum of the four static wheel loads as weighed: a factor
#: of two, far more than the driver, passenger, fuel and equipment a weighing may have left
#: out; a check against a wrong unit or a typo (a mass of 1e-300 kg), not a tolerance of the
#: weighing
WHEEL_LOAD_MASS_FACTOR = 2.0
WHEELS: tuple[str, ...] = ("fl", "fr", "rl", "rr")


@cache
def vehicle_registry() -> dict[str, dict[str, Any]]:
    """``data_schema/vehicle.toml``: key -> ``{default, unit, source, description}``."""
    with (resource_dir("data_schema") / "vehicle.toml").open("rb") as fh:
        return tomllib.load(fh)


def _default(key: str) -> Any:
    """A key's default; None for the optional keys that have none (a calibration input)."""
    return vehicle_registry()[key].get("default")


class DamperLines(BaseModel):
    """Characteristic lines of one axle's damper: force over velocity at the damper."""

    model_config = ConfigDict(frozen=True, strict=True, extra="forbid", allow_inf_nan=False)

    velocity_mps: list[float] = Field(min_length=2)
    force_hard_n: list[float] = Field(min_length=2)
    force_soft_n: list[float] = Field(min_length=2)

    @model_validator(mode="after")
    def _check(self) -> DamperLines:
        n = len(self.velocity_mps)
        if len(self.force_hard_n) != n or len(self.force_soft_n) != n:
            raise PydanticCustomError(
                "vehicle", "{detail}",
                {"detail": f"velocity_mps, force_hard_n and force_soft_n need one value each "
                           f"per point, found {n}, {len(self.force_hard_n)}, "
                           f"{len(self.force_soft_n)}"})
        if not all(b > a for a, b in zip(self.velocity_mps, self.velocity_mps[1:],
                                         strict=False)):
            raise PydanticCustomError("vehicle", "{detail}",
                                      {"detail": "velocity_mps must increase strictly"})
        for name in ("force_hard_n", "force_soft_n"):
            force = getattr(self, name)
            # a passive damper's force rises with its velocity and opposes the motion
            # (F v >= 0): a line that falls, or pushes along the motion, is no damper
            falls = [i for i in range(n - 1) if force[i + 1] < force[i]]
            if falls:
                v = self.velocity_mps
                raise PydanticCustomError("vehicle", "{detail}", {
                    "detail": "must not fall as the velocity rises: it falls from "
                              f"{force[falls[0]]:g} N at {v[falls[0]]:g} m/s to "
                              f"{force[falls[0] + 1]:g} N at {v[falls[0] + 1]:g} m/s",
                    "path": name})
            pushes = [i for i in range(n) if force[i] * self.velocity_mps[i] < 0]
            if pushes:
                raise PydanticCustomError("vehicle", "{detail}", {
                    "detail": "must oppose the motion (F v >= 0): "
                              f"{force[pushes[0]]:g} N at {self.velocity_mps[pushes[0]]:g} m/s",
                    "path": name})
        return self

    def force_n(self, velocity_mps: np.ndarray, soft_share: np.ndarray | float) -> np.ndarray:
        """Damper force [N] at damper velocities [m/s] for a soft share in [0, 1] of the current.

        Linear between the points, the end segments extended; linear in the share between the
        hard (0) and the soft (1) line.
        """
        v = np.asarray(velocity_mps, dtype=np.float64)
        hard = _interp_extended(v, self.velocity_mps, self.force_hard_n)
        soft = _interp_extended(v, self.velocity_mps, self.force_soft_n)
        w = np.clip(soft_share, 0.0, 1.0)
        return hard + w * (soft - hard)


def _interp_extended(x: np.ndarray, xp: list[float], fp: list[float]) -> np.ndarray:
    xa, fa = np.asarray(xp, dtype=np.float64), np.asarray(fp, dtype=np.float64)
    y = np.interp(x, xa, fa)
    lo, hi = x < xa[0], x > xa[-1]
    if lo.any():
        y[lo] = fa[0] + (x[lo] - xa[0]) * (fa[1] - fa[0]) / (xa[1] - xa[0])
    if hi.any():
        y[hi] = fa[-1] + (x[hi] - xa[-1]) * (fa[-1] - fa[-2]) / (xa[-1] - xa[-2])
    return y




_STRICT = ConfigDict(frozen=True, strict=True, extra="forbid", allow_inf_nan=False)
#: an ISO date, ``2026-05-12``
_DATE = r"^\d{4}-\d{2}-\d{2}$"


class _Calibration(BaseModel):
    """What every calibration says of itself: when and how it was made."""

    model_config = _STRICT

    date: str = Field(pattern=_DATE)
    procedure: str = Field(min_length=3)

    def source(self) -> str:
        """``"vehicle.toml calibration of <date> (<procedure>)"``."""
        return f"vehicle.toml calibration of {self.date} ({self.procedure})"


class CorrevitHeightCalibration(_Calibration):
    """The Correvit's scale against its height above the road, measured: ``1 − c Δh``.

    For example the 5 m calibration at two or three ride heights (the body loaded or lifted),
    the factor's slope over the Correvit's height (``docs/instruments.md``).
    """

    height_per_m: float = Field(ge=-1.0, le=1.0)
    height_per_m_u: float = Field(gt=0.0, le=1.0)


class CorrevitLatencyCalibration(_Calibration):
    """The Correvit's latency behind the Autobox, measured (a VBOX or an encoder beside it)."""

    latency_s: float = Field(ge=-0.1, le=0.1)
    latency_u_s: float = Field(gt=0.0, le=0.1)


class LightBarrierCalibration(_Calibration):
    """The light barrier's beam width on the reflector and its front end's time constant,
    measured on the bench (a reflector edge moved through the beam; an LED chopped)."""

    beam_width_m: float = Field(gt=0.0, le=0.2)
    beam_width_u_m: float = Field(gt=0.0, le=0.2)
    tau_s: float = Field(gt=0.0, le=0.01)
    tau_u_s: float = Field(gt=0.0, le=0.01)


class CorrevitDataSheet(BaseModel):
    """What the Correvit's data sheet states: its accuracy over its working distance.

    ``accuracy_rel`` bounds the scale's error anywhere in ``working_distance_m``; after the 5 m
    calibration at one height that bounds the height sensitivity by
    ``2 accuracy_rel / (hi − lo)`` (:meth:`height_bound_per_m`).
    """

    model_config = _STRICT

    title: str = Field(min_length=3)
    figure: str = Field(min_length=1)
    accuracy_rel: float = Field(gt=0.0, lt=0.5)
    working_distance_m: list[float] = Field(min_length=2, max_length=2)

    @model_validator(mode="after")
    def _check(self) -> CorrevitDataSheet:
        lo, hi = self.working_distance_m
        if not 0 < lo < hi:
            raise PydanticCustomError("vehicle", "{detail}", {
                "detail": f"working_distance_m must be [lo, hi] with 0 < lo < hi, found "
                          f"[{lo:g}, {hi:g}]"})
        return self

    def height_bound_per_m(self) -> float:
        """The largest height sensitivity the stated accuracy allows [1/m]."""
        lo, hi = self.working_distance_m
        return 2.0 * self.accuracy_rel / (hi - lo)

    def source(self) -> str:
        """``"data sheet '<title>', <figure>"``."""
        return f"data sheet {self.title!r}, {self.figure}"


class VehicleConfig(BaseModel):
    """The vehicle's parameters (``data_schema/vehicle.toml`` documents each key)."""

    model_config = ConfigDict(frozen=True, strict=True, extra="forbid", allow_inf_nan=False)

    mass_kg: float = Field(default=_default("mass_kg"), gt=0.0)
    static_load_front_kg: float = Field(default=_default("static_load_front_kg"), gt=0.0)
    static_load_rear_kg: float = Field(default=_default("static_load_rear_kg"), gt=0.0)
    l_front_m: float = Field(default=_default("l_front_m"), gt=0.0)
    l_rear_m: float = Field(default=_default("l_rear_m"), gt=0.0)
    cg_height_m: float = Field(default=_default("cg_height_m"), gt=0.0)
    r_eff_m: float = Field(default=_default("r_eff_m"), gt=0.1, lt=1.0)
    wheel_inertia_front_kgm2: dict[str, float] = Field(
        default_factory=lambda: dict(_default("wheel_inertia_front_kgm2")), min_length=1)
    wheel_inertia_rear_kgm2: float = Field(default=_default("wheel_inertia_rear_kgm2"), gt=0.0)
    brake_torque_front_nmpbar: float = Field(default=_default("brake_torque_front_nmpbar"), gt=0.0)
    brake_torque_rear_nmpbar: float = Field(default=_default("brake_torque_rear_nmpbar"), gt=0.0)
    spring_ratio_front: float = Field(default=_default("spring_ratio_front"), gt=0.0, le=3.0)
    spring_ratio_rear: float = Field(default=_default("spring_ratio_rear"), gt=0.0, le=3.0)
    damper_ratio_front: float = Field(default=_default("damper_ratio_front"), gt=0.0, le=3.0)
    damper_ratio_rear: float = Field(default=_default("damper_ratio_rear"), gt=0.0, le=3.0)
    support_angle_front_deg: float = Field(default=_default("support_angle_front_deg"),
                                           gt=-60, lt=60)
    support_angle_rear_deg: float = Field(default=_default("support_angle_rear_deg"),
                                          gt=-60, lt=60)
    spring_rate_front_npm: float = Field(default=_default("spring_rate_front_npm"), gt=0.0)
    spring_rate_rear_npm: float = Field(default=_default("spring_rate_rear_npm"), gt=0.0)
    unsprung_mass_front_kg: float = Field(default=_default("unsprung_mass_front_kg"), gt=0.0)
    unsprung_mass_rear_kg: float = Field(default=_default("unsprung_mass_rear_kg"), gt=0.0)
    damper_current_hard_a: float = Field(default=_default("damper_current_hard_a"), ge=0.0)
    damper_current_soft_a: float = Field(default=_default("damper_current_soft_a"), ge=0.0)
    damper_valve_time_constant_s: float = Field(default=_default("damper_valve_time_constant_s"),
                                                ge=0.0, le=1.0)
    damper_front: DamperLines = Field(
        default_factory=lambda: DamperLines.model_validate(_default("damper_front")))
    damper_rear: DamperLines = Field(
        default_factory=lambda: DamperLines.model_validate(_default("damper_rear")))
    rolling_resistance_coeff: float = Field(default=_default("rolling_resistance_coeff"), ge=0.0,
                                            lt=0.2)
    drag_coeff: float = Field(default=_default("drag_coeff"), ge=0.0, lt=2.0)
    frontal_area_m2: float = Field(default=_default("frontal_area_m2"), ge=0.0, lt=20.0)
    tire_relaxation_length_m: float = Field(default=_default("tire_relaxation_length_m"), ge=0.0,
                                            lt=2.0)
    tire_relaxation_length_lo_m: float = Field(default=_default("tire_relaxation_length_lo_m"),
                                               ge=0.0, lt=2.0)
    tire_relaxation_length_hi_m: float = Field(default=_default("tire_relaxation_length_hi_m"),
                                               ge=0.0, lt=2.0)
    tire_vertical_stiffness_npm: float = Field(default=_default("tire_vertical_stiffness_npm"),
                                               gt=0.0)
    correvit_behind_rear_axle_m: float = Field(default=_default("correvit_behind_rear_axle_m"),
                                               ge=0.0, lt=5.0)
    pitch_inertia_kgm2: float = Field(default=_default("pitch_inertia_kgm2"), gt=0.0)
    mass_u_kg: float | None = Field(default=_default("mass_u_kg"), ge=0.0)
    anti_roll_rate_front_npm: float | None = Field(default=_default("anti_roll_rate_front_npm"),
                                                   ge=0.0)
    anti_roll_rate_front_u_npm: float | None = Field(
        default=_default("anti_roll_rate_front_u_npm"), ge=0.0)
    anti_roll_rate_rear_npm: float | None = Field(default=_default("anti_roll_rate_rear_npm"),
                                                  ge=0.0)
    anti_roll_rate_rear_u_npm: float | None = Field(
        default=_default("anti_roll_rate_rear_u_npm"), ge=0.0)
    correvit_height_calibration: CorrevitHeightCalibration | None = None
    correvit_latency_calibration: CorrevitLatencyCalibration | None = None
    light_barrier_calibration: LightBarrierCalibration | None = None
    correvit_datasheet: CorrevitDataSheet | None = None

    @model_validator(mode="after")
    def _cross_checks(self) -> VehicleConfig:
        for gear, inertia in self.wheel_inertia_front_kgm2.items():
            if not inertia > 0.0:
                raise PydanticCustomError("vehicle", "{detail}", {
                    "detail": f"a wheel's moment of inertia is positive, found {inertia:g} "
                              f"kg m^2 for gear {gear!r}",
                    "path": f"wheel_inertia_front_kgm2.{gear}"})
        wheels_kg = 2.0 * (self.static_load_front_kg + self.static_load_rear_kg)
        low, high = wheels_kg / WHEEL_LOAD_MASS_FACTOR, wheels_kg * WHEEL_LOAD_MASS_FACTOR
        if not low <= self.mass_kg <= high:
            raise PydanticCustomError("vehicle", "{detail}", {
                "detail": f"the four static wheel loads ({wheels_kg:g} kg) carry the car: "
                          f"mass_kg must lie within a factor {WHEEL_LOAD_MASS_FACTOR:g} of "
                          f"them, {low:g} to {high:g} kg, found {self.mass_kg:g}",
                "path": "mass_kg"})
        if not (self.tire_relaxation_length_lo_m <= self.tire_relaxation_length_m
                <= self.tire_relaxation_length_hi_m):
            raise PydanticCustomError("vehicle", "{detail}", {
                "detail": f"tire_relaxation_length_m lies within its range: lo <= nominal <= hi, "
                          f"found {self.tire_relaxation_length_lo_m:g} <= "
                          f"{self.tire_relaxation_length_m:g} <= "
                          f"{self.tire_relaxation_length_hi_m:g}",
                "path": "tire_relaxation_length_m"})
        if self.damper_current_soft_a == self.damper_current_hard_a:
            raise PydanticCustomError("vehicle", "{detail}", {
                "detail": "damper_current_soft_a must differ from damper_current_hard_a",
                "path": "damper_current_soft_a"})
        return self

    # ---------------------------------------------------------------- per wheel (fl fr rl rr)
    @property
    def wheelbase_m(self) -> float:
        """Wheelbase ``l`` [m]: the axles' distances to the centre of gravity added."""
        return self.l_front_m + self.l_rear_m

    def per_wheel(self, front: float, rear: float) -> np.ndarray:
        """A front and a rear value as an array per wheel (fl, fr, rl, rr)."""
        return np.array([front, front, rear, rear], dtype=np.float64)

    def static_loads_n(self, slope_pct: float = 0.0) -> np.ndarray:
        """Static wheel loads (fl, fr, rl, rr) [N], on a slope of ``slope_pct`` [%]."""
        g_n = GRAVITY_MPS2 * math.cos(math.atan(slope_pct / 100.0))
        return self.per_wheel(self.static_load_front_kg, self.static_load_rear_kg) * g_n

    def wheel_rates_npm(self) -> np.ndarray:
        """Spring rates at the wheel k i_S² [N/m]."""
        return self.per_wheel(self.spring_rate_front_npm * self.spring_ratio_front**2,
                              self.spring_rate_rear_npm * self.spring_ratio_rear**2)

    def damper_ratios(self) -> np.ndarray:
        """Damper ratios ``i_D`` per wheel (fl, fr, rl, rr) [1]."""
        return self.per_wheel(self.damper_ratio_front, self.damper_ratio_rear)

    def unsprung_masses_kg(self) -> np.ndarray:
        """Unsprung masses per wheel (fl, fr, rl, rr) [kg]."""
        return self.per_wheel(self.unsprung_mass_front_kg, self.unsprung_mass_rear_kg)

    def support_factors(self) -> np.ndarray:
        """``tan ε`` front, ``−tan ε`` rear [1]: wheel load added per unit braking force."""
        return self.per_wheel(math.tan(math.radians(self.support_angle_front_deg)),
                              -math.tan(math.radians(self.support_angle_rear_deg)))

    def brake_factors_nmpbar(self) -> np.ndarray:
        """Brake factors ``i_p`` per wheel (fl, fr, rl, rr) [N m/bar]: brake torque per pressure."""
        return self.per_wheel(self.brake_torque_front_nmpbar, self.brake_torque_rear_nmpbar)

    def damper_lines(self) -> tuple[DamperLines, ...]:
        """The damper characteristic lines per wheel (fl, fr, rl, rr)."""
        return (self.damper_front, self.damper_front, self.damper_rear, self.damper_rear)

    def wheel_inertias_kgm2(self, gear: str | None) -> tuple[np.ndarray, str]:
        """Wheel inertias (fl, fr, rl, rr) [kg m²] in ``gear``, and a note when it is unknown.

        A gear the table has no inertia for takes the neutral value (or the smallest) and the
        note says so.
        """
        table = self.wheel_inertia_front_kgm2
        key = str(gear).strip().upper() if gear is not None else ""
        note = ""
        if key not in table:
            fallback = "N" if "N" in table else min(table, key=table.__getitem__)
            note = (f"no front wheel inertia for gear {gear!r} in {sorted(table)}: "
                    f"the value for {fallback!r} is used")
            key = fallback
        return self.per_wheel(table[key], self.wheel_inertia_rear_kgm2), note

    def engine_inertia_kgm2(self, gear: str | None) -> tuple[float, str]:
        """The engine's inertia reflected to the differential in ``gear`` [kg m²], and a note.

        Table 3.1's front wheel inertia in a gear is a wheel's share when both front wheels
        turn together, ``J_N + J_e / 2``; while the clutch is coupled, ``J_e`` acts on the
        mean of the two front wheels' speeds (kinetic energy ``J_e (ω_fl + ω_fr)² / 8``), not
        on each. 0 in neutral; a gear the table does not know gives 0 and a note.
        """
        table = self.wheel_inertia_front_kgm2
        key = str(gear).strip().upper() if gear is not None else ""
        if "N" not in table:
            return 0.0, "no neutral front wheel inertia in the table: no engine inertia"
        if key not in table:
            return 0.0, (f"no front wheel inertia for gear {gear!r} in {sorted(table)}: "
                         "no engine inertia is taken")
        return 2.0 * (table[key] - table["N"]), ""

    def anti_roll_rates_npm(self) -> tuple[float | None, float | None]:
        """The anti-roll rates at the wheel of the front bar and the rear torsion beam [N/m],
        None where ``vehicle.toml`` gives none."""
        return self.anti_roll_rate_front_npm, self.anti_roll_rate_rear_npm

    def soft_share(self, current_a: np.ndarray) -> np.ndarray:
        """Where a current lies between the hard (0) and the soft (1) line [1], clipped."""
        i = np.asarray(current_a, dtype=np.float64)
        return np.clip((i - self.damper_current_hard_a)
                       / (self.damper_current_soft_a - self.damper_current_hard_a), 0.0, 1.0)


def default_vehicle() -> VehicleConfig:
    """The seed's testing vehicle (Table 3.1) with the simulator's values where it is silent."""
    return VehicleConfig()


def _error_line(err: Any) -> str:
    ctx = err.get("ctx") or {}
    loc = [str(p) for p in err["loc"]]
    path = ".".join([*loc, ctx["path"]] if ctx.get("path") else loc) or "(top level)"
    path = quote(path, 80)[1:-1] if len(path) <= 80 else quote(path, 80)  # the user's key
    if err["type"] == "extra_forbidden":
        nested: dict[str, type[BaseModel]] = {
            "damper_front": DamperLines, "damper_rear": DamperLines,
            "correvit_height_calibration": CorrevitHeightCalibration,
            "correvit_latency_calibration": CorrevitLatencyCalibration,
            "light_barrier_calibration": LightBarrierCalibration,
            "correvit_datasheet": CorrevitDataSheet}
        model = nested.get(loc[0]) if len(loc) > 1 else None
        known = (VehicleConfig.model_fields if len(loc) == 1
                 else model.model_fields if model is not None else ())
        hint = did_you_mean(loc[-1], known) if len(loc[-1]) <= 200 else ""
        return f"{path}: unknown key{hint}"
    if err["type"] == "missing":
        return f"{path}: missing required key"
    msg = err["msg"]
    if err["type"] != "vehicle":
        msg += f", found {quote(err['input'])}"
    return f"{path}: {msg}"


def parse_vehicle_config(data: dict[str, Any], *, file: str | PathLike[str]) -> VehicleConfig:
    """Validate parsed TOML; ``file`` names the source in error messages."""
    try:
        return VehicleConfig.model_validate(data)
    except ValidationError as err:
        lines = [describe(_error_line(e), file=file) for e in err.errors()]
        raise ConfigError("\n".join(lines)) from err


def load_vehicle_config(path: str | PathLike[str] | None) -> VehicleConfig:
    """Read and validate a ``vehicle.toml``; ``None`` gives :func:`default_vehicle`.

    Raises
    ------
    ConfigError
        The file cannot be read, is not TOML, or holds an unknown key or an impossible value.
    """
    if path is None:
        return default_vehicle()
    path = Path(path)
    return parse_vehicle_config(read_toml(path, "vehicle config"), file=path)
