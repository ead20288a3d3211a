"""Sensor models of the test vehicle: what the instruments record of the true signals.

Pure functions of arrays and a :class:`numpy.random.Generator`, no I/O. They lie in the ways
the real sensors do (seed, Table 3.2):

* **Correvit** (optical, rear bumper): ``scale`` x true speed + white noise, with optical
  dropouts during which ``correvit_valid = 0`` and the output reads 0 or holds its last value;
  short dropouts of a few milliseconds mostly, sometimes a long one of a few hundred.
* **Light barrier** (rear bumper): about 0.2 V, about 4.5 V while a reflector is seen. The
  reflector is seen over a few centimetres, i.e. a pulse a few 2 kHz samples long at 100 km/h.
  Each edge is a smooth step (10-90 % in ``rise_s``, 0.3 ms) placed so that **the rising edge
  crosses the midpoint between the low and the high level exactly at the true passing time** of
  the reflector: the definition shared with :mod:`brake_campaign.process.speed.events`.
* **Sync pulse**: ``sync_out`` is 5 V for 10 ms from every full second of Autobox time.
* **Measuring rim** (FL, own clock, :class:`RimClock`): ``Fz`` is the contact-patch wheel load
  through the rim's true dynamics
  (:class:`brake_campaign.synthetic.physical.rim_dynamics.TwoMassRimDynamics`, drawn per campaign;
  deliberately not the processing's default model
  :data:`brake_campaign.process.wheels.rim_transfer.DEFAULT_MODEL`); ``Fx`` is minus the braking
  force ``F_B`` plus the inertia force ``-m_o a_x`` of the mass outboard of the sensor (rim and
  tire, 16 kg by default), negative while braking; ``My`` is the torque about the wheel axis, ``-F_B
  r_eff + J_o dω/dt`` (outboard inertia 1.0 kg m^2), i.e. about minus the brake torque; ``Sync``
  records
  ``sync_out`` through the rim's input filter (edges of about 1 ms, half level at the true full
  second).
* **Accelerometers**: the body sensors have a first-order 0.5 Hz high-pass inside; the
  longitudinal one measures specific force (gravity along the tilted body axis included).
* **ABS wheel-speed sensors** (CAN): noise, and 0 below the speed at which too few teeth pass.
* every other analog channel: white noise (and a small per-run offset for the pressures).

Rim clock convention (shared with the ``runs`` table): the rim's sample ``i`` is taken at rim
time ``i / fs``, i.e. at Autobox time ``offset_s + (i / fs) / (1 + drift_ppm * 1e-6)``;
``offset_s`` is the Autobox time of the rim's t = 0, positive drift a rim clock that runs fast.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import signal as sps

from brake_campaign.synthetic.physical.rim_dynamics import TwoMassRimDynamics

WHEELS = ("fl", "fr", "rl", "rr")
GRAVITY_MPS2 = 9.80665
_TANH_10_90 = 2.0 * np.arctanh(0.8)  # tanh(k u) spans 10 %..90 % for u in [-0.5, 0.5]


# ---------------------------------------------------------------------------------------------
# Correvit


@dataclass(frozen=True)
class CorrevitModel:
    """Noise and dropouts of the Correvit optical speed sensor."""

    noise_sd_mps: float = 0.03
    dropout_rate_per_s: float = 0.25
    short_median_s: float = 0.006
    short_sigma: float = 0.6           # lognormal shape of the short dropouts
    long_share: float = 0.12           # share of dropouts that are long
    long_range_s: tuple[float, float] = (0.15, 0.45)
    hold_share: float = 0.5            # share of dropouts that hold the last value (else 0)

    def expected_invalid_share(self) -> float:
        """Expected share of samples with ``correvit_valid = 0`` (ignoring overlaps) [1]."""
        mean_short = self.short_median_s * np.exp(self.short_sigma**2 / 2)
        mean_long = float(np.mean(self.long_range_s))
        return self.dropout_rate_per_s * ((1 - self.long_share) * mean_short
                                          + self.long_share * mean_long)


@dataclass(frozen=True)
class Dropout:
    """One optical dropout: samples ``start`` to ``stop`` (exclusive) are invalid."""

    start: int
    stop: int
    hold: bool


def draw_dropouts(n_samples: int, sample_rate_hz: float, model: CorrevitModel,
                  rng: np.random.Generator) -> list[Dropout]:
    """Dropouts of a record of ``n_samples`` samples: Poisson in time, short ones mostly."""
    duration_s = n_samples / sample_rate_hz
    n = int(rng.poisson(model.dropout_rate_per_s * duration_s))
    starts = np.sort(rng.integers(0, max(n_samples, 1), n))
    long = rng.uniform(size=n) < model.long_share
    length_s = np.where(long, rng.uniform(*model.long_range_s, n),
                        model.short_median_s * np.exp(model.short_sigma * rng.standard_normal(n)))
    hold = rng.uniform(size=n) < model.hold_share
    out = []
    for s, ln, h in zip(starts, length_s, hold, strict=True):
        stop = min(int(s) + max(1, int(round(ln * sample_rate_hz))), n_samples)
        out.append(Dropout(int(s), stop, bool(h)))
    return out



def apply_dropouts(speed_mps: np.ndarray, dropouts: list[Dropout]) -> np.ndarray:
    """Drop the Correvit's signal out in place (held at the last value, or 0) and return the
    valid bit (uint8, 0 inside a dropout)."""
    valid = np.ones(speed_mps.size, dtype=np.uint8)
    for d in dropouts:
        valid[d.start:d.stop] = 0
        speed_mps[d.start:d.stop] = speed_mps[d.start - 1] if (d.hold and d.start > 0) else 0.0
    return valid

def correvit(speed_true_mps: np.ndarray, sample_rate_hz: float, rng: np.random.Generator, *,
             scale: float, model: CorrevitModel | None = None
             ) -> tuple[np.ndarray, np.ndarray, list[Dropout]]:
    """Correvit speed [m/s], valid bit (uint8) and the dropouts, from the true speed [m/s]."""
    model = model or CorrevitModel()
    v = scale * np.asarray(speed_true_mps, dtype=np.float64)
    v = v + model.noise_sd_mps * rng.standard_normal(v.size)
    dropouts = draw_dropouts(v.size, sample_rate_hz, model, rng)
    return v, apply_dropouts(v, dropouts), dropouts


# ---------------------------------------------------------------------------------------------
# light barrier and sync pulse


@dataclass(frozen=True)
class LightBarrierModel:
    """Levels, edge shape and noise of the light barrier at the rear bumper."""

    low_v: float = 0.2
    high_v: float = 4.5
    level_sd_v: float = 0.02           # per-run scatter of both levels
    rise_s: float = 0.3e-3             # 10-90 % of the rising edge
    fall_s: float = 0.4e-3             # 10-90 % of the falling edge
    noise_sd_v: float = 0.02
    reflector_width_m: tuple[float, float] = (0.035, 0.050)   # seen over this much travel


def smooth_step(u: np.ndarray) -> np.ndarray:
    """0 -> 1 step, 0.5 at ``u = 0``, 10 % at ``u = -0.5`` and 90 % at ``u = +0.5``."""
    return 0.5 * (1.0 + np.tanh(_TANH_10_90 * u))


def time_at_position(time_s: np.ndarray, x_m: np.ndarray, x_target_m: float) -> float:
    """First time [s] at which the position ``x_m`` [m] (non-decreasing) reaches ``x_target_m``."""
    i = int(np.searchsorted(x_m, x_target_m, side="left"))
    if i == 0:
        return float(time_s[0])
    if i >= x_m.size:
        return float("nan")
    x0, x1 = x_m[i - 1], x_m[i]
    frac = (x_target_m - x0) / (x1 - x0) if x1 > x0 else 0.0
    return float(time_s[i - 1] + frac * (time_s[i] - time_s[i - 1]))


def light_barrier_levels(model: LightBarrierModel, rng: np.random.Generator
                         ) -> tuple[float, float]:
    """The light barrier's low and high levels of one run [V]."""
    low = model.low_v + model.level_sd_v * rng.standard_normal()
    high = model.high_v + model.level_sd_v * rng.standard_normal()
    return float(low), float(high)


