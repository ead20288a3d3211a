"""Honest estimates of a sequential test: repeated confidence intervals, the estimate at a stop.

- **z from t.** The looks' statistics are t-statistics of the covariate-adjusted model with
  few degrees of freedom; each is turned into the z-statistic with the same tail chance,
  ``z = Phi^-1(F_t(t; df))``, and each z bound into the t quantile with the same tail chance,
  so a look rejects at the nominal level its bound allows (Jennison & Turnbull 2000,
  section 3.8, the "significance level" approach for an estimated variance).
- **Information for a t-test.** Turning t into z keeps the level, not the power: with few
  degrees of freedom a t-statistic of mean ``delta sqrt(I)`` gives a smaller z. A fixed
  t-test on ``nu`` df reaches the power of the z-test with the information ``I / r(nu)``,
  ``r(nu) = ((z_{1-alpha/2} + z_{power}) / (t_{1-alpha/2; nu} + t_{power; nu}))^2``, the usual
  t substitution in the sample-size formula (Julious 2004, *Statistics in Medicine* 23,
  1921-1986, eq. 2); :func:`t_target_information` asks the same of the sequential test at
  the degrees of freedom it will have when it gets there.
- **Repeated confidence intervals** (Jennison & Turnbull 1989; 2000, ch. 9): at look ``k``,
  ``estimate_k +- q_k se_k`` with ``q_k`` the efficacy bound of look ``k`` on the t scale.
  They hold the effect *simultaneously* over all looks with chance at least ``1 - alpha``,
  whatever the stopping rule, so they may be read at any look, also one that does not stop.
- **The estimate at a stop.** Stopping when an estimate is large makes the naive estimate at
  the stop too large in size. The median-unbiased estimate under the stage-wise ordering of
  the sample space (Armitage 1957; Tsiatis, Rosner & Mehta 1984; Jennison & Turnbull 2000,
  section 8.4) is the effect ``theta`` at which the observed stop is the median outcome:
  ``P_theta(stop earlier above the bound, or at this look with Z >= z_obs) = 1/2``; the same
  ordering at ``alpha / 2`` and ``1 - alpha / 2`` gives the stage-wise confidence interval.
  The futility bound is non-binding, so these computations ignore it, as the type I error
  does.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import optimize
from scipy import stats as sps

from brake_campaign.stats.sequential.integration import START, advance, cdf


def z_from_t(t: float, df: float) -> float:
    """The z-statistic with the tail chance of ``t`` on ``df`` degrees of freedom.

    Parameters
    ----------
    t : float
        A t-statistic [1].
    df : float
        Its degrees of freedom (``inf``: normal).

    Returns
    -------
    float
        ``sign(t) Phi^-1(1 - F_t(-|t|; df))`` [1].
    """
    if not np.isfinite(df):
        return float(t)
    return float(np.sign(t) * sps.norm.isf(sps.t.sf(abs(t), df)))


def t_quantile(bound: float, df: float) -> float:
    """The t value on ``df`` degrees of freedom with the tail chance of the z bound.

    Parameters
    ----------
    bound : float
        A bound on the z scale [1] (``inf``: none).
    df : float

    Returns
    -------
    float
        ``F_t^-1(Phi(bound); df)`` [1].
    """
    if not np.isfinite(bound):
        return float(bound)
    if not np.isfinite(df):
        return float(bound)
    return float(sps.t.isf(sps.norm.sf(bound), df))


def t_information_ratio(df: float, alpha: float, power: float) -> float:
    """Share of the z-test's power-giving information a t-test on ``df`` df has at a level.

    Parameters
    ----------
    df : float
        Degrees of freedom of the t-test (``inf``: normal, ratio 1).
    alpha : float
        Two-sided level [1].
    power : float
        Power [1].

    Returns
    -------
    float
        ``r = ((z_{1-alpha/2} + z_power) / (t_{1-alpha/2; df} + t_{power; df}))^2`` [1], in
        (0, 1]: the t-test needs ``1 / r`` times the information for the same power.

    Examples
    --------
    >>> from brake_campaign.stats.sequential.inference import t_information_ratio
    >>> round(t_information_ratio(10.0, 0.05, 0.8), 3), t_information_ratio(float("inf"), 0.05, 0.8)
    (0.813, 1.0)
    """
    if not np.isfinite(df):
        return 1.0
    z = sps.norm.isf(alpha / 2.0) + sps.norm.ppf(power)
    t = sps.t.isf(alpha / 2.0, df) + sps.t.ppf(power, df)
    return float((z / t) ** 2)


def t_target_information(information: float, df: float, max_information: float, *,
                         alpha: float, power: float) -> float:
    """The information a sequential t-test must reach, as foreseen at a look.

    The design's ``I_max`` holds for known variance. A look with the information ``I`` and
    ``nu`` df foresees the df growing with the information, ``nu u`` at ``u I``, and asks for
    the smallest ``u >= 1`` with ``u I r(nu u) >= I_max`` (:func:`t_information_ratio`); the
    target is then ``I_max / r(nu u)``. Re-estimated at every look, like the scatter.

    Parameters
    ----------
    information : float
        The look's information [1/unit^2].
    df : float
        Its degrees of freedom (``inf``: the target is ``I_max``).
    max_information : float
        The design's ``I_max`` [1/unit^2].
    alpha, power : float
        The design's two-sided level and power [1].

    Returns
    -------
    float
        The target information [1/unit^2], at least ``max_information``.

    Examples
    --------
    Half of ``I_max`` on 8 df: the df foreseen at the end, about 18, cost about 12 %:

    >>> from brake_campaign.stats.sequential.inference import t_target_information
    >>> round(t_target_information(5.0, 8.0, 10.0, alpha=0.05, power=0.8), 2)
    11.19
    """
    if not np.isfinite(df):
        return float(max_information)

    def short(u: float) -> float:
        return u * information * t_information_ratio(df * u, alpha, power) - max_information

    if short(1.0) >= 0.0:
        u = 1.0
    else:
        hi = 2.0
        while short(hi) < 0.0:
            hi *= 2.0
        u = float(optimize.brentq(short, 1.0, hi, xtol=1e-10))
    return float(max_information / t_information_ratio(df * u, alpha, power))


def repeated_ci(estimate: float, se: float, df: float, bound: float) -> tuple[float, float]:
    """Repeated confidence interval of one look.

    Parameters
    ----------
    estimate, se : float
        The look's estimate and standard error [unit].
    df : float
        Degrees of freedom of the standard error.
    bound : float
        The look's two-sided efficacy bound on the z scale [1].

    Returns
    -------
    low, high : float
        [unit]; infinite where the look spends no error.
    """
    q = t_quantile(bound, df)
    if not np.isfinite(q):
        return -np.inf, np.inf
    return estimate - q * se, estimate + q * se


def stagewise_p(theta: float, z_stop: float, info: Sequence[float] | np.ndarray,
                bounds: Sequence[float] | np.ndarray) -> float:
    """Chance under ``theta`` of an outcome at or above the observed stop, stage-wise.

    Parameters
    ----------
    theta : float
        The effect [unit].
    z_stop : float
        The z-statistic at the look where the test stopped [1].
    info : sequence of float
        Information of every look up to the stop [1/unit^2], increasing.
    bounds : sequence of float
        Two-sided efficacy bounds of the looks before the stop [1] (the last entry, the
        stopping look's, is not used).

    Returns
    -------
    float
        ``sum_{j < k} P_theta(continue to j, Z_j >= b_j) + P_theta(continue to k, Z_k >=
        z_stop)`` [1].
    """
    info = np.asarray(info, dtype=float)
    b = np.asarray(bounds, dtype=float)
    k = info.size - 1
    stage, above = START, 0.0
    for j in range(k):
        total = stage.continuing
        if np.isfinite(b[j]):
            above += float(total - cdf(stage, info[j], theta, b[j]))
        stage = advance(stage, info[j], theta, [(-b[j], b[j])])
    above += float(stage.continuing - cdf(stage, info[k], theta, z_stop))
    return above


def stagewise_estimate(
    z_stop: float,
    info: Sequence[float] | np.ndarray,
    bounds: Sequence[float] | np.ndarray,
    *,
    alpha: float = 0.05,
) -> tuple[float, float, float]:
    """Median-unbiased estimate and stage-wise confidence interval after a stop.

    Parameters
    ----------
    z_stop : float
        The z-statistic at the stopping look [1].
    info : sequence of float
        Information of every look up to the stop [1/unit^2].
    bounds : sequence of float
        Two-sided efficacy bounds of those looks [1].
    alpha : float
        Two-sided level of the interval [1].

    Returns
    -------
    estimate, low, high : float
        [unit]. At the first look these are the naive estimate and its interval.

    Examples
    --------
    A stop at the second of two looks just above its bound: the median-unbiased estimate
    is below the naive ``z / sqrt(I)``:

    >>> from brake_campaign.stats.sequential.inference import stagewise_estimate
    >>> est, lo, hi = stagewise_estimate(2.5, [2.0, 4.0], [2.797, 1.977])
    >>> round(est, 3) < round(2.5 / 4.0 ** 0.5, 3)
    True
    """
    info = np.asarray(info, dtype=float)
    se = 1.0 / np.sqrt(info[-1])
    naive = z_stop * se
    span = (abs(z_stop) + 12.0) * se

    def solve(target: float) -> float:
        def f(theta: float) -> float:
            return stagewise_p(theta, z_stop, info, bounds) - target
        lo, hi = naive - span, naive + span
        return float(optimize.brentq(f, lo, hi, xtol=1e-9 * se))

    return solve(0.5), solve(alpha / 2.0), solve(1.0 - alpha / 2.0)
