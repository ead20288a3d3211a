"""The linear model of a comparison: design matrix, robust OLS fit, the common fit type.

The design has an intercept, one treatment dummy per non-baseline strategy, the numeric
covariates centred at their campaign means (so coefficients keep their units: metres per
km/h, per degC ...), and treatment dummies of categorical covariates against their most
frequent level. Adjusted means average the model over the campaign's own covariate values
with the strategy set to each one in turn, which for this additive model is the prediction
at the mean numeric covariates and the observed shares of each categorical level.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from statsmodels.regression.linear_model import OLS

from brake_campaign.errors import StatisticsError, describe

HC2_LABEL = "HC2 robust errors, Satterthwaite df"


@dataclass(frozen=True)
class DesignColumn:
    """One column of the design matrix.

    ``kind`` is ``intercept``, ``strategy`` or ``covariate``; ``column`` the runs-table column
    it comes from; ``level`` the level of a dummy; ``center`` the mean a numeric covariate was
    centred at [unit of the covariate] (NaN for dummies).
    """

    name: str
    kind: str
    column: str
    level: str
    center: float


@dataclass(frozen=True)
class ModelDesign:
    """Design matrix, response and model rows of one comparison.

    Attributes
    ----------
    X : DataFrame
        Design matrix, one row per model run, columns named as in ``columns``.
    y : ndarray
        Response [unit of the response].
    columns : tuple of DesignColumn
    strategies : tuple of str
        Baseline first, then the others in alphabetical order.
    baseline : str
    frame : DataFrame
        The model runs: ``run_id``, ``strategy``, ``test_day``, ``run_order`` (where present),
        the response and the covariates.
    response : str
    covariates : tuple of str
    """

    X: pd.DataFrame
    y: np.ndarray
    columns: tuple[DesignColumn, ...]
    strategies: tuple[str, ...]
    baseline: str
    frame: pd.DataFrame
    response: str
    covariates: tuple[str, ...]

    @property
    def strategy_columns(self) -> list[str]:
        return [c.name for c in self.columns if c.kind == "strategy"]

    def weights(self) -> np.ndarray:
        """Rows L_s (baseline first) with adjusted mean of strategy s = L_s @ params."""
        mean_row = self.X.to_numpy(dtype=float).mean(axis=0)
        out = np.tile(mean_row, (len(self.strategies), 1))
        for j, c in enumerate(self.columns):
            if c.kind == "strategy":
                out[:, j] = [1.0 if c.level == s else 0.0 for s in self.strategies]
        return out

    def groups(self) -> np.ndarray:
        """Test day of each model run (one group when the table has no ``test_day``)."""
        if "test_day" in self.frame.columns:
            return self.frame["test_day"].astype(str).to_numpy()
        return np.zeros(len(self.frame), dtype=object).astype(str)


def strategy_dummy(level: str) -> str:
    return f"strategy[{level}]"


def build_design(
    frame: pd.DataFrame,
    response: str,
    baseline: str,
    covariates: Sequence[str],
    kinds: Mapping[str, str],
) -> ModelDesign:
    """Build the design of ``response ~ strategy + covariates`` (see module docstring)."""
    strategies = (baseline, *sorted(s for s in frame["strategy"].unique() if s != baseline))
    cols: dict[str, np.ndarray] = {"Intercept": np.ones(len(frame))}
    meta = [DesignColumn("Intercept", "intercept", "", "", np.nan)]
    for s in strategies[1:]:
        name = strategy_dummy(s)
        cols[name] = (frame["strategy"] == s).to_numpy(dtype=float)
        meta.append(DesignColumn(name, "strategy", "strategy", s, np.nan))
    for c in covariates:
        if kinds[c] == "numeric":
            x = frame[c].to_numpy(dtype=float)
            center = float(np.mean(x))
            cols[c] = x - center
            meta.append(DesignColumn(c, "covariate", c, "", center))
        else:
            v = frame[c].astype(str)
            counts = v.value_counts()
            # reference: most frequent level, ties broken alphabetically
            ordered = sorted(counts.index, key=lambda lev: (-counts[lev], lev))
            for lev in ordered[1:]:
                name = f"{c}[{lev}]"
                cols[name] = (v == lev).to_numpy(dtype=float)
                meta.append(DesignColumn(name, "covariate", c, lev, np.nan))
    keep = [k for k in ("run_id", "strategy", "test_day", "run_order") if k in frame.columns]
    model_frame = frame[keep + [response] + [c for c in covariates if c not in keep]].copy()
    return ModelDesign(
        X=pd.DataFrame(cols), y=frame[response].to_numpy(dtype=float), columns=tuple(meta),
        strategies=strategies, baseline=baseline, frame=model_frame.reset_index(drop=True),
        response=response, covariates=tuple(covariates),
    )


@dataclass(frozen=True)
class LinearFit:
    """A fitted comparison model, whatever estimated it.

    Attributes
    ----------
    model_name : str
        e.g. ``"OLS (HC2 robust errors, Satterthwaite df)"``.
    params : Series
        Coefficients by design column [response unit per covariate unit].
    cov : DataFrame
        Covariance of ``params`` (HC2 for OLS, GLS formula for MixedLM).
    df_resid : float
        Residual degrees of freedom; :meth:`df` gives those of a given contrast.
    fitted, resid : ndarray
        Fitted values and residuals [response unit] (conditional on the day for MixedLM).
    residual_sd : float
        Run-to-run residual standard deviation [response unit].
    day_sd : float
        Standard deviation of the random day intercept [response unit] (NaN for OLS).
    r_squared : float
        Share of the response variance the model explains (NaN for MixedLM).
    notes : tuple of str
    day_effects : dict
        Predicted day intercepts (BLUP) [response unit], MixedLM only.
    by_day : bool
        True where the model accounts for the test day (random or fixed day effects).
    """

    model_name: str
    params: pd.Series
    cov: pd.DataFrame
    df_resid: float
    fitted: np.ndarray
    resid: np.ndarray
    residual_sd: float
    day_sd: float = np.nan
    r_squared: float = np.nan
    notes: tuple[str, ...] = ()
    day_effects: dict[str, float] = field(default_factory=dict)
    by_day: bool = False
    df_basis: np.ndarray | None = field(default=None, repr=False)
    df_q2: np.ndarray | None = field(default=None, repr=False)
    df_qdiag: np.ndarray | None = field(default=None, repr=False)
    df_function: Callable[[np.ndarray], float] | None = field(default=None, repr=False)

    def df(self, c: np.ndarray) -> float:
        """Degrees of freedom of the t interval of the linear combination ``c @ params``.

        OLS with HC2 errors: Satterthwaite's df of the HC2 variance of ``c @ params`` when
        each strategy has its own scatter (the Bell-McCaffrey form with the scatter of each
        strategy estimated from its residuals; for two strategies without covariates this is
        exactly Welch's df). MixedLM: Satterthwaite's df from the REML information
        (:mod:`brake_campaign.stats.mixed`). Otherwise :attr:`df_resid`.
        """
        c = np.asarray(c, dtype=float)
        if self.df_function is not None:
            return self.df_function(c)
        if self.df_basis is None or self.df_q2 is None or self.df_qdiag is None:
            return self.df_resid
        w2 = (self.df_basis @ c) ** 2
        denom = float(w2 @ self.df_q2 @ w2)
        if denom <= 0:
            return self.df_resid
        return float(np.clip(float(w2 @ self.df_qdiag) ** 2 / denom, 1.0, self.df_resid))


def hat_diagonal(X: np.ndarray) -> np.ndarray:
    """Leverages h_ii of a full-rank design [1]."""
    q, _ = np.linalg.qr(X)
    return np.einsum("ij,ij->i", q, q)


def _satterthwaite_parts(
    X: np.ndarray, h: np.ndarray, resid: np.ndarray, strategy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pieces of the Satterthwaite df of HC2 variances (see :meth:`LinearFit.df`).

    The HC2 variance of ``c @ beta`` is ``e' W e`` with ``w = X (X'X)^-1 c / sqrt(1 - h)``
    and ``e = M eps``; with ``eps ~ N(0, Omega)`` its df is ``tr(A)^2 / tr(A^2)``,
    ``A = diag(w) M Omega M diag(w)``. ``Omega`` holds each strategy's residual variance,
    ``sum e_i^2 / sum M_ii`` over its runs.
    """
    xtx_inv = np.linalg.pinv(X.T @ X)
    m = np.eye(len(h)) - X @ xtx_inv @ X.T
    omega = np.empty(len(h))
    for s in set(strategy):
        k = strategy == s
        omega[k] = float(np.sum(resid[k] ** 2) / max(np.sum(np.diag(m)[k]), 1e-12))
    q = (m * omega[None, :]) @ m
    return (X @ xtx_inv) / np.sqrt(1.0 - h)[:, None], q * q, np.diag(q).copy()


def fit_ols(
    design: ModelDesign, *, extra: pd.DataFrame | None = None, cov_type: str = "HC2"
) -> LinearFit:
    """OLS with heteroscedasticity-robust errors: HC2 with Satterthwaite degrees of freedom.

    HC2 (each squared residual divided by ``1 - h_ii``) is unbiased when the scatter is
    equal and stays consistent when it is not. The t interval of each contrast takes
    Satterthwaite's df of its HC2 variance with each strategy's own scatter (the
    Bell-McCaffrey correction of Imbens & Kolesar 2016, in the form that reduces to Welch's
    test for two strategies), which keeps it honest in small campaigns with unequal group
    sizes and scatter. HC3 errors over-cover in campaigns of a few dozen runs with several
    covariates (97-99 % for a nominal 95 %, see ``benchmarks/calibrate_stats.py``);
    ``cov_type="HC3"`` (df ``n - p``) and ``"nonrobust"`` remain for comparison.

    ``extra`` adds columns (test-day fixed effects, for the fallback of the mixed model);
    adjusted means average over them with the campaign's own shares.
    """
    X = design.X if extra is None else pd.concat([design.X, extra], axis=1)
    Xa = X.to_numpy(dtype=float)
    h = hat_diagonal(Xa)
    exact = np.flatnonzero(h > 1 - 1e-8)
    if exact.size:
        runs = ", ".join(design.frame["run_id"].iloc[exact])
        raise StatisticsError(describe(
            "the model fits some runs exactly (leverage 1), so their residuals and the "
            "robust errors are undefined", run_id=runs,
            expected="every covariate level and strategy in at least two runs",
            found=f"leverage 1 for {exact.size} run(s)",
        ))
    res = OLS(design.y, Xa).fit(cov_type=cov_type, use_t=True)
    names = list(X.columns)
    params = pd.Series(res.params, index=names)
    cov = pd.DataFrame(res.cov_params(), index=names, columns=names)
    if not np.all(np.isfinite(cov.to_numpy())):
        raise StatisticsError(describe(
            f"{cov_type} covariance of the model is not finite", expected="finite errors",
            found="NaN or inf (design near singular)",
        ))
    basis = q2 = qdiag = None
    if cov_type == "HC2":
        basis, q2, qdiag = _satterthwaite_parts(Xa, h, np.asarray(res.resid),
                                                design.frame["strategy"].to_numpy())
    label = {"HC2": HC2_LABEL, "HC3": "HC3 robust errors",
             "nonrobust": "classical errors"}.get(cov_type, cov_type)
    return LinearFit(
        model_name=f"OLS ({label})",
        params=params, cov=cov, df_resid=float(res.df_resid),
        fitted=np.asarray(res.fittedvalues), resid=np.asarray(res.resid),
        residual_sd=float(np.sqrt(res.scale)), r_squared=float(res.rsquared),
        df_basis=basis, df_q2=q2, df_qdiag=qdiag,
    )


def day_dummies(design: ModelDesign) -> pd.DataFrame:
    """Treatment dummies of ``test_day`` against its first day (alphabetical)."""
    days = design.groups()
    levels = sorted(set(days))
    return pd.DataFrame(
        {f"test_day[{d}]": (days == d).astype(float) for d in levels[1:]}
    )
