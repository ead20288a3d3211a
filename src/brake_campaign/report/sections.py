"""Fill the comparison and nuisance sections of a :class:`~brake_campaign.report.report.Report`,
and say in one row per strategy what the verdicts were (for the nightly's index).

Each function takes the campaign's runs table and the
:class:`~brake_campaign.report.analysis.Analysis` and adds figures, tables and notes; what cannot be
shown is added as a "not available" notice with its reason. QC, diagnostics and per-run detail are
in :mod:`brake_campaign.report.sections_qc`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from brake_campaign.core import schema
from brake_campaign.report import figures as F
from brake_campaign.report.analysis import Analysis
from brake_campaign.report.labels import header, label, unit_text
from brake_campaign.report.report import Report
from brake_campaign.report.status import classify_runs, driving_order, is_empty
from brake_campaign.stats import LEVER_RESPONSES, column_unit
from brake_campaign.stats.compare import Comparison
from brake_campaign.stats.decision import BETTER, digits_for, signed


def _quantity(column: str) -> F.Quantity:
    return F.Quantity(column, label(column), column_unit(column))


def _strategies(runs: pd.DataFrame, analysis: Analysis) -> list[str]:
    present = sorted({str(s) for s in runs.get("strategy", pd.Series(dtype=str))
                      if not is_empty(s)})
    main = analysis.main
    base = main.baseline if main is not None else analysis.baseline
    if base in present:
        present.remove(base)
        present.insert(0, base)
    return present


def colors_for(runs: pd.DataFrame, analysis: Analysis) -> dict[str, str]:
    """The strategy colours used by every figure of one report."""
    return F.strategy_colors(_strategies(runs, analysis))


def _interval_text(lo: float, hi: float, digits: int, unit: str) -> str:
    return f"{signed(lo, digits)} to {signed(hi, digits)} {unit_text(unit)}".strip()


def outcome_sentence(r: Any, response: str, unit: str) -> str:
    """A supporting outcome's contrast in words, better or worse by its direction of good
    (95 % interval of its own; not part of the decision rule)."""
    d = digits_for(float(r.se))
    u = unit_text(unit)
    what = label(response)
    shown = bool(r.ci_low > 0 or r.ci_high < 0)
    if not shown:
        return (f"{r.strategy}: {what} not shown to differ from {r.baseline} "
                f"({_interval_text(r.ci_low, r.ci_high, d, unit)}, 95 %).")
    good = BETTER.get(response)
    judged = "" if good is None else (
        ": better" if (r.estimate < 0) == (good == "lower") else ": worse")
    return (f"{r.strategy}: {what} {'lower' if r.estimate < 0 else 'higher'} by "
            f"{abs(r.estimate):.{d}f} {u} ({abs(r.estimate_pct):.1f} %, 95 % interval "
            f"{_interval_text(r.ci_low, r.ci_high, d, unit)}) than {r.baseline}{judged}.")


def headline_rows(analysis: Analysis) -> list[dict[str, Any]]:
    """One row per strategy and outcome response: the verdicts on the primary response
    (``primary`` true), then each supporting outcome's contrast in words."""
    rows: list[dict[str, Any]] = []
    decision = analysis.decision
    for v in decision.verdicts if decision is not None else ():
        d = digits_for(v.se)
        rows.append({
            "strategy": v.strategy, "baseline": v.baseline, "response": header(v.response),
            "estimate": f"{signed(v.estimate, d)} {unit_text(v.unit)}",
            "interval": _interval_text(v.ci_low, v.ci_high, d, v.unit),
            "estimate_pct": f"{signed(v.estimate_pct, 2)} %",
            "confidence": v.confidence, "significant": v.shown, "judgement": v.judgement,
            "reading": v.sentence, "primary": True, "value": v.estimate,
            "value_pct": v.estimate_pct})
    for response, comp in analysis.comparisons.items():
        if response in LEVER_RESPONSES or response == analysis.primary:
            continue
        for r in comp.contrasts.itertuples():
            d = digits_for(float(r.se))
            shown = bool(r.ci_low > 0 or r.ci_high < 0)
            rows.append({
                "strategy": r.strategy, "baseline": r.baseline, "response": header(response),
                "estimate": f"{signed(r.estimate, d)} {unit_text(comp.unit)}",
                "interval": _interval_text(r.ci_low, r.ci_high, d, comp.unit),
                "estimate_pct": f"{signed(r.estimate_pct, 2)} %", "confidence": 0.95,
                "significant": shown, "judgement": "", "primary": False,
                "reading": outcome_sentence(r, response, comp.unit),
                "value": float(r.estimate), "value_pct": float(r.estimate_pct)})
    return rows


