"""The report's sequential section: the decision, z against the boundaries by look, estimates.

Shown only for a campaign whose campaign.toml has a ``[sequential]`` plan
(:func:`add_sequential`): the status in words
(:func:`brake_campaign.stats.sequential.sequential_status`), one progress figure per primary
contrast (the look's z-statistic against the efficacy bounds ``+-b_k`` and the inner
futility wedge ``+-a_k``, by driven runs), the estimate adjusted for stopping beside the
naive one with the repeated confidence interval, and the looks as a table.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from brake_campaign.errors import StatisticsError
from brake_campaign.report.figures import Figure, _new, add_trace, figure, update_axis
from brake_campaign.report.report import Report
from brake_campaign.stats._runs import column_unit
from brake_campaign.stats.sequential import SequentialStatus, plan_from_config, sequential_status

SECTION = "sequential"
_LOOK_LABELS = {
    "look": "look", "runs": "driven runs", "estimate": "estimate", "se": "se", "df": "df",
    "fraction": "information fraction", "z": "z", "efficacy_z": "|z| >= (efficacy)",
    "futility_z": "|z| <= (futility)", "rci_low": "repeated CI low",
    "rci_high": "repeated CI high", "decision": "decision", "reason": "not analysed because",
}


def progress_figure(looks: pd.DataFrame, *, strategy: str, baseline: str) -> Figure:
    """The z-statistic of each look against its boundaries, by driven runs.

    Parameters
    ----------
    looks : DataFrame
        One contrast's rows of :attr:`SequentialStatus.looks` (``runs, z, efficacy_z,
        futility_z, decision``).
    strategy, baseline : str

    Returns
    -------
    Figure
        plotly's JSON schema as plain dicts (:data:`brake_campaign.report.figures.Figure`).
    """
    fig = figure()
    ok = looks[np.isfinite(looks["efficacy_z"].to_numpy(dtype=float))]
    x = ok["runs"].to_numpy(dtype=float)
    b = ok["efficacy_z"].to_numpy(dtype=float)
    a = ok["futility_z"].to_numpy(dtype=float)
    for sign in (1, -1):
        add_trace(fig, {"type": "scatter", "x": x, "y": sign * b, "mode": "lines+markers",
                        "name": "efficacy bound", "line": {"color": "#b2182b"},
                        "showlegend": sign == 1,
                        "hovertemplate": "runs %{x}: %{y:.2f}<extra>efficacy</extra>"})
        add_trace(fig, {"type": "scatter", "x": x, "y": sign * a, "mode": "lines+markers",
                        "name": "futility bound", "line": {"color": "#2166ac", "dash": "dash"},
                        "showlegend": sign == 1,
                        "hovertemplate": "runs %{x}: %{y:.2f}<extra>futility</extra>"})
    seen = looks[np.isfinite(looks["z"].to_numpy(dtype=float))]
    add_trace(fig, {
        "type": "scatter", "x": seen["runs"].to_numpy(), "y": seen["z"].to_numpy(),
        "mode": "lines+markers", "name": f"z: {strategy} - {baseline}",
        "line": {"color": "#222222"}, "marker": {"size": 9},
        "customdata": seen["decision"].astype(str).to_numpy(),
        "hovertemplate": "runs %{x}: z = %{y:.2f} (%{customdata})<extra></extra>"})
    update_axis(fig, "x", title="driven runs at the look")
    update_axis(fig, "y", title="z-statistic of the adjusted contrast")
    return _new(fig, height=360)


def estimates_table(status: SequentialStatus) -> pd.DataFrame:
    """Per primary contrast: the naive estimate, the one adjusted for stopping, the intervals.

    Parameters
    ----------
    status : SequentialStatus

    Returns
    -------
    DataFrame
    """
    c = status.contrasts
    unit = column_unit(status.plan.response)
    return pd.DataFrame({
        "contrast": c["strategy"] + " - " + c["baseline"],
        "decision": c["decision"],
        f"naive estimate [{unit}]": c.get("naive"),
        f"adjusted for stopping [{unit}]": c.get("adjusted"),
        f"stage-wise CI low [{unit}]": c.get("adjusted_low"),
        f"stage-wise CI high [{unit}]": c.get("adjusted_high"),
        f"repeated CI low [{unit}]": c.get("rci_low"),
        f"repeated CI high [{unit}]": c.get("rci_high"),
        "look": c["look"], "driven runs": c["runs"],
    })


def add_sequential(report: Report, runs: pd.DataFrame, config: Any) -> SequentialStatus | None:
    """Add the sequential section where the campaign has a ``[sequential]`` plan.

    Parameters
    ----------
    report : Report
    runs : DataFrame
        The campaign's runs table.
    config : CampaignConfig or None

    Returns
    -------
    SequentialStatus or None
        None where the campaign has no plan or its status cannot be made (then the section
        says why).
    """
    if config is None or getattr(config, "sequential", None) is None:
        return None
    try:
        plan = plan_from_config(config)
        status = sequential_status(runs, plan)
    except StatisticsError as err:
        report.add_unavailable(section=SECTION, title="Sequential status", reason=str(err))
        return None
    report.add_text(status.summary(), section=SECTION, title="Decision", preformatted=True,
                    caption="The looks follow the plan in campaign.toml; the estimate "
                            "adjusted for stopping is median-unbiased (stage-wise ordering), "
                            "the repeated confidence interval holds over all looks.")
    report.add_table(estimates_table(status), section=SECTION,
                     title="Estimates: naive and adjusted for stopping")
    for s in plan.primary:
        looks = status.looks[status.looks["strategy"] == s]
        report.add_figure(progress_figure(looks, strategy=s, baseline=plan.baseline),
                          section=SECTION, title=f"Progress: {s} against {plan.baseline}",
                          caption="z of each analysed look against the efficacy bounds and "
                                  "the non-binding futility wedge; looks without a bound "
                                  "could not be analysed (see the table).")
        shown = looks[[c for c in _LOOK_LABELS if c in looks.columns]]
        report.add_table(shown, section=SECTION, title=f"Looks: {s} against {plan.baseline}",
                         labels=_LOOK_LABELS, collapsed=True)
    return status
