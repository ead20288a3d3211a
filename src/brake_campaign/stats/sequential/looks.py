"""One contrast look by look: information, z against the boundaries, the decision, the estimate.

The input is what the covariate-adjusted model gave at each look: the estimate, its standard
error and degrees of freedom, the contrast's *variance factor* ``c_k`` (its variance per unit
residual variance, ``c' (X'X)^-1 c`` of the look's design: it holds the runs, their
covariates and any run lost to QC) and the residual scatter ``s_k``. The information of look
``j`` as seen at look ``k`` is ``I_j = 1 / (s_k^2 c_j)``: the design part is exact, and the
scale is the current, best estimate of the scatter, which re-estimates the earlier looks too
(so their fractions stay in order and the recursion's correlations ``sqrt(I_j / I_k) =
sqrt(c_k / c_j)`` are those of the model). The fraction ``I_j / I_max`` of the design's
maximum ``I_max = (drift / m)^2``, for the smallest difference that matters ``m``, sets what
each look may spend. ``I_max`` is the known-variance design's; the looks test t-statistics on
few degrees of freedom, which need more information for the same power, so each look aims
at the target :func:`~brake_campaign.stats.sequential.inference.t_target_information`
foresees from its information and df (``I_max`` for a normal statistic): without it the
campaign stopped at the known-variance information and fell short of the power (0.77
instead of 0.80 in ``benchmarks/sequential_campaign.py``). The boundaries are recomputed at
every look at these fractions (Lan & DeMets spending: the looks need not fall where they
were planned). The z-statistic of a look
is its model's t-statistic turned into z
(:func:`~brake_campaign.stats.sequential.inference.z_from_t`):

- a look stops *for a difference* when ``|z_k| >= b_k``;
- it stops *for no difference that matters* when ``|z_k| <= a_k``, the non-binding futility
  bound (by beta spending under a true difference of ``m``): a difference of ``m`` would
  rarely leave ``z`` this small;
- the *last* look, at the campaign's maximum number of runs or once the information reaches
  ``I_max``, spends what is left of the error; there the bounds meet.

A look whose variance factor did not fall since the last analysed look (runs lost, or added
only to other strategies) cannot spend error and decides nothing, unless it is the last one,
which is then analysed as if the information had grown by :data:`NO_GROWTH_STEP`. Once a
contrast has decided, it stays decided.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from brake_campaign.errors import StatisticsError, describe
from brake_campaign.stats.sequential.boundaries import Design, efficacy_bounds, futility_bounds
from brake_campaign.stats.sequential.inference import (
    repeated_ci,
    stagewise_estimate,
    t_quantile,
    t_target_information,
    z_from_t,
)

CONTINUE = "continue"
STOP_DIFFERENCE = "stop_difference"
STOP_NO_DIFFERENCE = "stop_no_difference"
DECIDED = "decided_before"
NO_DECISION = "no_decision"

#: relative growth given to the information of a last look whose information did not grow [1]
#: (a numerical device: it lets the last look spend the rest of the error)
NO_GROWTH_STEP = 1e-3

LOOK_COLUMNS: tuple[str, ...] = (
    "look", "estimate", "se", "df", "variance_factor", "scatter", "information",
    "target_information", "fraction", "t", "z", "efficacy_z",
    "futility_z", "efficacy_t", "futility_t", "rci_low", "rci_high", "final", "decision",
    "note",
)


@dataclass(frozen=True)
class ContrastLooks:
    """Outcome of :func:`analyse_contrast`.

    Attributes
    ----------
    looks : DataFrame
        One row per look (columns :data:`LOOK_COLUMNS`): the estimate, its standard error
        and df [unit], variance factor [1] and scatter [unit], information and the target
        information for the t-test [1/unit^2] and fraction [1] as seen at that look, the t-
        and z-statistics, the bounds on both scales, the repeated CI [unit], whether it is
        the last look, the decision and a note.
    decision : str
        :data:`CONTINUE`, :data:`STOP_DIFFERENCE` or :data:`STOP_NO_DIFFERENCE`.
    stop_look : int
        Number of the look that decided (0 while continuing).
    naive, adjusted, adjusted_low, adjusted_high : float
        At the deciding look: the model's estimate, the median-unbiased estimate and the
        stage-wise interval [unit]; while continuing the latest estimate and NaN.
    max_information : float
        The target information of the last analysed look [1/unit^2] (the design's
        ``I_max`` for a normal statistic).
    """

    looks: pd.DataFrame
    decision: str
    stop_look: int
    naive: float
    adjusted: float
    adjusted_low: float
    adjusted_high: float
    max_information: float


def analyse_contrast(
    estimates: Sequence[float] | np.ndarray,
    ses: Sequence[float] | np.ndarray,
    dfs: Sequence[float] | np.ndarray,
    variance_factors: Sequence[float] | np.ndarray,
    scatters: Sequence[float] | np.ndarray,
    *,
    design: Design,
    difference: float,
    final: bool,
) -> ContrastLooks:
    """The looks of one contrast against the design's boundaries.

    Parameters
    ----------
    estimates, ses : sequence of float
        The model's estimate and standard error at each look [unit], in look order.
    dfs : sequence of float
        Degrees of freedom of each standard error (``inf``: normal).
    variance_factors : sequence of float
        ``c_k``: the estimate's variance per unit residual variance [1].
    scatters : sequence of float
        ``s_k``: the model's residual sd at each look [unit].
    design : Design
        The planned design (two-sided); its ``alpha`` is this contrast's share.
    difference : float
        The smallest difference that matters ``m`` [unit], > 0.
    final : bool
        True when the last look is at the campaign's maximum number of runs.

    Returns
    -------
    ContrastLooks

    Examples
    --------
    Three looks of 20, 40 and 60 runs with the estimate settling at 1 m:

    >>> from brake_campaign.stats.sequential import design
    >>> from brake_campaign.stats.sequential.looks import analyse_contrast
    >>> d = design([1/3, 2/3, 1.0], power=0.8)
    >>> c = [3 / 10, 3 / 20, 3 / 30]
    >>> out = analyse_contrast([0.9, 0.95, 1.0], [0.5, 0.33, 0.26], [17, 37, 57], c,
    ...                        [0.9, 0.9, 0.92], design=d, difference=0.6, final=False)
    >>> out.looks["decision"].tolist()
    ['continue', 'continue', 'stop_difference']
    """
    if design.sided != 2:
        raise StatisticsError(describe("a campaign's contrasts are tested two-sided",
                                       expected="a design with sided = 2",
                                       found=f"sided = {design.sided}"))
    if not (difference > 0 and np.isfinite(difference)):
        raise StatisticsError(describe("the smallest difference that matters must be positive",
                                       expected="m > 0", found=repr(difference)))
    est, se, df, vf, sc = (np.asarray(x, dtype=float) for x in
                           (estimates, ses, dfs, variance_factors, scatters))
    if not (est.size == se.size == df.size == vf.size == sc.size) or np.any(~(se > 0)) \
            or np.any(~(vf > 0)) or np.any(~(sc > 0)):
        raise StatisticsError(describe(
            "looks need an estimate, a positive standard error, df, variance factor and "
            "scatter each", expected="equal lengths, positive errors",
            found=f"{est.size}, {se.size}, {df.size}, {vf.size}, {sc.size} values"))
    i_max = design.max_information(difference)
    tstat = est / se
    z = np.array([z_from_t(t, d) for t, d in zip(tstat, df, strict=True)])
    n = est.size
    last = n - 1
    beta_spending = design.futility_spending
    info = np.full(n, np.nan)
    target = np.full(n, np.nan)
    frac = np.full(n, np.nan)
    eff = np.full(n, np.nan)
    fut = np.full(n, np.nan)
    is_final = np.zeros(n, dtype=bool)
    decision = [NO_DECISION] * n
    notes = [""] * n
    used: list[int] = []
    stop = -1
    history: tuple[np.ndarray, np.ndarray] = (np.array([]), np.array([]))
    for k in range(n):
        raw = 1.0 / (sc[k] ** 2 * vf)  # every look's information as seen at look k
        target[k] = t_target_information(raw[k], df[k], i_max, alpha=design.alpha,
                                         power=design.power)
        seen = raw / target[k]
        info[k] = raw[k]
        frac[k] = seen[k]
        grew = not used or vf[k] < vf[used[-1]]
        if not grew and not (k == last and final):
            notes[k] = ("the contrast's information did not grow since the last analysed "
                        "look: this look cannot decide")
            continue
        cand = used + [k]
        t = seen[cand]
        if not grew:
            t[-1] = t[-2] * (1.0 + NO_GROWTH_STEP)
            notes[k] = ("information did not grow since the last analysed look; analysed as "
                        "the last look all the same")
        ends = bool(t[-1] >= 1.0 or (final and k == last))
        spend_at = np.minimum(t, 1.0)
        if ends:
            spend_at[-1] = 1.0
        b = efficacy_bounds(t, design.alpha, design.efficacy_spending, spend_at=spend_at)
        a = futility_bounds(t, b, 1.0 - design.power, design.drift, beta_spending,
                            spend_at=spend_at) if beta_spending is not None else np.zeros(t.size)
        if ends:
            a[-1] = b[-1]
        used = cand
        eff[k], fut[k], is_final[k] = b[-1], a[-1], ends
        history = (t, b)
        if abs(z[k]) >= b[-1]:
            decision[k], stop = STOP_DIFFERENCE, k
        elif a[-1] > 0 and abs(z[k]) <= a[-1]:
            decision[k], stop = STOP_NO_DIFFERENCE, k
            if ends:
                notes[k] = notes[k] or ("the last look: the bounds meet; no difference shown" +
                                        ("" if t[-1] >= 1.0 else
                                         ", with less information than planned"))
        else:
            decision[k] = CONTINUE
        if stop >= 0 or ends:
            break
    for k in range(n):
        if stop >= 0 and k > stop:
            decision[k] = DECIDED
            notes[k] = f"decided at look {stop + 1}"
    rci = [repeated_ci(est[k], se[k], df[k], eff[k]) if np.isfinite(eff[k]) else
           (-np.inf, np.inf) for k in range(n)]
    looks = pd.DataFrame({
        "look": np.arange(1, n + 1), "estimate": est, "se": se, "df": df,
        "variance_factor": vf, "scatter": sc, "information": info,
        "target_information": target, "fraction": frac,
        "t": tstat, "z": z, "efficacy_z": eff, "futility_z": fut,
        "efficacy_t": [t_quantile(e, d) if np.isfinite(e) else np.nan
                       for e, d in zip(eff, df, strict=True)],
        "futility_t": [t_quantile(f, d) if np.isfinite(f) else np.nan
                       for f, d in zip(fut, df, strict=True)],
        "rci_low": [r[0] for r in rci], "rci_high": [r[1] for r in rci],
        "final": is_final, "decision": decision, "note": notes,
    }, columns=list(LOOK_COLUMNS))
    i_reached = float(target[used[-1]]) if used else i_max
    if stop < 0:
        return ContrastLooks(looks=looks, decision=CONTINUE, stop_look=0,
                             naive=float(est[last]), adjusted=np.nan, adjusted_low=np.nan,
                             adjusted_high=np.nan, max_information=i_reached)
    t_hist, b_hist = history
    # the information on the scale of the estimate itself (z / estimate at the stop), so
    # that a stop at the first look gives back the naive estimate
    scale = (z[stop] / est[stop]) ** 2 / t_hist[-1] if est[stop] != 0 else i_reached
    mue, lo, hi = stagewise_estimate(float(z[stop]), t_hist * scale, b_hist,
                                     alpha=design.alpha)
    return ContrastLooks(
        looks=looks, decision=decision[stop], stop_look=stop + 1, naive=float(est[stop]),
        adjusted=mue, adjusted_low=lo, adjusted_high=hi, max_information=i_reached)