def light_barrier_v(time_s: np.ndarray, passes: Sequence[tuple[float, float]],
                    rng: np.random.Generator, *, low_v: float, high_v: float,
                    model: LightBarrierModel | None = None, noise: bool = True) -> np.ndarray:
    """Light-barrier voltage [V] at ``time_s`` [s] for reflectors seen over ``passes``.

    ``passes`` holds ``(t_on, t_off)`` per reflector [s]: the true instants the rear bumper
    reaches the reflector's leading and trailing edge. The rising edge crosses
    ``(low_v + high_v) / 2`` exactly at ``t_on`` (without noise).
    """
    model = model or LightBarrierModel()
    t = np.asarray(time_s, dtype=np.float64)
    seen = np.zeros(t.size)
    for t_on, t_off in passes:
        near = slice(int(np.searchsorted(t, t_on - 20 * model.rise_s)),
                     int(np.searchsorted(t, t_off + 20 * model.fall_s)))
        tt = t[near]
        pulse = smooth_step((tt - t_on) / model.rise_s) * (1.0 - smooth_step((tt - t_off)
                                                                            / model.fall_s))
        seen[near] = np.maximum(seen[near], pulse)
    v = low_v + (high_v - low_v) * seen
    if noise:
        v = v + model.noise_sd_v * rng.standard_normal(t.size)
    return v


