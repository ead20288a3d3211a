"""Build a campaign's report from the warehouse, and the nightly index of reports.

:func:`build_campaign_report` reads the campaign's runs, events and ingest log, runs the statistics
(:mod:`brake_campaign.report.analysis`), fills a :class:`~brake_campaign.report.report.Report`
section by section and writes one self-contained HTML file. Per-run signals are read channel by
channel as each run's figure is made, so memory stays that of one run. :func:`build_index` writes
the page that lists every report of the night with its headline.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from os import PathLike
from pathlib import Path
from typing import Any

import pandas as pd

from brake_campaign import __version__
from brake_campaign.errors import WarehouseError
from brake_campaign.process.campaign_qc import findings_frame
from brake_campaign.report.analysis import analyse, config_value
from brake_campaign.report.answer import add_answer
from brake_campaign.report.codec import DEFAULT_ENCODING
from brake_campaign.report.downsample import RUN_TRACE_POINTS
from brake_campaign.report.labels import GLOSSARY
from brake_campaign.report.levers import add_levers
from brake_campaign.report.report import Report, render_template, static_text, write_text_atomic
from brake_campaign.report.results import results_frame, results_table, table_csv
from brake_campaign.report.run_figures import (
    DERIVED_PATTERNS,
    WHEELS,
    RunFigure,
    find_derived,
    run_figure_spec,
)
from brake_campaign.report.sections import (
    add_comparison,
    add_instrument_constants,
    add_nuisance,
    colors_for,
    headline_rows,
)
from brake_campaign.report.sections import run_counts as count_runs
from brake_campaign.report.sections_qc import add_diagnostics, add_qc, add_run_detail
from brake_campaign.report.sequential import add_sequential
from brake_campaign.report.speed_distance import (
    SpeedCurve,
    compared_ids,
    speed_curve,
    speed_distance_figure,
)
from brake_campaign.report.status import driving_order
from brake_campaign.stats import DEFAULT_RESPONSES
from brake_campaign.stats.compare import Comparison
from brake_campaign.warehouse.layout import check_id
from brake_campaign.warehouse.reader import Warehouse, open_warehouse

logger = logging.getLogger(__name__)

# canonical channels a run's figure draws from the signals table
RUN_SIGNALS: tuple[str, ...] = ("speed_correvit_mps", "fz_rim_fl_n",
                                *(f"i_damper_{w}_a" for w in WHEELS))


@dataclass(frozen=True)
class ReportInfo:
    """What the nightly index needs to know of one written report.

    Attributes
    ----------
    campaign_id : str
    path : Path
        The report file.
    title : str
    counts : dict
        ``counted, valid, discarded, aborted, failed, qc_fail, compared`` runs.
    headline : tuple of dict
        One row per response and strategy (strategy, baseline, response, estimate,
        interval, estimate_pct, interval_pct, p_adjusted, significant, reading, value,
        value_pct).
    model_name : str
        The headline comparison's model ("" where none was fitted).
    figure_count, run_figure_count : int
        Figures drawn at page load, and drawn on opening a run.
    size_bytes : int
    unavailable : tuple of str
        Parts of the report shown as "not available", with the reason.
    generated_utc : str
    """

    campaign_id: str
    path: Path
    title: str
    counts: dict[str, int]
    headline: tuple[dict[str, Any], ...]
    model_name: str
    figure_count: int
    run_figure_count: int
    size_bytes: int
    unavailable: tuple[str, ...] = field(default_factory=tuple)
    generated_utc: str = ""


def fitted_curves(row: Mapping[str, Any]) -> dict[str, tuple[float, float, float]]:
    """The run's μ-slip curves per wheel: Burckhardt (c1, c2, c3) from its runs-table row."""
    def number(value: Any) -> float:
        try:
            return float(value)
        except (TypeError, ValueError):
            return math.nan

    out = {}
    for w in WHEELS:
        c = [number(row.get(f"mu_slip_c{i}_{w}")) for i in (1, 2, 3)]
        if all(math.isfinite(x) for x in c):
            out[w] = (c[0], c[1], c[2])
    return out


def _trigger_s(row: Mapping[str, Any], run_events: pd.DataFrame | None) -> float:
    """The run's trigger time [s]: the braking reflector's edge (runs table, else events)."""
    try:
        t = float(row.get("reflector_edge_2_s"))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        t = math.nan
    if math.isfinite(t) or run_events is None or "event" not in run_events.columns:
        return t
    hit = run_events[run_events["event"].astype(str) == "reflector_2_edge"]
    return float(hit["time_s"].iloc[0]) if len(hit) and "time_s" in hit else math.nan


