"""Random intercept per test day: statsmodels MixedLM, fitted so that it converges.

Runs on different days differ by more than run-to-run scatter (track, weather, tyre wear), so
when a campaign spans several test days the comparison model gets a random intercept per day.

How it is fitted, and why:

- statsmodels ``MixedLM`` estimates the variance of the day intercepts by REML on a copy of
  the data with the response and the numeric covariates standardised (its optimiser is far
  more reliable on unit-scale data), trying Powell's method and then L-BFGS.
- Given that variance ratio, the fixed effects and the residual variance are computed by
  generalised least squares on the original scale. This is what MixedLM's fixed effects are
  at its optimum; computing them directly keeps the errors defined when the day variance
  sits on the boundary at zero (where MixedLM's Hessian is singular).
- With a handful of days the two variances are estimated poorly, and plugging them in makes
  the GLS errors too small. The covariance is therefore Kenward and Roger's (1997), which
  adds the effect of estimating the variances, and each contrast's t interval takes
  Satterthwaite's degrees of freedom ``2 var^2 / (g' W g)`` (``g``: the gradient of its
  variance in the two variances, ``W``: their covariance from the expected REML
  information), as lmerTest and pbkrtest do. A contrast within days gets about the residual
  df, one that leans on comparing days about the number of days; a normal (z) interval would
  be far too narrow then. In a balanced campaign both corrections vanish for contrasts
  within days.
- Warnings of the optimiser are recorded as notes, never discarded: a variance on the
  boundary means the days did not differ beyond the run-to-run scatter.
- Should MixedLM fail or not converge, the model falls back to OLS with fixed day effects
  and robust (HC2, Satterthwaite df) errors, and a note says so.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import pandas as pd
from statsmodels.regression.mixed_linear_model import MixedLM
from statsmodels.tools.sm_exceptions import ConvergenceWarning

from brake_campaign.stats._model import LinearFit, ModelDesign, day_dummies, fit_ols

MIXED_MODEL_NAME = "MixedLM (random intercept per test_day, REML, Kenward-Roger)"
FALLBACK_MODEL_NAME = "OLS with fixed test_day effects (HC2 robust errors, Satterthwaite df)"
_BOUNDARY_RATIO = 1e-6

_KNOWN_WARNINGS = (
    ("boundary of the parameter space", "boundary"),
    ("Random effects covariance is singular", "boundary"),
    ("Hessian matrix at the estimated parameter values is not positive definite", "hessian"),
)


def _standardised(design: ModelDesign) -> tuple[np.ndarray, np.ndarray]:
    y = design.y
    y_sd = float(np.std(y)) or 1.0
    Xs = design.X.to_numpy(dtype=float).copy()
    for j, c in enumerate(design.columns):
        if c.kind == "covariate" and c.level == "":
            sd = float(np.std(Xs[:, j]))
            if sd > 0:
                Xs[:, j] /= sd
    return (y - np.mean(y)) / y_sd, Xs


def _gls(design: ModelDesign, groups: np.ndarray, ratio: float) -> LinearFit:
    """Fixed effects and covariance by GLS at day-variance / residual-variance ``ratio``."""
    X = design.X.to_numpy(dtype=float)
    y = design.y
    n, p = X.shape
    levels = sorted(set(groups))
    # V0^-1 = I - ratio / (1 + ratio n_j) 1 1' within each day
    vix = X.copy()
    viy = y.copy()
    sizes = {}
    for g in levels:
        idx = groups == g
        nj = int(idx.sum())
        sizes[g] = nj
        w = ratio / (1.0 + ratio * nj)
        vix[idx] -= w * X[idx].sum(axis=0)
        viy[idx] -= w * y[idx].sum()
    xtvix = X.T @ vix
    beta = np.linalg.solve(xtvix, X.T @ viy)
    r = y - X @ beta
    vir = viy - vix @ beta
    scale = float(r @ vir) / (n - p)
    cov = scale * np.linalg.inv(xtvix)
    blup = {}
    for g in levels:
        idx = groups == g
        blup[g] = float(ratio * sizes[g] / (1.0 + ratio * sizes[g]) * r[idx].mean())
    day_part = np.array([blup[g] for g in groups])
    names = list(design.X.columns)
    return LinearFit(
        model_name=MIXED_MODEL_NAME,
        params=pd.Series(beta, index=names),
        cov=pd.DataFrame(cov, index=names, columns=names),
        df_resid=float(max(n - p - (len(levels) - 1), 1)),
        fitted=X @ beta + day_part,
        resid=r - day_part,
        residual_sd=float(np.sqrt(scale)),
        day_sd=float(np.sqrt(max(ratio, 0.0) * scale)),
        day_effects=blup,
        by_day=True,
    )


def kenward_roger(
    X: np.ndarray, groups: np.ndarray, sigma2: float, tau2: float
) -> tuple[np.ndarray, Callable[[np.ndarray], float]]:
    """Kenward-Roger covariance of the fixed effects and Satterthwaite df of a contrast.

    Parameters
    ----------
    X : ndarray
        Fixed-effects design (n x p).
    groups : ndarray
        Test day of each run.
    sigma2, tau2 : float
        REML residual and day-intercept variances [response unit^2].

    Returns
    -------
    cov : ndarray
        ``Phi + 2 Lambda``: the GLS covariance ``Phi = (X' V^-1 X)^-1`` plus Kenward and
        Roger's (1997) correction for estimating the two variances (their ``R_ij`` terms
        vanish: V is linear in the variances).
    df : callable
        Satterthwaite's df of ``c @ beta``: ``2 (c' Phi c)^2 / (g' W g)`` with
        ``g_i = d(c' Phi c) / d theta_i`` and ``W`` the inverse expected REML information.
    """
    n, p = X.shape
    levels = sorted(set(groups))
    Z = np.column_stack([(groups == g).astype(float) for g in levels])
    derivs = [np.eye(n), Z @ Z.T]  # dV / d sigma2, dV / d tau2
    vi = np.linalg.inv(sigma2 * derivs[0] + tau2 * derivs[1])
    vix = vi @ X
    phi = np.linalg.inv(X.T @ vix)
    proj = vi - vix @ phi @ vix.T
    pv = [proj @ d for d in derivs]
    info = np.array([[0.5 * np.trace(pv[i] @ pv[j]) for j in range(2)] for i in range(2)])
    w = np.linalg.inv(info)
    vdv = [vix.T @ d for d in derivs]  # X' V^-1 dV_i
    p_i = [-(a @ vix) for a in vdv]  # d(X' V^-1 X) / d theta_i
    correction = np.zeros((p, p))
    for i in range(2):
        for j in range(2):
            q_ij = vdv[i] @ vi @ derivs[j] @ vix
            correction += w[i, j] * (q_ij - p_i[i] @ phi @ p_i[j])
    cov = phi + 2 * phi @ correction @ phi
    df_max = float(n - p)

    def df(c: np.ndarray) -> float:
        v = float(c @ phi @ c)
        grad = np.array([-float(c @ phi @ p_i[i] @ phi @ c) for i in range(2)])
        denom = float(grad @ w @ grad)
        if not denom > 0:
            return df_max
        return float(np.clip(2 * v**2 / denom, 1.0, df_max))

    return 0.5 * (cov + cov.T), df


def fit_mixed(design: ModelDesign) -> LinearFit:
    """Fit the comparison model with a random intercept per ``test_day`` (module docstring)."""
    groups = design.groups()
    ys, Xs = _standardised(design)
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = MixedLM(ys, Xs, groups=groups).fit(reml=True, method=["powell", "lbfgs"])
            failure = None if result.converged else "the optimiser did not converge"
        except (np.linalg.LinAlgError, ValueError) as err:
            result, failure = None, f"{type(err).__name__}: {err}"
    kinds: set[str] = set()
    for w in caught:
        text = str(w.message)
        kind = next((k for pattern, k in _KNOWN_WARNINGS if pattern in text), None)
        if kind is not None:
            kinds.add(kind)
        elif issubclass(w.category, ConvergenceWarning | RuntimeWarning | UserWarning):
            notes.append(f"MixedLM warned: {text}")
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if failure is not None or result is None:
        fit = fit_ols(design, extra=day_dummies(design))
        return LinearFit(
            **{**fit.__dict__, "model_name": FALLBACK_MODEL_NAME, "by_day": True,
               "notes": (*notes, f"MixedLM failed ({failure}); fell back to OLS with fixed "
                                 "test_day effects and robust errors")},
        )
    ratio = float(np.asarray(result.cov_re).ravel()[0] / result.scale)
    if ratio < _BOUNDARY_RATIO:
        ratio = 0.0
        kinds.add("boundary")
    fit = _gls(design, groups, ratio)
    if "boundary" in kinds:
        notes.append(
            "day-to-day variance estimated at zero (boundary of the parameter space): the days "
            "did not differ beyond the run-to-run scatter, and the mixed model's estimates "
            "equal OLS'"
        )
    elif "hessian" in kinds:
        notes.append(
            "MixedLM's Hessian of the variance parameters was not positive definite; the "
            "fixed-effect errors come from the GLS and Kenward-Roger formulas instead"
        )
    sigma2 = fit.residual_sd**2
    try:
        cov, df_function = kenward_roger(design.X.to_numpy(dtype=float), groups, sigma2,
                                         ratio * sigma2)
    except np.linalg.LinAlgError as err:
        cov, df_function = fit.cov.to_numpy(), None
        notes.append(f"Kenward-Roger correction not computable ({err}): GLS errors on "
                     f"{fit.df_resid:.0f} df (n - p - (days - 1))")
    else:
        notes.append(
            "MixedLM errors: Kenward-Roger covariance (carries the uncertainty of the day and "
            "residual variances into the fixed effects) with Satterthwaite df; model-based, "
            "MixedLM has no heteroscedasticity-robust option"
        )
    names = list(fit.params.index)
    fit = LinearFit(**{**fit.__dict__, "cov": pd.DataFrame(cov, index=names, columns=names)})
    return LinearFit(**{**fit.__dict__, "notes": tuple(notes), "df_function": df_function})
