"""Standard-uncertainty budgets of the compared responses (GUM, first order).

Every response ``R`` (the braking distance ``s``, its correction to the nominal speed
``s_c = s r²`` with ``r = v_nom/v0``, the corrected velocity integral
``VI_c = v_nom² t_d + (VI − v0² t_d) r³`` and the MFDD) depends on a few elementary,
independent error sources; each enters through every path it has, so that correlated paths add
before they are squared:

* **speed scale**: the calibrated speed profile ``k v_c`` and ``v0`` scaled together by
  ``(1 + ε)`` change ``R`` by ``C_R ε`` with ``C_s = s``, ``C_sc = −s_c`` (the calibration enters
  the corrected distance with the opposite sign, through v0), ``C_VIc = −(VI − v0² t_d) r³``
  (VI, an integral of the squared speed over time, scales with ``k²``), ``C_MFDD = MFDD``.
  The reflector gap ``G`` (tape placement, ``u_G``) and both edges scale everything:
  ``ε = δG/G`` and, since ``k = G/D`` and v0 both follow the gap's interval,
  ``ε = (v0/G)(δt1 − δt2)``, whichever way v0 is measured (the light barrier's ``G/Δt`` or
  ``k`` times the Correvit's);
* **profile only** (v0 held): the Correvit's noise over the gap, which moves ``D`` and so
  ``k`` but not the light barrier's v0, changes ``R`` by ``K_R δk/k`` with ``K_s = s``,
  ``K_sc = s_c``, ``K_VIc = 2 VI r³``, ``K_MFDD = MFDD``; with v0 from the Correvit it scales
  v0 too (``C_R``);
* **start point**: the trigger edge moves the start of the integrals, ``∂s/∂t2 = −v0``,
  ``∂s_c/∂t2 = −v0 r²``, ``∂VI_c/∂t2 = −v_nom²`` (VI and ``v0² t_d`` move together),
  ``∂MFDD/∂t2 = 0``: the trigger edge's total coefficient is ``−C_R v0/G + start_R``, the
  correlation between its effect on the factor and on the start point;
* **latency and height**: a residual ``δL`` of the Correvit's latency moves the start point as
  ``t2`` does (``∂R/∂L = start_R``), a residual ``δc`` of its height sensitivity changes ``R``
  by ``E_R δc`` (``E_R`` the response's change per unit sensitivity, :func:`height_effects`
  in the steps). The two are estimated together and correlated (``ρ``): with the Cholesky
  factor of their covariance the error is ``(start_R σ_L + E_R σ_c ρ) z1 + E_R σ_c
  sqrt(1 − ρ²) z2``, and the two independent parts are the **latency** group (the latency and
  what of the sensitivity moves with it) and the **height** group (the rest of the
  sensitivity, and the height model's own error ``u_model |c E_R|`` where ``c`` is a
  calibration): :func:`latency_height_groups`;
* **noise**: with v0 from the Correvit, its line's noise through v0's path; during the
  braking the Correvit's coloured noise (standard deviation ``σ``, AR(1)
  coefficient ``ρ``, effective sample count ``N (1 − ρ)/(1 + ρ)``) integrated over the braking
  ``T``: ``u_s = σ sqrt(T Δt (1+ρ)/(1−ρ))``, ``u_VI = 2 σ sqrt(VI Δt (1+ρ)/(1−ρ))`` (scaled by
  ``r²``, ``r³``); the MFDD's window ends found on the noisy speed, ``v σ_w / a`` per end with
  ``σ_w`` the noise of the local line fit, and the noise integrated between them;
* **standstill**: the extrapolation from the standstill threshold, ``v_c u_vc / a_c`` (and
  ``v_c² u_vc / a_c`` for VI), and the bridged dropouts, ``T² σ_a / sqrt(12)`` each.

With the calibration pooled per test day the run's own ``k`` is replaced by the day's: the
profile path of the gap's noise and the factor path of the edges go, the pooled factor's own
random uncertainty comes in as ``K_R u_k,day`` (:func:`pooled_total`), the gap stays (the day's
tape is common to its runs), and the edges keep their path through the light barrier's v0 and
the start point.

Non-finite inputs count as zero.

**Shared and own.** The groups split into what every run of a campaign or a test day shares and
what is the run's own (:data:`SHARED_GROUPS`, :data:`OWN_GROUPS`): the tape (``gap``), the
latency and the height sensitivity are the same error in every run, a day's pooled factor the
same in every run of the day; noise, edge jitter, the run's own factor and the standstill are
independent from run to run. A mean over many runs shrinks only the own part; a contrast
between strategies cancels the shared part but for what of it depends on the strategy (the
height correction differs between soft and hard by the pitch): :func:`contrast_systematic`.

The statistics do not weight the runs by these uncertainties: they hardly vary from run to run,
most of them is common to a test day or a campaign (the gap's tape, the height sensitivity, the
latency), which a weight cannot remove and which the comparison of strategies within a day
cancels, and the run-to-run scatter the model sees (friction, ABS, the nuisance parameters) is
many times larger, so weights would change the estimates by nothing worth their assumptions.
The documentation's methods page of the budgets shows both on a simulated campaign, with the
budgets' coverage, measured when the page is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: the groups a response's budget is reported in, in this order
GROUPS: tuple[str, ...] = ("calibration", "edge", "gap", "latency", "noise", "height",
                           "standstill")
#: the groups every run of a campaign (latency, height) or a test day (the tape) shares; the
#: calibration group is shared by a test day's runs only where its factor is pooled
SHARED_GROUPS: tuple[str, ...] = ("gap", "latency", "height")
#: the groups independent from run to run (with the run's own factor)
OWN_GROUPS: tuple[str, ...] = ("calibration", "edge", "noise", "standstill")
#: the responses with a budget: runs-table column stem and unit suffix
RESPONSES: dict[str, str] = {
    "braking_distance": "m",
    "braking_distance_corrected": "m",
    "velocity_integral_corrected": "m2ps",
    "mfdd": "mps2",
}


def _z(x: float | None) -> float:
    return float(x) if x is not None and math.isfinite(x) else 0.0


@dataclass(frozen=True)
class BudgetInputs:
    """What the budgets need, SI (see the module docstring for the symbols)."""

    initial_speed_mps: float
    nominal_speed_mps: float
    braking_distance_m: float
    velocity_integral_m2ps: float
    delay_s: float
    mfdd_mps2: float
    reflector_gap_m: float
    reflector_gap_u_m: float
    edge1_u_s: float
    edge2_u_s: float
    gap_duration_s: float
    braking_duration_s: float
    sample_interval_s: float
    speed_noise_mps: float
    speed_noise_ar1: float
    #: the MFDD window: speeds at its ends [m/s] and the half width of the line fits [s]
    mfdd_speeds_mps: tuple[float, float] = (math.nan, math.nan)
    crossing_half_window_s: float = 0.025
    latency_u_s: float = 0.0
    #: the changes of s, VI and MFDD per unit height sensitivity [m², m³/s, m/s²]
    height_effect: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: the height sensitivity the speed was corrected with [1/m], its standard uncertainty
    #: [1/m], its correlation with the latency's error [1] and the height model's own
    #: relative error (a fraction of the correction, for a calibrated sensitivity) [1]
    height_per_m: float = 0.0
    height_u_per_m: float = 0.0
    latency_height_corr: float = 0.0
    height_model_u: float = 0.0
    standstill_speed_mps: float = math.nan
    standstill_speed_u_mps: float = math.nan
    standstill_deceleration_mps2: float = math.nan
    #: (duration [s], speed [m/s]) of every bridged dropout inside the braking
    dropouts: tuple[tuple[float, float], ...] = ()
    deceleration_spread_mps2: float = math.nan
    #: v0 from the light barrier (True) or the Correvit's line over a window [s] (False)
    light_barrier_v0: bool = True
    initial_speed_window_s: float = 0.2


@dataclass(frozen=True)
class ResponseBudget:
    """One response's budget: standard uncertainty per group, and for pooling the response's
    sensitivity to the relative calibration factor (``K_R``) and its edge group as it is with
    the factor pooled."""

    groups: dict[str, float]
    calibration_sensitivity: float
    edge_pooled: float
    #: what the height correction changed the response by, ``c E_R``
    height_correction: float = 0.0
    #: the response's change per unit height sensitivity ``E_R`` and per second of latency
    #: ``start_R`` (the corrections the campaign's estimates make are these times them)
    height_sensitivity: float = 0.0
    latency_sensitivity: float = 0.0
    total_u: float = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "total_u", math.sqrt(sum(g * g for g in self.groups.values())))

    @property
    def shared_u(self) -> float:
        """The part every run of the campaign or the day shares (:data:`SHARED_GROUPS`)."""
        return shared_own(self.groups, pooled_factor=False)[0]

    @property
    def own_u(self) -> float:
        """The run's own part (:data:`OWN_GROUPS`)."""
        return shared_own(self.groups, pooled_factor=False)[1]