def _read_run(wh: Warehouse, campaign_id: str, row: Mapping[str, Any], events: pd.DataFrame,
              n_points: int) -> tuple[RunFigure | None, list[str], SpeedCurve | None]:
    """The run's figure from its signals and derived channels; what is missing and why; its
    speed over the distance from the trigger."""
    run_id = str(row.get("run_id", ""))
    missing: list[str] = []
    frames: dict[str, pd.DataFrame | None] = {"signals": None, "derived": None}
    for table in frames:
        try:
            columns = list(wh.units(run_id, campaign_id=campaign_id, table=table))
        except WarehouseError as err:
            missing.append(f"{table} not available: {err}")
            continue
        if table == "signals":
            wanted = [c for c in RUN_SIGNALS if c in columns]
        else:
            wanted = sorted({c for key in DERIVED_PATTERNS
                             for w in (WHEELS if "{w}" in DERIVED_PATTERNS[key] else (None,))
                             if (c := find_derived(columns, key, w)) is not None})
        reader = wh.signals if table == "signals" else wh.derived
        try:
            frames[table] = reader(run_id, wanted, campaign_id=campaign_id)
        except WarehouseError as err:  # a footer that reads and pages that do not
            missing.append(f"{table} not available: {err}")
    run_events = events[events["run_id"].astype(str) == run_id] if "run_id" in events else None
    figure = run_figure_spec(frames["signals"], frames["derived"], run_events,
                             n_points=n_points, curves=fitted_curves(row))
    curve = None
    derived = frames["derived"]
    speed = find_derived(list(derived.columns), "speed_calibrated") if derived is not None \
        else None
    if derived is not None and speed is not None and len(derived):
        curve = speed_curve(run_id, str(row.get("strategy", "")),
                            derived.index.to_numpy(dtype=float),
                            derived[speed].to_numpy(dtype=float), _trigger_s(row, run_events))
    return figure, missing, curve


