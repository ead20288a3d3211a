"""Tire model: Burckhardt curves, their optimum, load degression, errors."""

from __future__ import annotations

import numpy as np
import pytest

from brake_campaign.errors import ConfigError
from brake_campaign.synthetic.physical.tire import (
    TireParams,
    load_degression_factor,
    mu_burckhardt,
    mu_slip,
    optimum_slip,
)


def test_dry_asphalt_curve_matches_burckhardt_values() -> None:
    # Burckhardt dry asphalt: c1 = 1.2801, c2 = 23.99, c3 = 0.52
    lam = np.array([0.0, 0.1, 1.0])
    expected = 1.2801 * (1.0 - np.exp(-23.99 * lam)) - 0.52 * lam
    assert np.allclose(mu_slip(lam, "dry"), expected)
    assert mu_slip(np.array([1.0]), "dry")[0] == pytest.approx(0.7601, abs=1e-3)


@pytest.mark.parametrize("road", ["dry", "wet"])
def test_analytic_optimum_is_the_numerical_maximum(road: str) -> None:
    lam_opt, mu_max = optimum_slip(road)
    lam = np.linspace(0.0, 1.0, 100_001)
    mu = mu_slip(lam, road)
    assert lam[np.argmax(mu)] == pytest.approx(lam_opt, abs=1e-4)
    assert mu.max() == pytest.approx(mu_max, abs=1e-9)


def test_dry_grips_more_than_wet_and_peaks_at_larger_slip() -> None:
    lam_dry, mu_dry = optimum_slip("dry")
    lam_wet, mu_wet = optimum_slip("wet")
    assert mu_dry == pytest.approx(1.17, abs=0.01)
    assert mu_wet == pytest.approx(0.80, abs=0.01)
    assert lam_dry == pytest.approx(0.170, abs=0.002)
    assert lam_wet < lam_dry
    lam = np.linspace(0.0, 1.0, 201)
    assert np.all(mu_slip(lam, "dry")[1:] > mu_slip(lam, "wet")[1:])


def test_curve_is_odd_and_zero_at_zero_slip() -> None:
    lam = np.linspace(0.0, 1.0, 11)
    assert np.allclose(mu_slip(-lam, "dry"), -mu_slip(lam, "dry"))
    assert mu_slip(np.array([0.0]), "dry")[0] == 0.0


def test_compiled_curve_equals_numpy_curve() -> None:
    for lam in (-0.3, 0.0, 0.05, 0.17, 0.6, 1.0, 1.5):
        assert mu_burckhardt(lam, 1.2801, 23.99, 0.52) == pytest.approx(
            float(mu_slip(np.array([lam]), "dry")[0]), abs=1e-12)


def test_braking_force_is_degressive_in_wheel_load() -> None:
    p = TireParams()
    fz = np.linspace(1000.0, 9000.0, 9)
    fx = np.array([mu_slip(np.array([0.17]), "dry", fz_n=f)[0] * f for f in fz])
    assert np.all(np.diff(fx) > 0.0)                         # more load, more force ...
    assert np.all(np.diff(fx / fz) < 0.0)                    # ... but less than in proportion
    assert mu_slip(np.array([0.17]), "dry", fz_n=p.nominal_load_n)[0] == pytest.approx(
        optimum_slip("dry")[1], abs=1e-4)
    g = load_degression_factor(2 * p.nominal_load_n, p.nominal_load_n, p.load_degression,
                               p.degression_min, p.degression_max)
    assert g == pytest.approx(1.0 - p.load_degression)


def test_scale_multiplies_the_curve() -> None:
    lam = np.linspace(0.0, 1.0, 11)
    assert np.allclose(mu_slip(lam, "wet", mu_scale=0.9), 0.9 * mu_slip(lam, "wet"))


def test_unknown_road_condition_is_named() -> None:
    with pytest.raises(ConfigError, match=r"unknown road condition.*expected dry .*found 'icy'"):
        mu_slip(np.array([0.1]), "icy")