def shared_own(groups: dict[str, float], *, pooled_factor: bool) -> tuple[float, float]:
    """The root sum of squares of the shared and of the own groups; with the factor pooled
    per test day its group is the day's, shared."""
    shared = [*SHARED_GROUPS, "calibration"] if pooled_factor else list(SHARED_GROUPS)
    own = [g for g in GROUPS if g not in shared]
    return (math.sqrt(sum(_z(groups.get(g)) ** 2 for g in shared)),
            math.sqrt(sum(_z(groups.get(g)) ** 2 for g in own)))


def latency_height_groups(latency_sensitivity: float, height_sensitivity: float,
                          latency_u_s: float, height_u_per_m: float, correlation: float,
                          model_u: float = 0.0) -> tuple[float, float]:
    """The latency and the height groups of one response (module docstring).

    ``latency_sensitivity`` is ``∂R/∂L`` [unit/s], ``height_sensitivity`` ``∂R/∂c``
    [unit·m], ``correlation`` that of the two estimates' errors, ``model_u`` the height
    model's own error as an absolute standard uncertainty [unit]. Non-finite inputs count as
    zero.
    """
    j_l, j_c = _z(latency_sensitivity), _z(height_sensitivity)
    s_l, s_c = abs(_z(latency_u_s)), abs(_z(height_u_per_m))
    rho = min(max(_z(correlation), -1.0), 1.0)
    latency = abs(j_l * s_l + j_c * s_c * rho)
    height = math.hypot(j_c * s_c * math.sqrt(1.0 - rho * rho), _z(model_u))
    return latency, height