def build_campaign_report(
    warehouse_root: str | PathLike[str],
    campaign_id: str,
    out_path: str | PathLike[str],
    *,
    comparison: Comparison | Mapping[str, Comparison] | None = None,
    failures: Sequence[Mapping[str, Any]] | pd.DataFrame | None = None,
    config: Any = None,
    responses: Sequence[str] = DEFAULT_RESPONSES,
    primary: str | None = None,
    better: Mapping[str, str] | None = None,
    findings: pd.DataFrame | None = None,
    run_points: int = RUN_TRACE_POINTS,
    n_resamples: int = 999,
    compress: bool = True,
    encoding: str = DEFAULT_ENCODING,
    plotly_bundle: str = "auto",
    progress: Callable[[str], None] | None = None,
) -> ReportInfo:
    """Write the self-contained HTML report of one campaign.

    A part file of the campaign's events or ingest log that cannot be read is left out and
    named in the report; so is a run's unreadable signals or derived file.

    Parameters
    ----------
    warehouse_root : path
        The Parquet warehouse.
    campaign_id : str
    out_path : path
        The HTML file to write (atomically).
    comparison : Comparison or mapping, optional
        Comparisons already made, by response; the others are made here.
    failures : sequence of mappings or DataFrame, optional
        Failures the nightly batch met outside the warehouse (``run_id, step, status, file,
        error, time_utc``), listed in the QC section.
    config : CampaignConfig or mapping, optional
        The campaign.toml: metadata, baseline strategy, held-constant windows.
    responses : sequence of str
        Compared responses.
    primary : str, optional
        The primary response, whose verdict heads the report (the pipeline's ``[stats]
        primary``; default: the corrected braking distance where compared).
    better : mapping, optional
        Directions of good declared in the pipeline (``[stats] better``).
    findings : DataFrame, optional
        Campaign-level QC findings (``code, severity, finding``) beside those of the
        warehouse's ``campaign_qc`` table, shown on the first screen.
    run_points : int
        Points per trace of the per-run figures (MinMaxLTTB).
    n_resamples : int
        Bootstrap resamples and permutations of the robustness table.
    compress : bool
        Carry plotly.js and the figures' data deflated, inflated by the browser (the default:
        about a third of the size); False writes them as plain text, for browsers without
        ``DecompressionStream`` (see :mod:`brake_campaign.report.report`).
    encoding : str
        How the compressed blocks are written as text: ``"base85"`` (the default, 6 % smaller)
        or ``"base64"`` (:mod:`brake_campaign.report.payload`).
    plotly_bundle : str
        ``"auto"``: plotly.js's cartesian partial bundle where it draws every figure of the
        page (a third of the full one's size and start-up), else the full one; ``"full"``:
        always the full one.
    progress : callable, optional
        Called with a short message as each part is done.

    Returns
    -------
    ReportInfo

    Raises
    ------
    WarehouseError
        The warehouse has no such campaign, or the id is not one (check_id).
    """
    def say(message: str) -> None:
        logger.info("report %s: %s", campaign_id, message)
        if progress is not None:
            progress(message)

    check_id(campaign_id, "campaign id")  # it names folders: a 300-character id is no path
    wh = open_warehouse(warehouse_root)
    runs = wh.campaign_runs(campaign_id)
    # the campaign's own parts only; one that cannot be read is named in the report, not
    # fatal (another campaign's broken part never concerns this report)
    events, bad_events = wh.read_parts("events", campaign_id)
    log, bad_log = wh.read_parts("ingest_log", campaign_id)
    recorded, bad_findings = wh.read_parts("campaign_qc", campaign_id)
    findings = pd.concat([f for f in (recorded, findings) if f is not None and len(f)],
                         ignore_index=True) if len(recorded) or findings is not None else None
    say(f"{len(runs)} runs read")
    analysis = analyse(runs, config=config, comparison=comparison, responses=responses,
                       primary=primary, better=better, n_resamples=n_resamples)
    if analysis.findings and not len(recorded):
        # the pooling's findings travel in the runs table too: where the warehouse holds no
        # readable campaign_qc part (written before the table, or the part is broken), those
        findings = pd.concat([f for f in (findings, findings_frame(analysis.findings))
                              if f is not None and len(f)], ignore_index=True)
    say("statistics done")
    site = config_value(config, "site")
    report = Report(title=f"Braking campaign {campaign_id}" + (f" · {site}" if site else ""),
                    campaign_id=campaign_id, compress=compress, encoding=encoding,
                    plotly_bundle=plotly_bundle)
    colors = colors_for(runs, analysis)
    counts = count_runs(runs, analysis)
    add_answer(report, runs, analysis, config, counts, list(colors), findings=findings)
    table = results_table(results_frame(runs))
    report.add_results(table, csv_text=table_csv(table), filename=f"{campaign_id}_runs.csv",
                       title="Every run",
                       caption="In driving order; click a header to sort. Runs not compared "
                               "say why; the CSV holds exactly these numbers.")
    add_comparison(report, runs, analysis, colors)
    add_sequential(report, runs, config)
    add_levers(report, runs, analysis, colors)
    add_nuisance(report, runs, analysis, colors)
    add_qc(report, runs, analysis, colors, ingest_log=log, failures=failures)
    add_instrument_constants(report, analysis)
    for title, unreadable in (("Events", bad_events), ("Ingest log", bad_log),
                              ("Campaign-level QC findings", bad_findings)):
        for reason in unreadable:
            logger.warning("report %s: %s", campaign_id, reason)
            report.add_unavailable(section="qc", title=f"{title} (a part file)",
                                   reason=f"{reason}; left out of this report")
    add_diagnostics(report, analysis, colors)
    curves = []
    for _, row in driving_order(runs).iterrows():
        figure, missing, curve = _read_run(wh, campaign_id, row, events, run_points)
        add_run_detail(report, row, figure, missing=missing)
        if curve is not None:
            curves.append(curve)
    main = analysis.main
    if curves:
        report.add_figure(speed_distance_figure(curves, colors=colors, compared=compared_ids(
            main.design.frame if main is not None else None)), section="results",
            title="Speed over the distance from the trigger",
            caption="Thin lines: every run (dotted: not compared); thick: each strategy's mean "
                    "speed at each distance over its compared runs. Where a curve ends is the "
                    "run's braking distance (not corrected to the nominal speed).")
    else:
        report.add_unavailable(section="results", title="Speed over the distance from the "
                               "trigger", reason="no run has a calibrated speed and a trigger")
    report.add_glossary(GLOSSARY)
    say("per-run figures done")
    path = report.save(out_path)
    return ReportInfo(
        campaign_id=campaign_id, path=path, title=report.title, counts=counts,
        headline=tuple(headline_rows(analysis)), model_name=main.model_name if main else "",
        figure_count=report.figure_count, run_figure_count=report.run_figure_count,
        size_bytes=path.stat().st_size, unavailable=tuple(report.unavailable),
        generated_utc=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
    )


def build_index(warehouse_root: str | PathLike[str], out_path: str | PathLike[str],
                reports: Sequence[ReportInfo]) -> Path:
    """Write the nightly index: every campaign report with its headline and run counts.

    Campaigns of the warehouse without a report in ``reports`` are listed as such, so a
    campaign whose report failed does not vanish from the page. Links are relative to the
    index's folder where the report lies below it.

    Parameters
    ----------
    warehouse_root : path-like
        The warehouse (every campaign of its runs table is listed).
    out_path : path-like
        The index file to write (atomically).
    reports : sequence of ReportInfo
        The reports written this night (:func:`build_campaign_report`).

    Returns
    -------
    Path
        The index written.
    """
    out = Path(out_path)
    base = out.parent.resolve()
    entries = []
    for info in reports:
        target = Path(info.path).resolve()
        try:
            href = os.path.relpath(target, base)
        except ValueError:  # another drive (Windows)
            href = target.as_uri()
        entries.append({"info": info, "href": href.replace(os.sep, "/")})
    reported = {i.campaign_id for i in reports}
    try:
        missing = [c for c in open_warehouse(warehouse_root).campaigns if c not in reported]
    except WarehouseError:
        missing = []
    html = render_template("index.html.j2", entries=entries, missing=missing,
                           css=static_text("report.css"),
                           generated=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
                           version=__version__, title="Nightly braking-campaign reports")
    return write_text_atomic(html, out)