def run_counts(runs: pd.DataFrame, analysis: Analysis) -> dict[str, int]:
    """Runs counted, valid, discarded, aborted, failed, failing QC, and compared."""
    status = classify_runs(runs)["status"]
    main = analysis.main
    return {
        "counted": len(runs),
        "valid": int(status.isin(["ok", "warn"]).sum()),
        "discarded": int((status == "discarded").sum()),
        "aborted": int((status == "aborted").sum()),
        "failed": int((status == "failed").sum()),
        "qc_fail": int((status == "qc-fail").sum()),
        "compared": len(main.design.frame) if main is not None else 0,
    }


def add_instrument_constants(report: Report, analysis: Analysis) -> None:
    """The instrument constants with their sources (the campaign-level QC findings they give
    are on the first screen, :func:`brake_campaign.report.answer.add_answer`)."""
    if analysis.constants is not None and len(analysis.constants):
        report.add_table(analysis.constants, section="qc",
                         title="Instrument constants and where they come from",
                         caption="A vehicle.toml calibration (date, procedure), a data sheet, "
                                 "an estimate from this campaign, or a documented assumption.")


def _systematic_table(report: Report, comp: Comparison, analysis: Analysis) -> None:
    sysu = analysis.systematics.get(comp.response)
    if sysu is None or not len(sysu):
        return
    merged = comp.contrasts[["strategy", "estimate", "ci_low", "ci_high"]].merge(
        sysu[["strategy", "systematic_u", "latency_part", "height_part", "gap_part"]],
        on="strategy", how="left")
    report.add_table(merged, section="comparison",
                     title="Systematic term of each contrast beside its statistical interval",
                     caption="Standard uncertainty of the contrast from the instrument terms "
                             "the runs share whose effect depends on the strategy (the height "
                             "correction by the pitch, the latency by the speed, the tape by "
                             "the distance); a bound on a bias, not part of the interval.")


def _comparison_block(report: Report, runs: pd.DataFrame, comp: Comparison,
                      colors: Mapping[str, str], analysis: Analysis | None = None) -> None:
    q = _quantity(comp.response)
    heading = label(comp.response)
    sec = "comparison"
    compared = comp.design.frame
    strategies = [s for s in colors if s in set(compared["strategy"])]
    report.add_figure(F.distribution_figure(compared, q, strategies=strategies, colors=colors),
                      section=sec, title=f"{heading}: runs per strategy",
                      caption=f"{len(compared)} compared runs; excluded runs are listed below.")
    report.add_figure(F.forest_figure(comp.contrasts, q, baseline=comp.baseline), section=sec,
                      title=f"{heading}: adjusted contrasts",
                      caption="Diamonds: covariate-adjusted difference with 95 % interval; "
                              "open circles: naive difference of the raw means.")
    report.add_list([outcome_sentence(r, comp.response, comp.unit)
                     for r in comp.contrasts.itertuples()], section=sec,
                    title=f"{heading}: what the contrasts say",
                    caption="Each contrast's own 95 % interval; the verdict on the primary "
                            "response uses simultaneous intervals (see the first screen).")
    report.add_text(f"{comp.model_name}: {comp.model_reason}. Baseline {comp.baseline} "
                    f"({comp.baseline_reason}).", section=sec, title="Model and why")
    report.add_table(comp.contrasts, section=sec, title="Contrasts against the baseline",
                     columns=["strategy", "baseline", "unit", "estimate", "ci_low", "ci_high",
                              "estimate_pct", "ci_low_pct", "ci_high_pct", "p_value",
                              "p_adjusted", "n", "n_baseline", "naive_estimate",
                              "naive_ci_low", "naive_ci_high"], collapsed=True)
    if analysis is not None:
        _systematic_table(report, comp, analysis)
    report.add_table(comp.adjusted_means, section=sec, title="Adjusted means per strategy",
                     collapsed=True)
    report.add_table(comp.descriptive, section=sec, title="Descriptive statistics (compared runs)",
                     collapsed=True)
    report.add_table(comp.model_terms, section=sec, title="Model terms", collapsed=True)
    report.add_table(comp.covariates, section=sec, title="Nuisance parameters used or dropped",
                     collapsed=True)
    report.add_table(comp.excluded, section=sec, title="Runs not compared", collapsed=True)
    report.add_list(comp.notes, section=sec, title="Notes of the comparison")
    report.add_text(comp.summary(), section=sec, title=f"{heading}: the whole comparison as "
                    "text", preformatted=True, collapsed=True)


