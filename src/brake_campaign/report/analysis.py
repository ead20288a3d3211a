"""The statistics a report shows, gathered from :mod:`brake_campaign.stats` in one place.

Each piece is computed independently: where one cannot be made (too few runs, a missing
column), the reason is kept and the report shows "not available" with it, and the rest of
the report is still built. Nothing is dropped silently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from brake_campaign.errors import BrakeCampaignError
from brake_campaign.process.budget.contrasts import contrast_systematics
from brake_campaign.process.campaign_qc import Finding, findings_of
from brake_campaign.process.constants import constants_table
from brake_campaign.stats import DEFAULT_RESPONSES
from brake_campaign.stats.compare import Comparison, compare_strategies
from brake_campaign.stats.decision import PRIMARY_RESPONSE, Decision, decide
from brake_campaign.stats.design import DesignCheck, check_design
from brake_campaign.stats.hazards import Hazard, design_hazards
from brake_campaign.stats.planning import planning_table
from brake_campaign.stats.robust import robustness_table
from brake_campaign.stats.variance import scatter_advice, variance_decomposition

# numerical failures of a fit that the report shows as the reason a table is missing
_FIT_ERRORS: tuple[type[Exception], ...] = (BrakeCampaignError, np.linalg.LinAlgError,
                                            ValueError, ZeroDivisionError)


@dataclass
class Analysis:
    """Everything statistical a report shows, or why it is not there.

    Attributes
    ----------
    comparisons : dict
        Response column -> :class:`~brake_campaign.stats.compare.Comparison`.
    errors : dict
        Piece (a response column, ``"design"``, ``"variance"``, ...) -> why it is missing.
    primary : str
        The primary response: the verdicts are on it (:mod:`brake_campaign.stats.decision`).
    decision : Decision or None
        The decision rule applied: verdicts, and the levers gated behind them.
    hazards : list of Hazard
        The design hazards of the primary comparison (:mod:`brake_campaign.stats.hazards`).
    """

    responses: tuple[str, ...]
    baseline: str | None
    comparisons: dict[str, Comparison] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    primary: str = PRIMARY_RESPONSE
    decision: Decision | None = None
    hazards: list[Hazard] = field(default_factory=list)
    design: DesignCheck | None = None
    variance: pd.DataFrame | None = None
    variance_advice: list[str] = field(default_factory=list)
    planning: pd.DataFrame | None = None
    robustness: pd.DataFrame | None = None
    #: the campaign-level QC findings (:mod:`brake_campaign.process.campaign_qc`), the
    #: instrument constants with their sources (:mod:`brake_campaign.process.constants`) and,
    #: by response, each contrast's systematic term from the shared instrument terms
    #: (:mod:`brake_campaign.process.budget.contrasts`)
    findings: list[Finding] = field(default_factory=list)
    constants: pd.DataFrame | None = None
    systematics: dict[str, pd.DataFrame] = field(default_factory=dict)

    @property
    def main(self) -> Comparison | None:
        """The comparison of the primary response (the corrected braking distance)."""
        return self.comparisons.get(self.primary)


def _why(err: Exception) -> str:
    return str(err) if isinstance(err, BrakeCampaignError) else f"{type(err).__name__}: {err}"


def held_constant_windows(config: Any) -> dict[str, list[Any]]:
    """``[held_constant]`` of a campaign config as ``{key: [lo, hi] or [allowed, ...]}``."""
    held = _get(config, "held_constant") or {}
    out: dict[str, list[Any]] = {}
    for key, window in dict(held).items():
        if hasattr(window, "lo") and hasattr(window, "hi"):
            out[key] = [float(window.lo), float(window.hi)]
        elif hasattr(window, "values") and not isinstance(window, Mapping):
            out[key] = list(window.values)
        elif isinstance(window, Mapping) and "lo" in window:
            out[key] = [float(window["lo"]), float(window["hi"])]
        else:
            out[key] = list(window)
    return out


def _get(config: Any, key: str) -> Any:
    if config is None:
        return None
    if isinstance(config, Mapping):
        return config.get(key)
    return getattr(config, key, None)


def config_value(config: Any, key: str) -> Any:
    """One field of a :class:`CampaignConfig` or of a campaign.toml mapping (None if absent)."""
    return _get(config, key)


def analyse(
    runs: pd.DataFrame,
    *,
    config: Any = None,
    comparison: Comparison | Mapping[str, Comparison] | None = None,
    responses: Sequence[str] = DEFAULT_RESPONSES,
    primary: str | None = None,
    better: Mapping[str, str] | None = None,
    n_resamples: int = 999,
) -> Analysis:
    """Run the comparisons and checks a campaign report shows.

    Parameters
    ----------
    runs : DataFrame
        The campaign's runs table.
    config : CampaignConfig or mapping, optional
        campaign.toml: its ``baseline_strategy`` and ``[held_constant]`` windows are used.
    comparison : Comparison or mapping, optional
        Comparisons already made (by the nightly batch), by response; the others are made here.
    responses : sequence of str
        Response columns.
    primary : str, optional
        The primary response (the pipeline's ``[stats] primary``): the corrected braking
        distance where it is compared, else the first response.
    better : mapping, optional
        Directions of good declared in the pipeline (``[stats] better``).
    n_resamples : int
        Bootstrap resamples and permutations of the robustness table.
    """
    baseline = config_value(config, "baseline_strategy")
    if primary is None:
        primary = PRIMARY_RESPONSE if PRIMARY_RESPONSE in responses else responses[0]
    if primary not in responses:
        responses = (primary, *responses)
    out = Analysis(responses=tuple(responses), baseline=baseline, primary=primary,
                   findings=findings_of(runs), constants=constants_table(runs))
    given: dict[str, Comparison] = {}
    if isinstance(comparison, Comparison):
        given[comparison.response] = comparison
    elif comparison is not None:
        given.update(comparison)
    for response in responses:
        if response in given:
            out.comparisons[response] = given[response]
            continue
        try:
            out.comparisons[response] = compare_strategies(runs, response=response,
                                                           baseline=baseline)
        except _FIT_ERRORS as err:
            out.errors[response] = _why(err)
    for response, comp in out.comparisons.items():
        out.systematics[response] = contrast_systematics(runs, response, comp.baseline)
    main = out.main
    if main is None:
        for piece in ("decision", "design", "variance", "planning", "robustness"):
            out.errors[piece] = f"no comparison of {primary}: " + out.errors.get(
                primary, "not made")
        return out
    try:
        out.decision = decide(out.comparisons, primary=primary, better=better)
    except _FIT_ERRORS as err:
        out.errors["decision"] = _why(err)
    try:
        out.design = check_design(runs, response=primary, baseline=main.baseline,
                                  held_constant=held_constant_windows(config))
    except _FIT_ERRORS as err:
        out.errors["design"] = _why(err)
    try:
        out.hazards = design_hazards(main, out.design)
    except _FIT_ERRORS as err:
        out.errors["hazards"] = _why(err)
    try:
        out.variance = variance_decomposition(main)
        out.variance_advice = scatter_advice(out.variance, unit=main.unit)
    except _FIT_ERRORS as err:
        out.errors["variance"] = _why(err)
    try:
        out.planning = planning_table(main)
    except _FIT_ERRORS as err:
        out.errors["planning"] = _why(err)
    try:
        out.robustness = robustness_table(main, n_resamples=n_resamples)
    except _FIT_ERRORS as err:
        out.errors["robustness"] = _why(err)
    return out
