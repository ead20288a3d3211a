"""The :class:`Report`: content added section by section, rendered through Jinja templates.

Modelled on MNE-Python's report: keyword-only ``add_*`` methods collect items (figures,
tables, text, "not available" notices, per-run details) into fixed sections, and
:meth:`Report.render` fills them into ``reports/templates/campaign.html.j2``. Python makes no
HTML: Jinja writes the markup with autoescape on, so every string that came from an input file
is shown as text. The only markup passed through unescaped is plotly's own figure ``<div>``
and the project's static CSS and JavaScript.

The page is self-contained: plotly.js is embedded once, top-level figures are drawn when the
page loads, and per-run figures are drawn from embedded JSON the first time their
``<details>`` is opened (so a 200-run report opens as fast as a 20-run one).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import cache, partial
from os import PathLike
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd
import plotly.graph_objects as go
import plotly.offline
from jinja2.utils import htmlsafe_json_dumps
from markupsafe import Markup

from brake_campaign import __version__
from brake_campaign.core.atomic import atomic_write_text
from brake_campaign.core.resources import resource_dir
from brake_campaign.errors import ReportError, describe
from brake_campaign.report.figures import TEMPLATE
from brake_campaign.report.run_figures import RunFigure, run_layout
from brake_campaign.report.tables import TableData, table_from_frame, table_from_mapping

SECTIONS: dict[str, str] = {
    "overview": "Overview",
    "comparison": "Comparison of strategies",
    "nuisance": "Nuisance parameters",
    "qc": "Quality control",
    "diagnostics": "Model diagnostics",
    "runs": "Per-run detail",
}
PLOTLY_CONFIG = {"displaylogo": False, "responsive": True,
                 "modeBarButtonsToRemove": ["sendDataToCloud"]}
_json = partial(json.dumps, allow_nan=False, separators=(",", ":"))


@dataclass
class Item:
    """One block of a section; ``kind`` selects its macro in the template."""

    kind: str
    title: str
    caption: str = ""
    html: Markup | None = None
    table: TableData | None = None
    text: str = ""
    collapsed: bool = False
    css: str = ""
    rows: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class RunDetail:
    """The collapsed block of one run."""

    run_id: str
    summary: str
    status: str
    facts: TableData
    flags: list[str]
    missing: list[str]
    remarks: str
    spec_json: Markup | None

    @property
    def figure_count(self) -> int:
        return 0 if self.spec_json is None else 1


@dataclass
class Section:
    key: str
    title: str
    items: list[Item] = field(default_factory=list)


@cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(resource_dir("reports") / "templates"),
        autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=True,
        lstrip_blocks=True, keep_trailing_newline=True,
    )


def render_template(name: str, **context: Any) -> str:
    """Render one of ``reports/templates/`` with autoescape on."""
    try:
        return _environment().get_template(name).render(**context)
    except jinja2.TemplateError as err:
        raise ReportError(describe(f"cannot render the report template: {err}",
                                   file=resource_dir("reports") / "templates" / name)) from err


@cache
def static_text(name: str) -> Markup:
    """A file of ``reports/static/`` (the project's own CSS or JavaScript), inlined as is."""
    path = resource_dir("reports") / "static" / name
    try:
        return Markup(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ReportError(describe(f"cannot read the report's static file: {err}",
                                   file=path)) from err


@cache
def plotly_js() -> Markup:
    """plotly.js, embedded once per page so that the report works with no network."""
    return Markup(plotly.offline.get_plotlyjs())


def write_text_atomic(text: str, path: str | PathLike[str]) -> Path:
    """Write ``text`` to ``path`` atomically (:mod:`brake_campaign.core.atomic`)."""
    path = Path(path)
    try:
        return atomic_write_text(path, text)
    except OSError as err:
        raise ReportError(describe(f"cannot write the report: {err}", file=path)) from err


class Report:
    """A campaign report being assembled.

    Parameters
    ----------
    title : str
        Page title (the campaign id and its site, for instance).
    campaign_id : str
    """

    def __init__(self, *, title: str, campaign_id: str) -> None:
        self.title = title
        self.campaign_id = campaign_id
        self.sections = {k: Section(k, t) for k, t in SECTIONS.items()}
        self.runs: list[RunDetail] = []
        self.unavailable: list[str] = []
        self._n_figures = 0

    @property
    def figure_count(self) -> int:
        """Figures drawn when the page loads (the per-run figures not counted)."""
        return self._n_figures

    @property
    def run_figure_count(self) -> int:
        """Figures drawn when a run's details are opened."""
        return sum(r.figure_count for r in self.runs)

    def _section(self, key: str) -> Section:
        if key not in self.sections:
            raise ReportError(f"unknown report section {key!r}; one of {list(self.sections)}")
        return self.sections[key]

    def add_figure(self, fig: go.Figure, *, section: str, title: str,
                   caption: str = "") -> None:
        """A plotly figure, drawn at page load (plotly.js is not repeated per figure)."""
        self._n_figures += 1
        html = fig.to_html(full_html=False, include_plotlyjs=False,
                           div_id=f"fig-{self._n_figures}", config=PLOTLY_CONFIG)
        self._section(section).items.append(Item("figure", title, caption, html=Markup(html)))

    def add_table(self, frame: pd.DataFrame, *, section: str, title: str, caption: str = "",
                  columns: Sequence[str] | None = None, labels: Mapping[str, str] | None = None,
                  collapsed: bool = False, max_rows: int | None = None) -> None:
        """A DataFrame as a table (cells formatted, escaped by the template)."""
        table = table_from_frame(frame, columns=columns, labels=labels, max_rows=max_rows)
        self._section(section).items.append(Item("table", title, caption, table=table,
                                                 collapsed=collapsed))

    def add_facts(self, facts: Mapping[str, object], *, section: str, title: str,
                  caption: str = "") -> None:
        """Name-value pairs (campaign metadata, counts)."""
        self._section(section).items.append(Item("facts", title, caption,
                                                 table=table_from_mapping(facts)))

    def add_text(self, text: str, *, section: str, title: str = "", caption: str = "",
                 preformatted: bool = False, css: str = "") -> None:
        """Plain text (escaped); ``preformatted`` keeps its lines, as for a summary."""
        kind = "pre" if preformatted else "text"
        self._section(section).items.append(Item(kind, title, caption, text=text, css=css))

    def add_list(self, lines: Sequence[str], *, section: str, title: str,
                 caption: str = "", css: str = "") -> None:
        """A bulleted list of plain-text lines (notes, QC flags)."""
        rows = [{"text": str(line)} for line in lines]
        self._section(section).items.append(Item("list", title, caption, rows=rows, css=css))

    def add_unavailable(self, *, section: str, title: str, reason: str) -> None:
        """A visible "not available" notice instead of content that could not be made."""
        self.unavailable.append(f"{title}: {reason}")
        self._section(section).items.append(Item("unavailable", title, text=reason))

    def add_headline(self, rows: Sequence[Mapping[str, Any]], *, title: str,
                     caption: str = "") -> None:
        """The headline: one row per strategy against the baseline (see ``campaign.html.j2``)."""
        self._section("overview").items.append(Item("headline", title, caption,
                                                    rows=[dict(r) for r in rows]))

    def add_run(self, *, run_id: str, summary: str, status: str, facts: Mapping[str, object],
                figure: RunFigure | None, flags: Sequence[str] = (),
                missing: Sequence[str] = (), remarks: str = "") -> None:
        """A run's collapsed details block; its figure is drawn on first opening."""
        spec = None
        if figure is not None:
            try:
                spec = Markup(htmlsafe_json_dumps(figure.spec, dumps=_json))
            except ValueError as err:
                raise ReportError(describe(f"run figure cannot be serialised: {err}",
                                           run_id=run_id)) from err
        self.runs.append(RunDetail(run_id=run_id, summary=summary, status=status,
                                   facts=table_from_mapping(facts), flags=list(flags),
                                   missing=list(missing), remarks=remarks, spec_json=spec))

    def render(self) -> str:
        """The complete HTML page."""
        return render_template(
            "campaign.html.j2", report=self, sections=list(self.sections.values()),
            plotly_js=plotly_js(), css=static_text("report.css"), js=static_text("report.js"),
            template_json=Markup(htmlsafe_json_dumps(TEMPLATE.to_plotly_json(), dumps=_json)),
            run_layout_json=Markup(htmlsafe_json_dumps(run_layout(), dumps=_json)),
            generated=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"), version=__version__,
        )

    def save(self, path: str | PathLike[str]) -> Path:
        """Render and write atomically; returns the path."""
        return write_text_atomic(self.render(), path)