def pooled_total(budget_groups: dict[str, float], calibration_sensitivity: float,
                 edge_pooled: float, pooled_factor_u_rel: float) -> dict[str, float]:
    """The groups with the calibration pooled: ``K_R u_k,day`` and the pooled edge group."""
    out = dict(budget_groups)
    out["calibration"] = abs(calibration_sensitivity) * pooled_factor_u_rel
    out["edge"] = edge_pooled
    return out


def noise_variance_factor(sample_interval_s: float, ar1: float) -> float:
    """``Δt (1 + ρ)/(1 − ρ)`` [s]: the variance of the integral of unit-variance AR(1) noise
    over a time T is this times T."""
    rho = min(max(_z(ar1), 0.0), 0.999)
    return sample_interval_s * (1 + rho) / (1 - rho)


def calibration_factor_u_rel(b: BudgetInputs) -> float:
    """Relative standard uncertainty of the run's own factor without the gap [1]: both edges
    and the Correvit's noise over the gap (the part that pooling averages)."""
    v0, gap = _z(b.initial_speed_mps), b.reflector_gap_m
    u_d = _z(b.speed_noise_mps) * math.sqrt(max(_z(b.gap_duration_s), 0.0)
                                            * noise_variance_factor(b.sample_interval_s,
                                                                    b.speed_noise_ar1))
    return math.sqrt((v0 * _z(b.edge1_u_s) / gap) ** 2 + (v0 * _z(b.edge2_u_s) / gap) ** 2
                     + (u_d / gap) ** 2)


