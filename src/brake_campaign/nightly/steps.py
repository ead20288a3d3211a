"""The campaign steps after the runs: statistics, the report, the index page.

Each is found at run time. A step that this installation does not have yet is skipped with a
note saying what is missing; it is never replaced by a stand-in. When it appears, its code
version changes the campaign's step keys and it runs on the next night.

* stats: :func:`brake_campaign.stats.compare_strategies` for every response of the
  pipeline; the contrasts go to ``comparisons/campaign_id=<id>/part-0.parquet`` (one row
  per strategy and response). A response that cannot be compared (a single strategy, too
  few runs, a missing column) is a note of the step, not a failure.
* report: :func:`brake_campaign.report.build_campaign_report` writes
  ``<reports>/<campaign_id>.html`` (given the comparisons the stats step made tonight, the
  campaign config and the responses); what it returns (a ``ReportInfo``) is kept in the
  step state as JSON, for the index.
* index: :func:`brake_campaign.report.build_index` writes ``<reports>/index.html`` from the
  kept ``ReportInfo`` of every campaign in the warehouse that has a report.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa

from brake_campaign.nightly.cache import ENTRY_POINTS
from brake_campaign.nightly.tables import table_path
from brake_campaign.warehouse import atomic_write_parquet, parquet_options

COMPARISONS_TABLE = "comparisons"


@dataclass
class StepResult:
    status: str  # done, skipped, failed
    note: str = ""
    output: str = ""
    detail: str = ""
    comparisons: dict[str, Any] = field(default_factory=dict)


def entry_point(step: str) -> Callable[..., Any] | None:
    """The function that does ``step``, or None if this installation lacks it."""
    module_name, attr = ENTRY_POINTS[step]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name is not None and module_name.startswith(err.name):
            return None
        raise
    return getattr(module, attr, None)


def missing_note(step: str) -> str:
    module_name, attr = ENTRY_POINTS[step]
    return f"{step} step skipped: {module_name}.{attr} is not part of this installation"


def run_stats(root: Path, campaign_id: str, runs: Any, options: Mapping[str, Any],
              baseline: str) -> StepResult:
    """Compare the strategies on every response; write the contrasts (see module docs)."""
    compare = entry_point("stats")
    if compare is None:
        return StepResult("skipped", missing_note("stats"))
    import pandas as pd

    from brake_campaign.stats import StatisticsError

    frames, notes, done = [], [], {}
    for response in options["responses"]:
        try:
            comparison = compare(runs, response, baseline=baseline,
                                 covariates=options["covariates"])
        except StatisticsError as err:
            notes.append(f"{response}: not compared: {err}")
            continue
        frames.append(comparison.contrasts)
        done[response] = comparison
        notes += [f"{response}: {n}" for n in comparison.notes]
    path = table_path(root, COMPARISONS_TABLE, campaign_id)
    if not frames:
        path.unlink(missing_ok=True)
        return StepResult("done", "\n".join(notes))
    table = pa.Table.from_pandas(pd.concat(frames, ignore_index=True), preserve_index=False)
    atomic_write_parquet(table, path, **parquet_options(table.schema))
    return StepResult("done", "\n".join(notes), str(path.relative_to(root)), comparisons=done)


def remove_stats(root: Path, campaign_id: str) -> None:
    table_path(root, COMPARISONS_TABLE, campaign_id).unlink(missing_ok=True)


def run_report(root: Path, campaign_id: str, reports_dir: Path, *, config: Any,
               responses: list[str], comparisons: Mapping[str, Any] | None) -> StepResult:
    """Write the campaign's HTML report; the step's detail is its ``ReportInfo`` as JSON."""
    build = entry_point("report")
    if build is None:
        return StepResult("skipped", missing_note("report"))
    out = reports_dir / f"{campaign_id}.html"
    info = build(root, campaign_id, out, comparison=dict(comparisons) if comparisons else None,
                 config=config, responses=tuple(responses))
    detail = json.dumps(dataclasses.asdict(info), default=str)
    note = "; ".join(getattr(info, "unavailable", ()))
    return StepResult("done", f"not available: {note}" if note else "", str(out), detail)


def run_index(root: Path, reports_dir: Path, details: list[str]) -> StepResult:
    """Write the index page from the reports' kept ``ReportInfo`` (JSON)."""
    build = entry_point("index")
    if build is None:
        return StepResult("skipped", missing_note("index"))
    from brake_campaign.report import ReportInfo

    infos = []
    for text in details:
        data = json.loads(text)
        data["path"] = reports_dir / f"{data['campaign_id']}.html"  # where it is now
        data["headline"] = tuple(data.get("headline", ()))
        data["unavailable"] = tuple(data.get("unavailable", ()))
        infos.append(ReportInfo(**data))
    out = reports_dir / "index.html"
    build(root, out, infos)
    return StepResult("done", "", str(out))