def add_comparison(report: Report, runs: pd.DataFrame, analysis: Analysis,
                   colors: Mapping[str, str]) -> None:
    """Per response: distributions, forest plot, the statistics tables and the model used
    (the levers have their own section, :mod:`brake_campaign.report.levers`)."""
    for response in analysis.responses:
        if response in LEVER_RESPONSES:
            continue
        comp = analysis.comparisons.get(response)
        if comp is None:
            report.add_unavailable(section="comparison", title=label(response),
                                   reason=analysis.errors.get(response, "not computed"))
            continue
        _comparison_block(report, runs, comp, colors, analysis)
    for key, title, frame in (("robustness", "Robustness of the headline contrasts",
                               analysis.robustness),
                              ("planning", "Planning: power as run and runs needed",
                               analysis.planning)):
        if frame is None:
            report.add_unavailable(section="comparison", title=title,
                                   reason=analysis.errors.get(key, "not computed"))
        else:
            report.add_table(frame, section="comparison", title=title)


def table21(runs: pd.DataFrame, comp: Comparison | None) -> pd.DataFrame:
    """The nuisance parameters (the thesis's Table 2.1) with this campaign's values."""
    used = {}
    if comp is not None:
        used = {r.column: (r.status, r.reason) for r in comp.covariates.itertuples()}
    rows = []
    for spec in schema.nuisance_parameters().values():
        col = spec.column
        if not col:
            measured = "not measured (no column)"
        elif col not in runs.columns:
            measured = "not available in the runs table"
        else:
            values = runs[col]
            n = int(values.notna().sum())
            if spec.kind == "numeric" and n:
                x = pd.to_numeric(values, errors="coerce")
                measured = (f"{n} runs, {x.min():.4g} to {x.max():.4g} "
                            f"{unit_text(spec.unit)}").strip()
            else:
                levels = sorted({str(v) for v in values.dropna()})
                measured = f"{n} runs: " + ", ".join(levels[:6]) + (" ..." if len(levels) > 6
                                                                    else "")
        status, reason = used.get(col, ("candidate" if spec.covariate else "not a covariate",
                                        ""))
        rows.append({"parameter": spec.label, "column": col or "–",
                     "unit": unit_text(spec.unit),
                     "time class": spec.time_class, "control class": spec.control_class,
                     "source": spec.source, "in this campaign": measured,
                     "in the model": status, "why": reason})
    return pd.DataFrame(rows)


