"""One page per ``brake-campaign`` command, written at build time from the parser itself.

For every entry of :data:`brake_campaign.cli.COMMANDS` the extension writes ``cli/<name>.rst``
with the command's usage, description and options (sphinx-argparse walks the parser that
:func:`brake_campaign.cli.build_parser` builds) and its exit statuses
(:func:`brake_campaign.cli.exit_statuses`), and ``cli/index.rst`` listing them: a command, an
option or an exit status added in the code appears here without anyone editing the docs.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from brake_campaign.cli import COMMANDS, exit_statuses

INTRO = """\
The ``brake-campaign`` command
==============================

Installed with the package (``pip install brake_campaign``); ``python -m brake_campaign`` is the
same command. Every command prints what it did and exits with a status a nightly job can
test: 0 when everything went through, 1 when some runs failed and the others are done, 2 when
nothing could be done (the message names the file and the problem). A bad run never stops the
others, and raw files are only ever read.

.. list-table::
   :header-rows: 1
   :widths: 20 80

   * - command
     - what it does
"""


def _page(name: str) -> str:
    module = importlib.import_module(f"brake_campaign.cli.{name.replace('-', '_')}")
    title = f"brake-campaign {name}"
    lines = [f".. _cli-{name}:", "", title, "=" * len(title), "",
             ".. argparse::", "   :ref: brake_campaign.cli.build_parser",
             "   :prog: brake-campaign", f"   :path: {name}", "   :noepilog:", "",
             "Exit status", "-----------", "",
             ".. list-table::", "   :header-rows: 1", "   :widths: 12 88", "",
             "   * - status", "     - meaning"]
    for status, meaning in exit_statuses(module).items():
        lines += [f"   * - {status}", f"     - {meaning}"]
    return "\n".join(lines) + "\n"


def _index() -> str:
    rows = [f"   * - :ref:`{name} <cli-{name}>`\n     - {text}" for name, text in COMMANDS.items()]
    toctree = [".. toctree::", "   :hidden:", "", *(f"   {name}" for name in COMMANDS)]
    return INTRO + "\n".join(rows) + "\n\n" + "\n".join(toctree) + "\n"


def _write_if_changed(path: Path, text: str) -> None:
    # rewriting an unchanged page would make Sphinx read it again on every build
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def write_pages(app) -> None:  # noqa: ANN001 (Sphinx application)
    out = Path(app.srcdir) / "cli"
    out.mkdir(exist_ok=True)
    wanted = {f"{name}.rst" for name in COMMANDS} | {"index.rst"}
    for stale in out.glob("*.rst"):
        if stale.name not in wanted:
            stale.unlink()
    _write_if_changed(out / "index.rst", _index())
    for name in COMMANDS:
        _write_if_changed(out / f"{name}.rst", _page(name))


def setup(app):  # noqa: ANN001, ANN201 (Sphinx's extension protocol)
    app.connect("builder-inited", write_pages)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
