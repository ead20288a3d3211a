"""The tire's truth per run: its μ-slip curve per wheel and its relaxation, for the accuracy
checks of the wheel-force analysis (the pipeline never reads it)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from brake_campaign.synthetic.physical.physics import RunConditions
from brake_campaign.synthetic.physical.tire import (
    TireParams,
    burckhardt_coeffs,
    load_degression_factor,
    optimum_slip,
)

WHEELS = ("fl", "fr", "rl", "rr")
#: the speed band of the ABS phase the wheel-load to braking-force lag is measured in, as
#: fractions of the initial speed (shared with the processing's default options)
LAG_SPEED_FRACTIONS = (0.8, 0.4)


def tire_truth(cond: RunConditions, signals: Mapping[str, np.ndarray], time_s: np.ndarray,
               truth: Mapping[str, float], tire: TireParams | None = None) -> dict[str, float]:
    """Truth columns of the tire: Burckhardt coefficients, optimum slip, μ_max per wheel, lag.

    ``mu_max_{w}`` is the peak of the steady μ-slip curve at the wheel's mean load from the
    speed crossing 0.8 v0 to 0.1 v0 (the MFDD window): the nominal curve times the run's peak
    scale times the load degression. ``fz_to_fb_lag_rise_true_s`` is the relaxation length over
    the mean speed in :data:`LAG_SPEED_FRACTIONS`; a falling load acts at once (0 s).
    """
    p = tire or TireParams()
    c1, c2, c3 = burckhardt_coeffs(cond.road_condition)
    slip_opt, mu_nom = optimum_slip(cond.road_condition)
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(signals["speed_mps"], dtype=np.float64)
    v0 = float(truth["initial_speed_mps"])
    after = t >= float(truth["t_trigger_s"])
    win = after & (v <= 0.8 * v0) & (v >= 0.1 * v0)
    out: dict[str, float] = {
        "tire_c1": c1, "tire_c2": c2, "tire_c3": c3, "tire_slip_opt": slip_opt,
        "tire_mu_max_nominal": mu_nom, "tire_relaxation_length_m": p.relaxation_length_m,
        "tire_nominal_load_n": p.nominal_load_n, "tire_load_degression": p.load_degression,
    }
    for w in WHEELS:
        fz = np.asarray(signals[f"fz_contact_{w}_n"], dtype=np.float64)
        fz_mean = float(fz[win].mean()) if win.any() else float("nan")
        g = load_degression_factor(fz_mean, p.nominal_load_n, p.load_degression,
                                   p.degression_min, p.degression_max)
        out[f"mu_max_{w}"] = mu_nom * cond.mu_peak_scale * g
        out[f"slip_opt_{w}"] = slip_opt
    hi, lo = LAG_SPEED_FRACTIONS
    band = after & (v <= hi * v0) & (v >= lo * v0)
    v_band = float(v[band].mean()) if band.any() else float("nan")
    out["fz_to_fb_lag_speed_true_mps"] = v_band
    out["fz_to_fb_lag_rise_true_s"] = p.relaxation_length_m / v_band
    out["fz_to_fb_lag_fall_true_s"] = 0.0
    return out
