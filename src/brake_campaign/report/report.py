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

Two ways of embedding (``compress``):

- compressed (the default): plotly.js, the figures and the per-run series travel deflated and
  base85-encoded in data blocks at the end of the page (:mod:`brake_campaign.report.payload`);
  ``report.js`` inflates plotly.js with the browser's ``DecompressionStream``, runs it and
  then draws the figures. plotly.js is the cartesian partial bundle where that draws every
  trace of the page (1.5 MB instead of 4.8 MB). A 30-run report is a fifth of the plain one.
- plain: plotly.js as a script in the head, each figure as plotly's own ``<div>`` and script,
  each run's spec as JSON text. Larger, but it opens in browsers without
  ``DecompressionStream`` and is the reference the benchmark measures against.

Tables and text are HTML in both, readable with JavaScript off.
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
from urllib.parse import quote

import jinja2
import pandas as pd
import plotly.io
import plotly.offline
from jinja2.utils import htmlsafe_json_dumps
from markupsafe import Markup

from brake_campaign import __version__
from brake_campaign.core.atomic import atomic_write_text
from brake_campaign.core.resources import resource_dir
from brake_campaign.errors import ReportError, WarehouseWriteError, describe
from brake_campaign.report.codec import DEFAULT_ENCODING, ENCODINGS
from brake_campaign.report.downsample import Packed16
from brake_campaign.report.figures import TEMPLATE, printable
from brake_campaign.report.payload import PageData, Payload, figure_json
from brake_campaign.report.run_figures import RunFigure, run_layout
from brake_campaign.report.tables import TableData, table_from_frame, table_from_mapping

SECTIONS: dict[str, str] = {
    "overview": "The answer",
    "results": "Results per run",
    "comparison": "Comparison of strategies",
    "sequential": "Sequential plan: the decision so far",
    "levers": "Why: the levers of the distance",
    "nuisance": "Nuisance parameters",
    "qc": "Quality control",
    "diagnostics": "Model diagnostics",
    "runs": "Per-run detail",
    "glossary": "Glossary",
}
#: sections shown only where something was added to them
OPTIONAL_SECTIONS: frozenset[str] = frozenset({"sequential"})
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
    link: str = ""  # a data: URL the block offers for download
    filename: str = ""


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
    spec_json: Markup | None = None  # plain page: the spec as JSON text
    spec_index: int | None = None  # compressed page: its place in the data payload

    @property
    def figure_count(self) -> int:
        """1 when the item is a figure, else 0."""
        return 0 if self.spec_json is None and self.spec_index is None else 1


@dataclass
class Section:
    """One section of the report: its key, title and items."""

    key: str
    title: str
    items: list[Item] = field(default_factory=list)


@cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(resource_dir("reports") / "templates"),
        autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=True,
        lstrip_blocks=True, keep_trailing_newline=True,
        finalize=printable,  # every {{ value }}: a NUL in a driver's name is no raw byte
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


def _packed_json(obj: object) -> object:
    """JSON form of what :func:`json.dumps` cannot write itself (a packed series)."""
    if isinstance(obj, Packed16):
        return obj.to_json()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def _figure_div(fig: Mapping[str, Any], div_id: str) -> str:
    """The empty ``<div>`` the figure is drawn into, sized as plotly's own ``to_html`` does."""
    layout = fig.get("layout", {})
    height = layout.get("height", layout.get("template", {}).get("layout", {}).get("height"))
    size = "100%" if height is None else f"{float(height):g}px"
    return (f'<div id="{div_id}" class="plotly-graph-div" style="height:{size}; width:100%;">'
            "</div>")


def write_text_atomic(text: str, path: str | PathLike[str]) -> Path:
    """Write ``text`` to ``path`` atomically (:mod:`brake_campaign.core.atomic`)."""
    path = Path(path)
    try:
        return atomic_write_text(path, text)
    except WarehouseWriteError as err:  # the system refused the write: the file and its reason
        raise ReportError(f"cannot write the report: {err}") from err