def sync_out_v(time_s: np.ndarray, *, high_v: float = 5.0, width_s: float = 0.010) -> np.ndarray:
    """The Autobox's sync output [V]: ``high_v`` for ``width_s`` from every full second."""
    t = np.asarray(time_s, dtype=np.float64)
    # a hair of tolerance so that samples meant to sit on a full second do
    phase = t - np.floor(t + 1e-9)
    return np.where((t >= -1e-9) & (phase < width_s - 1e-9), high_v, 0.0)


def sync_seen_by_rim_v(time_autobox_s: np.ndarray, *, high_v: float = 5.0,
                       width_s: float = 0.010, edge_s: float = 1.0e-3) -> np.ndarray:
    """``sync_out`` as the rim's analog input passes it [V], at Autobox times [s].

    The input filter turns each step into a smooth edge (10-90 % in ``edge_s``), symmetric
    about the step, so that the half-level crossing stays at the true full second (the rim's
    data acquisition compensates its filter's group delay).
    """
    t = np.asarray(time_autobox_s, dtype=np.float64)
    k = np.floor(t + 0.5)          # the nearest full second
    u = t - k
    v = high_v * smooth_step(u / edge_s) * (1.0 - smooth_step((u - width_s) / edge_s))
    return np.where(k >= 0, v, 0.0)


# ---------------------------------------------------------------------------------------------
# measuring rim


@dataclass(frozen=True)
class RimClock:
    """The rim's clock against the Autobox's (see the module docstring for the convention)."""

    offset_s: float
    drift_ppm: float
    start_error_s: float = 0.0   # error of the rim's StartTime_UTC against its true start
    sample_rate_hz: float = 2500.0

    def autobox_time_s(self, time_rim_s: np.ndarray) -> np.ndarray:
        """Autobox time [s] of rim times [s]."""
        return self.offset_s + np.asarray(time_rim_s) / (1.0 + self.drift_ppm * 1e-6)

    def rim_time_s(self, time_autobox_s: np.ndarray) -> np.ndarray:
        """Rim time [s] of Autobox times [s]."""
        return (np.asarray(time_autobox_s) - self.offset_s) * (1.0 + self.drift_ppm * 1e-6)


