"""The levers section of a campaign report: why a strategy changed the distance.

From the brake onset to standstill the deceleration integrates to the speed at the onset v, so
the distance from the onset is ``s = φ v² / ā`` (φ the deceleration's time centroid over the
stopping time, ā = v / T; both from the onset, after the campaign's pooled calibration). A
strategy can only shorten it by raising the time-average of the braking force (ā up; the
friction utilisation says whether the wheels used more of their curves' peaks) or by moving
braking force from later to earlier times (φ down), and it acts through the wheel loads, whose
dynamics per band show how. The section draws these metrics by strategy, the adjusted
contrasts of :data:`~brake_campaign.stats.LEVER_RESPONSES`, and one sentence per strategy that
names what the decision rule (:mod:`brake_campaign.stats.decision`) found: a lever is named
only for a strategy whose verdict shows a difference, and only where its test passes at the
share of the 5 % it was given, so that no lever is named by chance in more than 5 % of
campaigns where nothing happened.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from brake_campaign.report import figures_levers as FL
from brake_campaign.report.analysis import Analysis
from brake_campaign.report.figures import Quantity
from brake_campaign.report.labels import STAT_LABELS
from brake_campaign.report.report import Report
from brake_campaign.stats import LEVER_RESPONSES, column_unit
from brake_campaign.stats.decision import Decision

SECTION = "levers"
WHEELS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
PHI = "deceleration_centroid_ratio"
A_MEAN = "mean_deceleration_onset_mps2"
UTILISATION = "mu_utilisation"
BANDS: dict[str, str] = {"body": "0.5-3 Hz", "abs": "3-8 Hz", "hop": "8-20 Hz"}

#: short labels of the lever responses (axes, forest plot, sentences)
LEVER_LABELS: dict[str, str] = {
    PHI: "φ = t_c / T",
    A_MEAN: "Mean deceleration ā = v / T from the onset",
    UTILISATION: "Friction utilisation (4 wheels)",
    **{f"fz_{axle}_std_{band}_n": f"Wheel-load std {hz}, {axle}"
       for axle in ("front", "rear") for band, hz in BANDS.items()},
}
#: per-wheel metrics drawn by wheel and strategy: (column pattern, label, unit); μ_max's
#: intervals and the pooled peak slip's are in :func:`tire_table`
FRICTION_PER_WHEEL: tuple[tuple[str, str, str], ...] = (
    ("mu_utilisation_{w}", "Friction utilisation", "1"),
    ("mu_max_{w}", "μ_max of the fitted curve", "1"),
    ("slip_beyond_peak_share_{w}", "Time share beyond the peak slip", "1"),
)
LOAD_PER_WHEEL: tuple[tuple[str, str, str], ...] = tuple(
    (f"fz_{{w}}_std_{band}_n", f"Wheel-load std {hz}", "N") for band, hz in BANDS.items())


def _pct(t: pd.Series) -> str:
    return f"{float(t['estimate_pct']):+.1f} %".replace("-", "\u2212")


def lever_sentences(decision: Decision) -> list[str]:
    """One sentence per strategy: what the decision rule found it moved against the baseline.

    φ down is braking force moved earlier, ā up the time-average of the braking force raised;
    the friction utilisation and the wheel-load bands (exploratory) that the rule names are
    added as what went with it. A strategy whose verdict shows no difference gets a sentence
    that says its levers were not tested.
    """
    out = []
    base = decision.baseline
    for v in decision.verdicts:
        s = v.strategy
        if not v.shown:
            out.append(f"{s} against {base}: the corrected distance shows no difference, so "
                       "its levers were not tested (a lever that moved without moving the "
                       "distance is not named).")
            continue
        named = decision.named(s)
        by = {r: t for r, t in zip(named["response"], named.to_dict("records"), strict=True)}
        parts = []
        if PHI in by:
            parts.append(("moved braking force earlier" if by[PHI]["estimate"] < 0
                          else "moved braking force later") + f" (φ {_pct(by[PHI])})")
        if A_MEAN in by:
            parts.append(("raised" if by[A_MEAN]["estimate"] > 0 else "lowered")
                         + f" the time-average of the braking force (ā {_pct(by[A_MEAN])})")
        sentence = f"{s} against {base}: " + (" and ".join(parts) if parts else
                                              "neither lever shown at the share of 5 % it "
                                              "was tested at")
        if PHI in by and A_MEAN in by:
            both = float(by[PHI]["estimate_pct"]) - float(by[A_MEAN]["estimate_pct"])
            sentence += (f"; by s = φ v² / ā these two alone move the distance by about "
                         f"{both:+.1f} %".replace("-", "\u2212"))
        if UTILISATION in by:
            sentence += ("; it used " + ("more" if by[UTILISATION]["estimate"] > 0 else "less")
                         + f" of the friction available (utilisation {_pct(by[UTILISATION])})")
        bands = [f"{LEVER_LABELS[r]} {'up' if t['estimate'] > 0 else 'down'} {_pct(t)}"
                 for r, t in by.items() if r.startswith("fz_")]
        if bands:
            sentence += "; wheel loads (exploratory): " + ", ".join(bands)
        out.append(sentence + ".")
    return out


def _quantity(column: str) -> Quantity:
    return Quantity(column, LEVER_LABELS.get(column, column), column_unit(column))


def add_levers(report: Report, runs: pd.DataFrame, analysis: Analysis,
               colors: Mapping[str, str]) -> None:
    """The levers section: what each strategy moved by the decision rule, the metrics by
    strategy, the adjusted contrasts."""
    decision = analysis.decision
    if decision is not None:
        report.add_list(lever_sentences(decision), section=SECTION,
                        title="Which lever each strategy moved",
                        caption="The decision rule: a lever is tested only for a strategy whose "
                                "corrected distance differs, then the friction use, then the "
                                "wheel-load bands (exploratory), the 5 % of a false claim shared "
                                "along the way (see the glossary).")
        tests = decision.tests
        report.add_table(tests, section=SECTION, title="The tests of the decision rule",
                         columns=["strategy", "family", "response", "estimate", "unit",
                                  "estimate_pct", "p_value", "level", "rejected", "ci_low",
                                  "ci_high", "exploratory"],
                         labels={"ci_low": "Interval at its level from", "ci_high": "to",
                                 "rejected": "Shown", "level": STAT_LABELS["level"]},
                         collapsed=True)
    present = [c for c in LEVER_RESPONSES if c in runs.columns
               and pd.to_numeric(runs[c], errors="coerce").notna().any()]
    if not present:
        report.add_unavailable(section=SECTION, title="Levers of the braking distance",
                               reason="the runs table has none of "
                                      + ", ".join(LEVER_RESPONSES))
        return
    strategies = [s for s in colors if s in set(runs["strategy"].astype(str))]
    compared = _compared_runs(runs, analysis)
    report.add_figure(
        FL.strip_grid_figure(compared, [_quantity(c) for c in present],
                             strategies=strategies, colors=colors),
        section=SECTION, title="The levers by strategy",
        caption="s = φ v² / ā from the brake onset: φ below 0.5 means braking force early, "
                "a higher mean deceleration ā a higher time-average of the braking force. "
                "Wheel-load std per band in the MFDD window, load transfer (below the pitch "
                "mode) removed, RMS of an axle's wheels. Compared runs.")
    for metrics, title, caption in (
            (FRICTION_PER_WHEEL, "Friction per wheel",
             "From the μ-slip curve fitted to each wheel in the ABS phase: how much of the "
             "peak the wheel used in the MFDD window, and how long it ran beyond it."),
            (LOAD_PER_WHEEL, "Wheel-load dynamics per wheel",
             "Std of the series-sensor wheel load per band in the MFDD window, load transfer "
             "removed.")):
        if any(m.replace("{w}", w) in compared.columns for m, _, _ in metrics for w in WHEELS):
            report.add_figure(FL.wheel_metric_figure(compared, metrics, wheels=WHEELS,
                                                     strategies=strategies, colors=colors),
                              section=SECTION, title=title, caption=caption)
    tire = tire_table(compared, strategies)
    if not tire.empty:
        report.add_table(tire, section=SECTION, title="The tire's peak per wheel, with its "
                         "intervals",
                         caption="mu_max: the runs' median and the median of their 95 % "
                                 "intervals; the peak slip pooled over the strategy's runs "
                                 "(their profile likelihoods added) with its 95 % interval, "
                                 "'>= x' where the ABS phase's slips do not bound it from "
                                 "above (a lower bound only).")
    comps = {r: analysis.comparisons[r] for r in LEVER_RESPONSES if r in analysis.comparisons}
    missing = [f"{r}: " + ("not in the runs table (processed by an older version?)"
                           if r not in runs.columns else analysis.errors[r])
               for r in LEVER_RESPONSES if r in analysis.errors]
    if not comps:
        report.add_unavailable(section=SECTION, title="Adjusted contrasts of the levers",
                               reason="; ".join(missing) or "not computed")
        return
    table = pd.concat([c.contrasts for c in comps.values()], ignore_index=True)
    base = next(iter(comps.values())).baseline
    report.add_figure(FL.lever_forest_figure(table, labels=LEVER_LABELS, colors=colors,
                                             baseline=base),
                      section=SECTION, title="Adjusted contrasts of the levers",
                      caption="Covariate-adjusted difference to the baseline with its own 95 % "
                              "interval (not the decision rule's), in % of the baseline's "
                              "adjusted mean; each lever has its own model.")
    report.add_table(table, section=SECTION, title="Contrasts of the levers, each on its own",
                     columns=["strategy", "baseline", "response", "unit", "estimate", "ci_low",
                              "ci_high", "estimate_pct", "ci_low_pct", "ci_high_pct",
                              "n", "n_baseline", "model"], collapsed=True)
    if missing:
        report.add_list(missing, section=SECTION, title="Levers not compared")


def _interval_text(lo: float, hi: float, digits: int) -> str:
    """``[lo, hi]``, ``>= lo`` or ``<= hi`` where an end is open; "" where both are."""
    if np.isfinite(lo) and np.isfinite(hi):
        return f"[{lo:.{digits}f}, {hi:.{digits}f}]"
    if np.isfinite(lo):
        return f">= {lo:.{digits}f}"
    return f"<= {hi:.{digits}f}" if np.isfinite(hi) else ""


def tire_table(runs: pd.DataFrame, strategies: list[str]) -> pd.DataFrame:
    """Per strategy and wheel: μ_max (median of the runs, with the median of their 95 %
    intervals) and the pooled peak slip with its 95 % interval (runs-table columns of
    :mod:`brake_campaign.process.forces.campaign`); empty where the runs carry none."""
    rows = []
    for s in strategies:
        part = runs[runs["strategy"] == s]
        for w in WHEELS:
            if f"mu_max_{w}" not in part.columns or part.empty:
                continue

            def median(col: str, frame: pd.DataFrame = part) -> float:
                x = pd.to_numeric(frame.get(col), errors="coerce")
                return float(np.nanmedian(x)) if x is not None and x.notna().any() else np.nan

            slip = median(f"slip_opt_pooled_{w}")
            rows.append({
                "strategy": s, "wheel": w.upper(),
                "mu_max": median(f"mu_max_{w}"),
                "mu_max 95 %": _interval_text(median(f"mu_max_lo_{w}"),
                                              median(f"mu_max_hi_{w}"), 3),
                "slip_opt pooled": slip,
                "slip_opt 95 %": _interval_text(median(f"slip_opt_pooled_lo_{w}"),
                                                median(f"slip_opt_pooled_hi_{w}"), 3),
                "runs": median(f"slip_opt_pooled_runs_{w}")})
    return pd.DataFrame(rows)


def _compared_runs(runs: pd.DataFrame, analysis: Analysis) -> pd.DataFrame:
    """The runs of the headline comparison (all valid runs where there is none)."""
    main = analysis.main
    if main is not None and "run_id" in runs.columns:
        keep = set(main.design.frame["run_id"].astype(str))
        return runs[runs["run_id"].astype(str).isin(keep)].reset_index(drop=True)
    return runs
