"""The decision rule of a campaign: a verdict per strategy, then why, with the error held.

The question a campaign answers is declared, not found afterwards: the **primary response**
(the corrected braking distance, unless the pipeline config declares another) and its
**direction of good** (:data:`BETTER`: a shorter distance is better, a higher MFDD is better).
Every other comparison is subordinate to it:

1. **Verdict.** Each strategy's covariate-adjusted contrast to the baseline on the primary
   response is tested at ``alpha / m`` (m strategies against the baseline: Bonferroni), so its
   ``1 - alpha / m`` interval is a simultaneous ``1 - alpha`` interval and a difference is
   "shown" exactly when it excludes zero. A verdict says better or worse by the direction of
   good; where no difference is shown it gives the interval and the difference that would
   have been found with 80 % power at the same level (:func:`~brake_campaign.stats.planning.
   detectable_difference`).
2. **Why, gated.** Only for a strategy whose primary difference is shown are the levers
   tested (the deceleration's time centroid ratio φ and the mean deceleration ā, since
   ``s = φ v0² / ā``), then, behind the levers, the friction utilisation (half of what the
   levers pass on) and the wheel-load dynamics per band (the other half, labelled
   exploratory). The strategy's ``alpha / m`` passes down that chain along a sequentially
   rejective graph (:func:`~brake_campaign.stats.gatekeeping.layered_graph`: Holm within a
   layer, half of a rejected hypothesis's share to the next layer), so the chance of any
   false claim, verdict or lever, is at most ``alpha`` whatever the truth.

``benchmarks/accuracy_decision_rule.py`` checks both halves on simulated campaigns: with the
strategy labels shuffled (no effect) a lever is named in at most ``alpha`` of them, and with a
planted effect on one lever it is that lever that is named.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import pandas as pd
from scipy import stats as sps

from brake_campaign.errors import StatisticsError, describe
from brake_campaign.stats._runs import column_unit
from brake_campaign.stats.compare import Comparison
from brake_campaign.stats.gatekeeping import graphical_test, layered_graph
from brake_campaign.stats.planning import detectable_difference

Better = Literal["lower", "higher"]

#: the primary response when the pipeline config declares none
PRIMARY_RESPONSE = "braking_distance_corrected_m"
#: family-wise error rate of the decision rule, and the power the detectable difference is for
ALPHA = 0.05
POWER = 0.8
#: the direction of good of the responses whose direction is not a matter of opinion: a
#: braking stops sooner, over a shorter distance, with a higher deceleration
BETTER: dict[str, Better] = {
    "braking_distance_corrected_m": "lower",
    "braking_distance_corrected_delay_m": "lower",
    "braking_distance_m": "lower",
    "braking_distance_onset_m": "lower",
    "braking_distance_onset_corrected_m": "lower",
    "velocity_integral_corrected_m2ps": "lower",
    "velocity_integral_m2ps": "lower",
    "stopping_time_s": "lower",
    "mfdd_mps2": "higher",
    "mean_deceleration_mps2": "higher",
    "mean_deceleration_onset_mps2": "higher",
}
#: what the verdict says the strategy does, by response: (lowers, raises)
VERBS: dict[str, tuple[str, str]] = {
    "braking_distance_corrected_m": ("shortens", "lengthens"),
    "braking_distance_corrected_delay_m": ("shortens", "lengthens"),
    "braking_distance_m": ("shortens", "lengthens"),
    "braking_distance_onset_m": ("shortens", "lengthens"),
    "stopping_time_s": ("shortens", "lengthens"),
}
#: words of a response in a verdict sentence
PHRASES: dict[str, str] = {
    "braking_distance_corrected_m": "the corrected braking distance",
    "braking_distance_corrected_delay_m": "the corrected braking distance (delay kept)",
    "braking_distance_m": "the braking distance",
    "braking_distance_onset_m": "the braking distance from the brake onset",
    "velocity_integral_corrected_m2ps": "the corrected velocity integral VI",
    "mfdd_mps2": "the MFDD",
    "stopping_time_s": "the stopping time",
}
PHI = "deceleration_centroid_ratio"
A_MEAN = "mean_deceleration_onset_mps2"
UTILISATION = "mu_utilisation"
BANDS: dict[str, str] = {"body": "0.5-3 Hz", "abs": "3-8 Hz", "hop": "8-20 Hz"}
BAND_RESPONSES: tuple[str, ...] = tuple(f"fz_{axle}_std_{band}_n" for axle in ("front", "rear")
                                        for band in BANDS)
#: the gated families after the primary response, in the order they are tested; families
#: of one layer share what the layer before passes on, each the same part of it
FAMILIES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("lever", (PHI, A_MEAN)),
    ("friction", (UTILISATION,)),
    ("band", BAND_RESPONSES),
)
LAYERS: tuple[tuple[str, ...], ...] = (("lever",), ("friction", "band"))
TEST_COLUMNS: tuple[str, ...] = (
    "strategy", "baseline", "family", "response", "unit", "estimate", "estimate_pct", "se",
    "df", "p_value", "level", "tested", "rejected", "confidence", "ci_low", "ci_high",
    "exploratory",
)


def better_of(response: str, declared: Mapping[str, str] | None = None) -> Better:
    """The direction of good of ``response``: declared (pipeline config) or :data:`BETTER`.

    Raises
    ------
    StatisticsError
        Neither says it.
    """
    given = dict(declared or {}).get(response) or BETTER.get(response)
    if given not in ("lower", "higher"):
        raise StatisticsError(describe(
            f"no direction of good for the primary response {response!r}",
            expected="'lower' or 'higher' in the pipeline config's [stats] better table",
            found=repr(given)))
    return "lower" if given == "lower" else "higher"


def digits_for(scale: float) -> int:
    """Decimals that show a quantity of uncertainty ``scale`` to two significant figures."""
    if not (np.isfinite(scale) and scale > 0):
        return 2
    return max(0, 1 - math.floor(math.log10(scale)))


@dataclass(frozen=True)
class Verdict:
    """The answer for one strategy against the baseline on the primary response.

    ``ci_low, ci_high`` are at ``confidence`` (``1 - level``): simultaneous ``1 - alpha``
    intervals over the strategies. ``judgement`` is ``"better"``, ``"worse"`` or ``""`` (no
    difference shown); ``detectable`` the difference found with 80 % power at ``level``.
    """

    strategy: str
    baseline: str
    response: str
    unit: str
    better: Better
    estimate: float
    estimate_pct: float
    se: float
    df: float
    ci_low: float
    ci_high: float
    confidence: float
    level: float
    p_value: float
    shown: bool
    judgement: str
    detectable: float
    n: int
    n_baseline: int
    sentence: str


@dataclass(frozen=True)
class Decision:
    """Outcome of :func:`decide`.

    Attributes
    ----------
    primary, better : str
        The primary response and its direction of good.
    alpha : float
        Family-wise error rate held over the verdicts and every gated test.
    verdicts : tuple of Verdict
        One per strategy against the baseline.
    tests : DataFrame
        Every hypothesis of the rule, the primary ones first (columns :data:`TEST_COLUMNS`):
        ``level`` the share of ``alpha`` it was tested at (0: not tested, its gate closed),
        ``ci_low, ci_high`` its interval at ``1 - level`` (NaN where not tested).
    missing : dict
        Gated response -> why it is not in the rule (no comparison of it).
    """

    primary: str
    better: Better
    alpha: float
    baseline: str
    verdicts: tuple[Verdict, ...]
    tests: pd.DataFrame
    missing: dict[str, str] = field(default_factory=dict)

    def named(self, strategy: str, family: str | None = None) -> pd.DataFrame:
        """The gated tests rejected for ``strategy`` (of ``family`` where given)."""
        t = self.tests
        keep = (t["strategy"] == strategy) & t["rejected"] & (t["family"] != "primary")
        if family is not None:
            keep &= t["family"] == family
        return t[keep]


def _interval(est: float, se: float, df: float, level: float) -> tuple[float, float]:
    if level <= 0 or not (np.isfinite(se) and se > 0):
        return math.nan, math.nan
    q = float(sps.t.ppf(1 - level / 2, df))
    return est - q * se, est + q * se


def signed(value: float, digits: int) -> str:
    """``value`` with its sign, the minus as the typographic one (−0.57, +0.29)."""
    return f"{value:+.{digits}f}".replace("-", "\u2212")


def verdict_sentence(v: Verdict, *, alpha: float = ALPHA) -> str:
    """The verdict as one sentence: better or worse and by how much, or the interval and the
    difference that would have been detected."""
    d = digits_for(v.se)
    u = "" if v.unit in ("", "1") else f" {v.unit}"
    phrase = PHRASES.get(v.response, v.response.replace("_", " "))
    simultaneous = " simultaneous" if v.level < alpha * (1 - 1e-9) else ""
    conf = f"{100 * (1 - alpha):.0f} %{simultaneous} interval"
    if v.shown:
        lower, higher = VERBS.get(v.response, ("lowers", "raises"))
        lo, hi = sorted((abs(v.ci_low), abs(v.ci_high)))
        return (f"{v.strategy} {lower if v.estimate < 0 else higher} {phrase} by "
                f"{abs(v.estimate):.{d}f}{u} ({abs(v.estimate_pct):.1f} %, {conf} {lo:.{d}f} "
                f"to {hi:.{d}f}{u}) against {v.baseline}: {v.judgement}.")
    return (f"No difference shown: {v.strategy} lies within {signed(v.ci_low, d)} to "
            f"{signed(v.ci_high, d)}{u} of {v.baseline} ({conf}); a difference of "
            f"{v.detectable:.{d}f}{u} would have been detected with {100 * POWER:.0f} % power.")


def _contrast_row(comp: Comparison, strategy: str) -> pd.Series | None:
    rows = comp.contrasts[comp.contrasts["strategy"] == strategy]
    return None if rows.empty else rows.iloc[0]


def decide(comparisons: Mapping[str, Comparison], *, primary: str = PRIMARY_RESPONSE,
           better: Mapping[str, str] | None = None, alpha: float = ALPHA,
           families: Sequence[tuple[str, Sequence[str]]] = FAMILIES,
           layers: Sequence[Sequence[str]] = LAYERS) -> Decision:
    """Apply the decision rule (module docstring) to a campaign's comparisons.

    Parameters
    ----------
    comparisons : mapping
        Response column -> :class:`~brake_campaign.stats.compare.Comparison`; the primary
        one is required, the gated ones are used where present.
    primary : str
        The primary response, e.g. ``braking_distance_corrected_m`` [m].
    better : mapping, optional
        Directions of good declared in the pipeline config, by response (``"lower"`` or
        ``"higher"``), over :data:`BETTER`.
    alpha : float
        Family-wise error rate [1].
    families : sequence of (name, responses)
        The gated families (:data:`FAMILIES`); a family named ``"band"`` is marked
        exploratory.
    layers : sequence of sequences of family names
        The order the families are gated in (:data:`LAYERS`); the families of one layer
        share its level equally.

    Returns
    -------
    Decision

    Raises
    ------
    StatisticsError
        No comparison of the primary response, or no direction of good for it.
    """
    if primary not in comparisons:
        raise StatisticsError(describe(f"no comparison of the primary response {primary!r}",
                                       found=", ".join(comparisons) or "no comparison"))
    good = better_of(primary, better)
    comp = comparisons[primary]
    strategies = [str(s) for s in comp.contrasts["strategy"]]
    m = max(len(strategies), 1)
    unit = comp.unit
    missing = {r: "not compared" for _, rs in families for r in rs if r not in comparisons}
    rows: list[dict[str, object]] = []
    for s in strategies:
        chain: list[list[tuple[str, str, pd.Series]]] = [[("primary", primary,
                                                           _contrast_row(comp, s))]]
        weights: list[list[float]] = [[1.0]]
        members = dict(families)
        for layer_families in layers:
            layer: list[tuple[str, str, pd.Series]] = []
            present: list[list[tuple[str, str, pd.Series]]] = []
            for family in layer_families:
                found = []
                for r in members.get(family, ()):
                    row = _contrast_row(comparisons[r], s) if r in comparisons else None
                    if row is not None and np.isfinite(float(row["p_value"])):
                        found.append((family, r, row))
                if found:
                    present.append(found)
            for found in present:  # each family the same part of the layer
                layer += found
            chain.append(layer)
            weights.append([1.0 / (len(present) * len(found)) for found in present
                            for _ in found])
        w, g = layered_graph([wts if wts else 0 for wts in weights])
        flat = [h for layer in chain for h in layer]
        result = graphical_test([float(h[2]["p_value"]) for h in flat], w / m, g, alpha=alpha)
        for (family, response, row), rejected, level in zip(flat, result.rejected,
                                                            result.level, strict=True):
            est, se, df = float(row["estimate"]), float(row["se"]), float(row["df"])
            lo, hi = _interval(est, se, df, float(level))
            rows.append({
                "strategy": s, "baseline": comp.baseline, "family": family,
                "response": response, "unit": str(row.get("unit", column_unit(response))),
                "estimate": est, "estimate_pct": float(row["estimate_pct"]), "se": se,
                "df": df, "p_value": float(row["p_value"]), "level": float(level),
                "tested": bool(level > 0), "rejected": bool(rejected),
                "confidence": 1.0 - float(level) if level > 0 else math.nan,
                "ci_low": lo, "ci_high": hi, "exploratory": family == "band",
            })
    tests = pd.DataFrame(rows, columns=list(TEST_COLUMNS))
    verdicts = []
    for s in strategies:
        t = tests[(tests["strategy"] == s) & (tests["family"] == "primary")].iloc[0]
        row = _contrast_row(comp, s)
        assert row is not None
        level = alpha / m
        est, se, df = float(t["estimate"]), float(t["se"]), float(t["df"])
        lo, hi = _interval(est, se, df, level)
        shown = bool(t["rejected"])
        judgement = "" if not shown else (
            "better" if (est < 0) == (good == "lower") else "worse")
        v = Verdict(strategy=s, baseline=comp.baseline, response=primary, unit=unit,
                    better=good, estimate=est, estimate_pct=float(t["estimate_pct"]), se=se,
                    df=df, ci_low=lo, ci_high=hi, confidence=1 - level, level=level,
                    p_value=float(t["p_value"]), shown=shown, judgement=judgement,
                    detectable=detectable_difference(se, df, alpha=level, power=POWER),
                    n=int(row["n"]), n_baseline=int(row["n_baseline"]), sentence="")
        verdicts.append(replace(v, sentence=verdict_sentence(v, alpha=alpha)))
    return Decision(primary=primary, better=good, alpha=alpha, baseline=comp.baseline,
                    verdicts=tuple(verdicts), tests=tests, missing=missing)