class Report:
    """A campaign report being assembled.

    Parameters
    ----------
    title : str
        Page title (the campaign id and its site, for instance).
    campaign_id : str
    compress : bool
        Carry plotly.js and the figures' data deflated (the default), or as plain text.
    encoding : str
        How the compressed blocks are written as text: ``"base85"`` (the default) or
        ``"base64"`` (see :mod:`brake_campaign.report.payload`).
    plotly_bundle : str
        ``"auto"`` (the default): the cartesian partial bundle of plotly.js where it draws
        every trace of the page, else the full one; ``"full"``: always the full one.
    """

    def __init__(self, *, title: str, campaign_id: str, compress: bool = True,
                 encoding: str = DEFAULT_ENCODING, plotly_bundle: str = "auto") -> None:
        if encoding not in ENCODINGS:
            raise ReportError(f"unknown payload encoding {encoding!r}; one of {list(ENCODINGS)}")
        if plotly_bundle not in ("auto", "full"):
            raise ReportError(f"unknown plotly_bundle {plotly_bundle!r}; 'auto' or 'full'")
        self.plotly_bundle = plotly_bundle
        self.title = title
        self.campaign_id = campaign_id
        self.compress = compress
        self.encoding = encoding
        self.sections = {k: Section(k, t) for k, t in SECTIONS.items()}
        self.runs: list[RunDetail] = []
        self.unavailable: list[str] = []
        self._n_figures = 0
        self._page = PageData()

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

    def add_figure(self, fig: Any, *, section: str, title: str,
                   caption: str = "") -> None:
        """A figure, drawn at page load (plotly.js is not repeated per figure).

        ``fig`` is plotly's JSON schema as plain dicts
        (:data:`brake_campaign.report.figures.Figure`) or a plotly ``Figure``.
        """
        self._n_figures += 1
        div_id = f"fig-{self._n_figures}"
        if self.compress:
            fig = figure_json(fig)
            html = _figure_div(fig, div_id)
            self._page.add_figure(div_id, fig, PLOTLY_CONFIG)
        else:
            html = plotly.io.to_html(fig, full_html=False, include_plotlyjs=False,
                                     div_id=div_id, config=PLOTLY_CONFIG)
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
                 preformatted: bool = False, css: str = "", collapsed: bool = False) -> None:
        """Plain text (escaped); ``preformatted`` keeps its lines (wrapped at the page's
        width), as for a summary; ``collapsed`` shows it only when its title is clicked."""
        kind = "pre" if preformatted else "text"
        self._section(section).items.append(Item(kind, title, caption, text=text, css=css,
                                                 collapsed=collapsed))

    def add_list(self, lines: Sequence[str], *, section: str, title: str,
                 caption: str = "", css: str = "") -> None:
        """A bulleted list of plain-text lines (notes, QC flags)."""
        rows = [{"text": str(line)} for line in lines]
        self._section(section).items.append(Item("list", title, caption, rows=rows, css=css))

    def add_unavailable(self, *, section: str, title: str, reason: str) -> None:
        """A visible "not available" notice instead of content that could not be made."""
        self.unavailable.append(f"{title}: {reason}")
        self._section(section).items.append(Item("unavailable", title, text=reason))

    def add_verdicts(self, rows: Sequence[Mapping[str, Any]], *, title: str,
                     caption: str = "") -> None:
        """The verdicts: one sentence per strategy (``strategy, sentence, judgement``)."""
        self._section("overview").items.append(Item("verdicts", title, caption,
                                                    rows=[dict(r) for r in rows]))

    def add_summary(self, table: TableData, *, title: str, caption: str = "",
                    section: str = "overview") -> None:
        """A small table made by the caller (the per-strategy summary of the first screen)."""
        self._section(section).items.append(Item("table", title, caption, table=table,
                                                 css="summary"))

    def add_results(self, table: TableData, *, csv_text: str, filename: str, title: str,
                    caption: str = "") -> None:
        """The sortable per-run results table with a "Download CSV" link holding ``csv_text``
        (carried in the page as a ``data:`` URL: the page stays one file)."""
        link = "data:text/csv;charset=utf-8," + quote(csv_text, safe="")
        self._section("results").items.append(Item("results", title, caption, table=table,
                                                   link=link, filename=filename))

    def add_glossary(self, terms: Mapping[str, str], *, title: str = "") -> None:
        """Terms and what they mean, as a definition list."""
        self._section("glossary").items.append(Item(
            "glossary", title, rows=[{"term": k, "text": v} for k, v in terms.items()]))

    def add_run(self, *, run_id: str, summary: str, status: str, facts: Mapping[str, object],
                figure: RunFigure | None, flags: Sequence[str] = (),
                missing: Sequence[str] = (), remarks: str = "") -> None:
        """A run's collapsed details block; its figure is drawn on first opening."""
        spec_json, spec_index = None, None
        if figure is not None:
            try:
                if self.compress:
                    spec_index = self._page.add_run(figure.spec)
                else:
                    spec_json = Markup(htmlsafe_json_dumps(
                        figure.spec, dumps=partial(_json, default=_packed_json)))
            except ValueError as err:
                raise ReportError(describe(f"run figure cannot be serialised: {err}",
                                           run_id=run_id)) from err
        self.runs.append(RunDetail(run_id=run_id, summary=summary, status=status,
                                   facts=table_from_mapping(facts), flags=list(flags),
                                   missing=list(missing), remarks=remarks,
                                   spec_json=spec_json, spec_index=spec_index))

    def payload(self) -> Payload | None:
        """The compressed page's data blocks (None for a plain page)."""
        if not self.compress:
            return None
        return self._page.payload(self.encoding, full_plotly=self.plotly_bundle == "full")

    def render(self) -> str:
        """The complete HTML page."""
        payload = self.payload()
        return render_template(
            "campaign.html.j2", report=self,
            sections=[s for s in self.sections.values()
                      if s.items or s.key not in OPTIONAL_SECTIONS],
            payload=payload, plotly_js=None if payload else plotly_js(),
            css=static_text("report.css"), js=static_text("report.js"),
            template_json=Markup(htmlsafe_json_dumps(TEMPLATE,
                                                     dumps=partial(_json, sort_keys=True))),
            run_layout_json=Markup(htmlsafe_json_dumps(run_layout(), dumps=_json)),
            generated=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"), version=__version__,
        )

    def save(self, path: str | PathLike[str]) -> Path:
        """Render and write atomically; returns the path."""
        return write_text_atomic(self.render(), path)
