"""The rich displays of the public objects in a notebook (``_repr_html_``).

:class:`~brake_campaign.warehouse.Warehouse`, :class:`~brake_campaign.stats.Comparison` and
:class:`~brake_campaign.core.recording.Recording` show themselves in Jupyter as a title, a few
facts and tables. One small Jinja template writes the markup, autoescaped, so that a remark
from a run sheet or a channel name from a file is shown as text and never read as HTML; the
tables are pandas' own ``DataFrame.to_html`` (escaped too), at most :data:`MAX_ROWS` rows.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache
from typing import TYPE_CHECKING

import pandas as pd
from markupsafe import Markup

if TYPE_CHECKING:
    import jinja2

#: rows of a table a display shows before it says how many more there are
MAX_ROWS = 30

_TEMPLATE = """\
<div class="brake-campaign-repr">
<strong>{{ title }}</strong>
{% if facts %}<table>{% for key, value in facts.items() %}
<tr><th style="text-align:left">{{ key }}</th><td style="text-align:left">{{ value }}</td></tr>
{% endfor %}</table>{% endif %}
{% for caption, table in tables %}<details open><summary>{{ caption }}</summary>{{ table }}
</details>{% endfor %}
{% for note in notes %}<p>{{ note }}</p>{% endfor %}
</div>"""


@cache
def _template() -> jinja2.Template:
    # only a notebook renders a display: the warehouse reader, which every process of a
    # night imports, does not load Jinja for it
    # start-up: +18 ms CPU if at the top (after pandas, median of 3 fresh processes)
    import jinja2

    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    return env.from_string(_TEMPLATE)


def table_html(frame: pd.DataFrame, *, max_rows: int = MAX_ROWS, index: bool = False) -> Markup:
    """``frame`` as an escaped HTML table, its first ``max_rows`` rows and a line saying how
    many more there are."""
    shown = frame.head(max_rows)
    html = shown.to_html(index=index, escape=True, border=0, na_rep="",
                         float_format=lambda x: f"{x:.6g}")
    if len(frame) > max_rows:
        html += f"<p>... and {len(frame) - max_rows} more rows</p>"
    return Markup(html)  # noqa: S704 (pandas escaped every cell)


def html_block(title: str, facts: Mapping[str, object] | None = None,
               tables: Sequence[tuple[str, pd.DataFrame]] = (),
               notes: Sequence[str] = ()) -> str:
    """A display: ``title``, a table of ``facts`` (name -> value), ``tables`` (caption,
    frame) and ``notes``; every text escaped.

    Parameters
    ----------
    title : str
        What the object is.
    facts : mapping of str to object, optional
        Short facts, shown as a two-column table.
    tables : sequence of (str, pandas.DataFrame)
        Tables with their captions, each folded open under its caption.
    notes : sequence of str
        Sentences shown after the tables (warnings, hints).

    Returns
    -------
    str
        HTML for Jupyter.
    """
    rendered = [(caption, table_html(frame)) for caption, frame in tables]
    return _template().render(title=title, facts=dict(facts or {}), tables=rendered,
                              notes=list(notes))


def size_text(n_bytes: int) -> str:
    """A size in bytes as a person reads it (``"1.4 MB"``)."""
    value = float(n_bytes)
    for unit in ("B", "kB", "MB", "GB"):
        if value < 1000 or unit == "GB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000
    return f"{value:.1f} TB"  # pragma: no cover
