"""Instrument readers: one module per file format, each returning a :class:`Recording`.

Every reader is called as ``reader(path, channel_map, *, instrument=..., required=...,
run_id=...)`` and raises :mod:`brake_campaign.errors` exceptions naming the file and the run.
Callers pick the reader by format name from :data:`READERS`; nothing tries parsers in turn.
Entries name their function as ``"module:function"`` and import it on first call, so that a
format is one line here and reading one format does not load the libraries of the others.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from brake_campaign.core.recording import Recording


class LazyReader:
    """A reader named by ``"module:function"``, imported when first called."""

    def __init__(self, target: str) -> None:
        self.target = target

    def resolve(self) -> Callable[..., Recording]:
        """The reader function itself."""
        module, name = self.target.split(":")
        return getattr(importlib.import_module(module), name)

    def __call__(self, *args: Any, **kwargs: Any) -> Recording:
        return self.resolve()(*args, **kwargs)

    def __repr__(self) -> str:
        return f"LazyReader({self.target!r})"


# format name -> reader; one line per format
READERS: dict[str, LazyReader] = {
    "mdf4": LazyReader("brake_campaign.ingest.mdf.reader:read_mdf4"),
    "rim_csv": LazyReader("brake_campaign.ingest.rim_csv.reader:read_rim_csv"),
}
