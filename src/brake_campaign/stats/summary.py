"""Plain-text summary of a :class:`~brake_campaign.stats.compare.Comparison`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from brake_campaign.stats._runs import column_label

if TYPE_CHECKING:
    from brake_campaign.stats.compare import Comparison


def _p(p: float) -> str:
    if np.isnan(p):
        return "n/a"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _num(x: float, digits: int = 3) -> str:
    return "n/a" if np.isnan(x) else f"{x:.{digits}f}"


def comparison_summary(c: Comparison) -> str:
    """The comparison as lines of text: model, adjusted means, contrasts, checks, notes."""
    u = c.unit
    n_model = len(c.design.frame)
    lines = [
        f"Comparison of damper strategies on {column_label(c.response)} ({c.response}) [{u}]",
        f"Model: {c.model_name}",
        f"  why: {c.model_reason}",
        f"Baseline: {c.baseline} ({c.baseline_reason})",
        f"Runs: {n_model} in the model, {len(c.excluded)} not compared",
        "Covariates: " + (", ".join(c.design.covariates) or "none"),
        "",
        f"Adjusted means [{u}] (95 % interval), raw mean and runs:",
    ]
    width = max(len(s) for s in c.adjusted_means["strategy"])
    for r in c.adjusted_means.itertuples():
        mark = "  (baseline)" if r.is_baseline else ""
        lines.append(f"  {r.strategy:<{width}}  {r.adjusted_mean:8.3f}  "
                     f"[{r.ci_low:.3f}, {r.ci_high:.3f}]  raw {r.raw_mean:.3f}  "
                     f"n = {r.n}{mark}")
    lines += ["", f"Contrasts against {c.baseline} (adjusted; Holm-adjusted p; per cent by the "
                  f"{c.contrasts['pct_method'].iloc[0]}):"]
    for r in c.contrasts.itertuples():
        verdict = "differs" if r.significant else "no difference shown"
        lines.append(
            f"  {r.strategy:<{width}}  {r.estimate:+.3f} {u} [{r.ci_low:+.3f}, {r.ci_high:+.3f}]"
            f"  {r.estimate_pct:+.2f} % [{r.ci_low_pct:+.2f}, {r.ci_high_pct:+.2f}]"
            f"  p = {_p(r.p_value)}, Holm p = {_p(r.p_adjusted)}: {verdict}"
        )
        lines.append(
            f"  {'':<{width}}  naive difference of means {r.naive_estimate:+.3f} {u} "
            f"[{r.naive_ci_low:+.3f}, {r.naive_ci_high:+.3f}]"
        )
    o = c.overall
    lines += ["", f"Overall: {o['test']}: F = {_num(float(o['statistic']), 2)}, "
                  f"p = {_p(float(o['p_value']))}"]
    flagged = c.diagnostics[c.diagnostics["flagged"] & (c.diagnostics.index > 0)]
    lines.append("Checks: " + ("none flagged" if flagged.empty else ""))
    for r in flagged.itertuples():
        lines.append(f"  {r.check}: {r.detail}")
    if c.notes:
        lines += ["", "Notes:"]
        lines += [f"  - {t}" for t in c.notes]
    return "\n".join(lines)