class RimForceTransfer(Protocol):
    """Dynamics from the contact-patch wheel load to the rim's (``apply`` as the models do)."""

    def apply(self, fz_contact_n: np.ndarray, sample_rate_hz: float) -> np.ndarray:
        """The rim's force [N] for the contact-patch wheel load [N] sampled at [Hz]."""


@dataclass(frozen=True)
class RimModel:
    """The measuring rim at FL: outboard mass and inertia, noise, true vertical dynamics."""

    outboard_mass_kg: float = 16.0        # rim and tire outboard of the sensor
    outboard_inertia_kgm2: float = 1.0    # their inertia about the wheel axis
    r_eff_m: float = 0.305                # radius of the wheel it turns with (a campaign's car's)
    transfer: RimForceTransfer = field(default_factory=TwoMassRimDynamics)
    noise: Mapping[str, float] = field(default_factory=lambda: {
        "fx_rim_fl_n": 8.0, "fy_rim_fl_n": 6.0, "fz_rim_fl_n": 8.0, "mx_rim_fl_nm": 1.0,
        "my_rim_fl_nm": 2.0, "mz_rim_fl_nm": 1.0, "sync_rim_v": 0.01})


def rim_channels(time_s: np.ndarray, fz_contact_n: np.ndarray, braking_force_n: np.ndarray,
                 a_x_mps2: np.ndarray, speed_wheel_mps: np.ndarray, clock: RimClock,
                 n_samples: int, rng: np.random.Generator, *, model: RimModel | None = None,
                 frontend_delay_s: float = 0.0, a_z_wheel_mps2: np.ndarray | None = None
                 ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The rim's samples: its own time base [s, rim clock] and canonical channels [SI].

    The true signals are on the Autobox grid ``time_s`` [s]: the contact-patch wheel load
    ``fz_contact_n`` [N], the braking force ``braking_force_n`` [N] (the contact-patch
    longitudinal force, positive while braking), the vehicle's longitudinal acceleration
    ``a_x_mps2`` [m/s^2] and the wheel's circumferential speed ``speed_wheel_mps`` [m/s].
    The rim records ``n_samples`` samples, all of which must fall inside ``time_s``.
    ``frontend_delay_s`` [s] delays every channel, ``Sync`` included, by the rim's analog
    front end (0 for the ideal rim). With the wheel's vertical acceleration ``a_z_wheel_mps2``
    [m/s^2] (on ``time_s``) the rim's ``Fz`` follows the wheel's motion on the road
    (``transfer.on_road``) instead of the rig's response (``transfer.apply``).
    """
    model = model or RimModel()
    t_rim = np.arange(n_samples) / clock.sample_rate_hz
    t_ab = clock.autobox_time_s(t_rim) - frontend_delay_s
    omega = np.asarray(speed_wheel_mps, dtype=np.float64) / model.r_eff_m
    omega_dot = np.gradient(omega, time_s)

    def at_rim(x: np.ndarray) -> np.ndarray:
        return np.interp(t_ab, time_s, np.asarray(x, dtype=np.float64))

    on_road = getattr(model.transfer, "on_road", None)
    if a_z_wheel_mps2 is not None and on_road is not None:
        fz = on_road(at_rim(fz_contact_n), at_rim(a_z_wheel_mps2), clock.sample_rate_hz)
    else:
        fz = model.transfer.apply(at_rim(fz_contact_n), clock.sample_rate_hz)
    f_b = at_rim(braking_force_n)
    fx = -f_b - model.outboard_mass_kg * at_rim(a_x_mps2)
    my = -f_b * model.r_eff_m + model.outboard_inertia_kgm2 * at_rim(omega_dot)
    angle0 = rng.uniform(0.0, 2 * np.pi)
    angle = angle0 + np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1])
                                                      * np.diff(time_s))])
    fy = np.zeros(n_samples)
    out = {
        "fx_rim_fl_n": fx,
        "fy_rim_fl_n": fy,
        "fz_rim_fl_n": fz,
        "mx_rim_fl_nm": 0.01 * fz - model.r_eff_m * fy,
        "my_rim_fl_nm": my,
        "mz_rim_fl_nm": -0.02 * fx,
        "angle_rim_fl_rad": at_rim(angle),
        "sync_rim_v": sync_seen_by_rim_v(t_ab),
    }
    for name, sd in model.noise.items():
        out[name] = out[name] + sd * rng.standard_normal(n_samples)
    return t_rim, out


# ---------------------------------------------------------------------------------------------
# accelerometers, wheel speeds, analog noise


def high_pass_first_order(x: np.ndarray, sample_rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """First-order high-pass (bilinear), started in steady state on the first sample."""
    x = np.asarray(x, dtype=np.float64)
    b, a = sps.butter(1, cutoff_hz, btype="highpass", fs=sample_rate_hz)
    y, _ = sps.lfilter(b, a, x, zi=sps.lfilter_zi(b, a) * x[0])
    return y


def body_pitch_rad(s_susp_m: Mapping[str, np.ndarray], wheelbase_m: float = 2.614) -> np.ndarray:
    """Body pitch [rad], nose down positive, from the four suspension travels [m]."""
    front = 0.5 * (s_susp_m["fl"] + s_susp_m["fr"])
    rear = 0.5 * (s_susp_m["rl"] + s_susp_m["rr"])
    return (front - rear) / wheelbase_m


def longitudinal_specific_force(a_x_mps2: np.ndarray, pitch_rad: np.ndarray,
                                slope_pct: float) -> np.ndarray:
    """What a body-fixed x accelerometer reads [m/s^2]: a_x plus gravity along the tilted axis."""
    tilt = np.arctan(slope_pct / 100.0) - pitch_rad
    return a_x_mps2 + GRAVITY_MPS2 * np.sin(tilt)


def wheel_speed_sensor(speed_mps: np.ndarray, rng: np.random.Generator, *,
                       noise_sd_mps: float = 0.02, min_speed_mps: float = 0.4) -> np.ndarray:
    """ABS wheel-speed sensor [m/s]: noise, and 0 below ``min_speed_mps``."""
    v = np.asarray(speed_mps, dtype=np.float64)
    out = v + noise_sd_mps * rng.standard_normal(v.size)
    out[v < min_speed_mps] = 0.0
    return np.clip(out, 0.0, None)


# white noise [SI] and per-run offset sd of the plain analog channels, by canonical prefix
ANALOG_NOISE: dict[str, tuple[float, float]] = {
    "p_bmc_bar": (0.2, 0.1),
    "p_wbc_": (0.2, 0.1),
    "s_susp_": (5e-5, 0.0),
    "a_z_wheel_": (0.5, 0.0),
    "a_z_body_": (0.05, 0.0),
    "a_x_body_mps2": (0.05, 0.0),
    "t_disc_fl_degc": (0.3, 0.0),
}


def analog(name: str, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``x`` with the white noise and offset :data:`ANALOG_NOISE` gives channel ``name``."""
    for prefix, (sd, offset_sd) in ANALOG_NOISE.items():
        if name.startswith(prefix):
            x = np.asarray(x, dtype=np.float64)
            return x + offset_sd * rng.standard_normal() + sd * rng.standard_normal(x.size)
    raise KeyError(f"no noise model for channel {name!r}; known prefixes {list(ANALOG_NOISE)}")


# ---------------------------------------------------------------------------------------------
# one run's instruments


@dataclass(frozen=True)
class AutoboxSetup:
    """Per-run sensor draws of the Autobox channels."""

    correvit_scale: float
    light_barrier_low_v: float
    light_barrier_high_v: float
    passes: tuple[tuple[float, float], ...]     # (t_on, t_off) of every reflector seen [s]


def autobox_channels(time_s: np.ndarray, signals: Mapping[str, np.ndarray], setup: AutoboxSetup,
                     rng: np.random.Generator, *, sample_rate_hz: float, slope_pct: float,
                     correvit_model: CorrevitModel | None = None,
                     light_barrier_model: LightBarrierModel | None = None
                     ) -> tuple[dict[str, np.ndarray], list[Dropout]]:
    """Canonical Autobox channels [SI] of one run from the physics' true signals.

    ``signals`` holds the true signals by the physics' names (``speed_mps``, ``a_x_mps2``,
    ``p_bmc_bar``, ``p_wbc_fl_bar``, ``abs_iv_fl`` ...). Returns the channels and the Correvit
    dropouts.
    """
    speed, valid, dropouts = correvit(signals["speed_mps"], sample_rate_hz, rng,
                                      scale=setup.correvit_scale, model=correvit_model)
    out: dict[str, np.ndarray] = {
        "speed_correvit_mps": speed,
        "correvit_valid": valid,
        "light_barrier_v": light_barrier_v(time_s, setup.passes, rng,
                                           low_v=setup.light_barrier_low_v,
                                           high_v=setup.light_barrier_high_v,
                                           model=light_barrier_model),
        "p_bmc_bar": analog("p_bmc_bar", signals["p_bmc_bar"], rng),
    }
    for w in WHEELS:
        out[f"p_wbc_{w}_bar"] = analog(f"p_wbc_{w}_bar", signals[f"p_wbc_{w}_bar"], rng)
    for w in WHEELS:
        out[f"abs_iv_{w}"] = np.asarray(signals[f"abs_iv_{w}"], dtype=np.uint8)
        out[f"abs_ov_{w}"] = np.asarray(signals[f"abs_ov_{w}"], dtype=np.uint8)
    for w in WHEELS:
        out[f"s_susp_{w}_m"] = analog(f"s_susp_{w}_m", signals[f"s_susp_{w}_m"], rng)
        out[f"a_z_wheel_{w}_mps2"] = analog(f"a_z_wheel_{w}_mps2",
                                            signals[f"a_z_wheel_{w}_mps2"], rng)
        body = high_pass_first_order(signals[f"a_z_body_{w}_mps2"], sample_rate_hz, 0.5)
        out[f"a_z_body_{w}_mps2"] = analog(f"a_z_body_{w}_mps2", body, rng)
    pitch = body_pitch_rad({w: np.asarray(signals[f"s_susp_{w}_m"]) for w in WHEELS})
    a_x = longitudinal_specific_force(np.asarray(signals["a_x_mps2"]), pitch, slope_pct)
    out["a_x_body_mps2"] = analog("a_x_body_mps2", a_x, rng)
    out["t_disc_fl_degc"] = analog("t_disc_fl_degc", signals["t_disc_fl_degc"], rng)
    out["sync_out_v"] = sync_out_v(time_s)
    return out, dropouts


def can_channels(signals: Mapping[str, np.ndarray], rng: np.random.Generator
                 ) -> dict[str, np.ndarray]:
    """Canonical CAN channels [SI] on the physics' grid: wheel speeds, damper currents, mode."""
    out: dict[str, np.ndarray] = {}
    for w in WHEELS:
        out[f"speed_wheel_{w}_mps"] = wheel_speed_sensor(signals[f"speed_wheel_{w}_mps"], rng)
    for w in WHEELS:
        out[f"i_damper_{w}_a"] = np.clip(np.asarray(signals[f"i_damper_{w}_a"], np.float64),
                                         0.0, 4.095)
    out["damper_mode"] = np.asarray(signals["damper_mode"]).astype(np.int16)
    return out