def response_budgets(b: BudgetInputs) -> dict[str, ResponseBudget]:
    """The budget of every response of :data:`RESPONSES` with the run's own factor."""
    v0, vn, s = _z(b.initial_speed_mps), _z(b.nominal_speed_mps), _z(b.braking_distance_m)
    vi, td, mfdd = _z(b.velocity_integral_m2ps), _z(b.delay_s), _z(b.mfdd_mps2)
    gap = b.reflector_gap_m
    r = vn / v0 if v0 > 0 else 0.0
    s_c = s * r * r
    scale = {"braking_distance": s, "braking_distance_corrected": -s_c,
             "velocity_integral_corrected": -(vi - v0 * v0 * td) * r**3, "mfdd": mfdd}
    profile = {"braking_distance": s, "braking_distance_corrected": s_c,
               "velocity_integral_corrected": 2 * vi * r**3, "mfdd": mfdd}
    start = {"braking_distance": -v0, "braking_distance_corrected": -v0 * r * r,
             "velocity_integral_corrected": -vn * vn, "mfdd": 0.0}
    noise_f = noise_variance_factor(b.sample_interval_s, b.speed_noise_ar1)
    sigma = _z(b.speed_noise_mps)
    u_d_rel = sigma * math.sqrt(max(_z(b.gap_duration_s), 0.0) * noise_f) / gap
    u_s = sigma * math.sqrt(max(_z(b.braking_duration_s), 0.0) * noise_f)
    u_vi = 2 * sigma * math.sqrt(max(vi, 0.0) * noise_f)
    u1, u2 = _z(b.edge1_u_s), _z(b.edge2_u_s)
    dlnk_dt = v0 / gap                     # the scale's path per second of edge shift
    a_c, v_c, u_vc = (_z(b.standstill_deceleration_mps2), _z(b.standstill_speed_mps),
                      _z(b.standstill_speed_u_mps))
    u_stop_s = v_c * u_vc / a_c if a_c > 0 else 0.0
    u_stop_vi = v_c * v_c * u_vc / a_c if a_c > 0 else 0.0
    drop = [(_z(T), _z(v)) for T, v in b.dropouts]
    sa = _z(b.deceleration_spread_mps2)
    u_drop_s = math.sqrt(sum((T * T * sa / math.sqrt(12)) ** 2 for T, _ in drop))
    u_drop_vi = math.sqrt(sum((2 * v * T * T * sa / math.sqrt(12)) ** 2 for T, v in drop))
    mfdd_noise = _mfdd_noise(b, noise_f)
    e_s, e_vi, e_mfdd = (_z(x) for x in b.height_effect)
    height = {"braking_distance": e_s, "braking_distance_corrected": e_s * r * r,
              "velocity_integral_corrected": e_vi * r**3, "mfdd": e_mfdd}
    c_used = _z(b.height_per_m)
    noise = {"braking_distance": u_s, "braking_distance_corrected": u_s * r * r,
             "velocity_integral_corrected": u_vi * r**3, "mfdd": mfdd_noise}
    # v0 from the Correvit: the line's value at the window's end, twice its mean's sd
    n0 = max(b.initial_speed_window_s / b.sample_interval_s, 3.0)
    u_v0_rel = (0.0 if b.light_barrier_v0 or v0 <= 0
                else 2 * sigma * math.sqrt(noise_f / b.sample_interval_s / n0) / v0)
    stop = {"braking_distance": math.hypot(u_stop_s, u_drop_s),
            "braking_distance_corrected": math.hypot(u_stop_s, u_drop_s) * r * r,
            "velocity_integral_corrected": math.hypot(u_stop_vi, u_drop_vi) * r**3,
            "mfdd": 0.0}
    out = {}
    for name in RESPONSES:
        c, k_r, st = scale[name], profile[name], start[name]
        v0_path = c - k_r               # the path through v0 alone
        if b.light_barrier_v0:
            calibration = k_r * u_d_rel
            v0_part = v0_path           # with the factor pooled, the edges keep v0's path
        else:                           # v0 = k V: the gap's noise scales v0 too
            calibration = c * u_d_rel
            v0_part = 0.0
        edge = math.hypot(c * dlnk_dt * u1, (-c * dlnk_dt + st) * u2)
        edge_pooled = math.hypot(v0_part * dlnk_dt * u1, (-v0_part * dlnk_dt + st) * u2)
        latency, height_u = latency_height_groups(
            st, height[name], b.latency_u_s, b.height_u_per_m, b.latency_height_corr,
            _z(b.height_model_u) * abs(c_used * height[name]))
        groups = {
            "calibration": abs(calibration),
            "edge": edge,
            "gap": abs(c) * _z(b.reflector_gap_u_m) / gap,
            "latency": latency,
            "noise": math.hypot(noise[name], v0_path * u_v0_rel),
            "height": height_u,
            "standstill": stop[name],
        }
        out[name] = ResponseBudget(groups, calibration_sensitivity=k_r if b.light_barrier_v0
                                   else c, edge_pooled=edge_pooled,
                                   height_correction=c_used * height[name],
                                   height_sensitivity=height[name], latency_sensitivity=st)
    return out


def _mfdd_noise(b: BudgetInputs, noise_f: float) -> float:
    """The MFDD's noise: the window's ends and the integral between them."""
    mfdd = _z(b.mfdd_mps2)
    v_b, v_e = (_z(x) for x in b.mfdd_speeds_mps)
    if not (mfdd > 0 and v_b > v_e > 0):
        return 0.0
    span = (v_b * v_b - v_e * v_e) / (2 * mfdd)
    sigma = _z(b.speed_noise_mps)
    n_w = max(2 * b.crossing_half_window_s / b.sample_interval_s, 3.0)
    # the line's value at the window's centre: σ² (1+ρ)/(1−ρ) / n
    sigma_line = sigma * math.sqrt(noise_f / b.sample_interval_s / n_w)
    ends = math.hypot(v_b * sigma_line / mfdd, v_e * sigma_line / mfdd)
    integral = sigma * math.sqrt((v_b - v_e) / mfdd * noise_f)
    return mfdd * math.hypot(ends, integral) / span