def add_nuisance(report: Report, runs: pd.DataFrame, analysis: Analysis,
                 colors: Mapping[str, str]) -> None:
    """Parameter classes, response against each covariate, balance, drift, variance shares."""
    sec = "nuisance"
    main = analysis.main
    report.add_table(table21(runs, main), section=sec,
                     title="Nuisance parameters: classes and values in this campaign",
                     caption="Time class: short / medium / long run; control class: "
                             "controllable, measurable only, neither.")
    numeric = _numeric_covariates(runs)
    if main is not None and numeric:
        frame = main.design.frame.merge(
            runs[["run_id", *[c for c in numeric if c not in main.design.frame]]],
            on="run_id", how="left") if "run_id" in runs.columns else main.design.frame
        terms = main.model_terms
        slopes = {r.column: float(r.estimate) for r in terms.itertuples()
                  if r.kind == "covariate" and not r.level}
        report.add_figure(F.covariate_figure(frame, _quantity(main.response),
                                             [_quantity(c) for c in numeric], colors=colors,
                                             slopes=slopes),
                          section=sec, title="Response against each nuisance parameter",
                          caption="Solid line: the model's adjusted slope through the mean; "
                                  "dashed: least-squares line (parameter not in the model).")
    else:
        report.add_unavailable(section=sec, title="Response against each nuisance parameter",
                               reason="no comparison or no varying numeric parameter")
    design = analysis.design
    if design is not None and len(design.balance):
        bal = design.balance.assign(parameter=[
            f"{lbl} = {lev}" if lev else lbl
            for lbl, lev in zip(design.balance["label"], design.balance["level"], strict=True)])
        report.add_figure(F.balance_figure(bal, colors=colors), section=sec,
                          title="Balance across strategies",
                          caption="Standardised mean difference to the baseline; dotted ±0.1, "
                                  "dashed ±0.25.")
        report.add_table(design.balance, section=sec, title="Balance table", collapsed=True)
    else:
        report.add_unavailable(section=sec, title="Balance across strategies",
                               reason=analysis.errors.get("design", "no nuisance parameter"))
    drift_cols = [c for c in (analysis.responses[0], "disc_temp_start_degc", "tire_temp_degc",
                              "pavement_temp_degc") if c in runs.columns
                  and pd.to_numeric(runs[c], errors="coerce").notna().any()]
    if drift_cols and "strategy" in runs.columns:
        ordered = driving_order(runs)
        report.add_figure(F.drift_figure(ordered, [_quantity(c) for c in drift_cols],
                                         colors=colors),
                          section=sec, title="Run-order drift",
                          caption="All runs in driving order; dotted lines separate test days.")
    if design is not None:
        report.add_table(design.drift, section=sec, title="Drift over the run order")
        conf = design.order_confounding
        report.add_table(design.order, section=sec,
                         title="Position of each strategy in the day",
                         caption=f"Run order explained by the strategy: η² = "
                                 f"{float(conf['eta2']):.2f}, Kruskal-Wallis p = "
                                 f"{float(conf['p_value']):.3f}.")
        report.add_list(design.advice, section=sec, title="Advice on the design")
    if analysis.variance is not None:
        var = analysis.variance
        shares = pd.DataFrame({"parameter": var["label"],
                               "share_pct": 100.0 * var["share_of_total"].to_numpy(float)})
        report.add_figure(F.variance_figure(shares), section=sec,
                          title="Variance shares (type II ANOVA)",
                          caption="Share of the response's total variance each term explains "
                                  "after the others; correlated terms share the rest.")
        report.add_table(var, section=sec, title="Variance decomposition", collapsed=True)
        report.add_list(analysis.variance_advice, section=sec, title="What to hold tighter")
    else:
        report.add_unavailable(section=sec, title="Variance shares",
                               reason=analysis.errors.get("variance", "not computed"))


def _numeric_covariates(runs: pd.DataFrame) -> list[str]:
    out = []
    for spec in schema.nuisance_parameters().values():
        if (spec.kind != "numeric" or not spec.covariate or not spec.column
                or spec.column not in runs.columns):
            continue
        x = pd.to_numeric(runs[spec.column], errors="coerce").to_numpy(dtype=float)
        if np.isfinite(x).sum() >= 3 and np.nanstd(x) > 0 and spec.source != "design":
            out.append(spec.column)
    return out
