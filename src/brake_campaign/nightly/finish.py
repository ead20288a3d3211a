"""A campaign's steps after its runs: tables, statistics, report; and the index page.

Each step is keyed on what it reads (:func:`brake_campaign.nightly.plan.tables_key`,
:func:`brake_campaign.nightly.plan.step_key`) and recorded in ``nightly_steps`` once done, so a step
is redone exactly when its key changed, or when a killed nightly left it undone.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

from brake_campaign.nightly.cache import sha256_json
from brake_campaign.nightly.code import code_version
from brake_campaign.nightly.failpoints import failpoint
from brake_campaign.nightly.plan import CampaignPlan, step_key, tables_key
from brake_campaign.nightly.result import CampaignRecord, StepResult
from brake_campaign.nightly.state import (
    StepState,
    control_dir,
    read_json,
    read_step_states,
    write_json,
    write_step_states,
)
from brake_campaign.warehouse import WarehouseWriter


class CampaignSteps:
    """Runs the campaign steps of one night against one warehouse."""

    def __init__(self, warehouse: Path, writer: WarehouseWriter, reports_dir: Path,
                 nightly_id: str, notes: list[str]):
        self.warehouse, self.writer, self.reports_dir = warehouse, writer, reports_dir
        self.nightly_id, self.notes = nightly_id, notes

    def run(self, plan: CampaignPlan, record: CampaignRecord) -> None:
        """Rebuild the tables and redo the statistics and the report where their keys changed."""
        cid = plan.campaign_id
        steps = read_step_states(self.warehouse, cid)
        key = tables_key(plan)
        runs_file = self.warehouse / "runs" / f"campaign_id={cid}" / "part-0.parquet"
        old = steps.get("tables")
        if old is None or old.cache_key != key or not runs_file.is_file():
            t0 = time.perf_counter()
            self._write_tables(plan)
            record.step_seconds["tables"] = time.perf_counter() - t0
            steps["tables"] = StepState("tables", key, "done", "", str(
                runs_file.relative_to(self.warehouse)), self.nightly_id)
            write_step_states(self.warehouse, cid, steps)
            record.steps["tables"] = "done"
        else:
            record.steps["tables"] = "unchanged"
        for step in ("stats", "report"):
            if not plan.pipeline.enabled(step):
                if steps.pop(step, None) is not None:
                    self._remove_step_output(step, cid)
                    write_step_states(self.warehouse, cid, steps)
                record.steps[step] = "off"
                continue
            key = step_key(key, step, plan.pipeline)
            old = steps.get(step)
            if old is not None and old.cache_key == key:
                record.steps[step] = "unchanged" + (f" ({old.status}: {old.note})"
                                                    if old.status != "done" else "")
                continue
            t0 = time.perf_counter()
            res = self._run_step(step, plan)
            record.step_seconds[step] = time.perf_counter() - t0
            steps[step] = StepState(step, key if res.status != "failed" else "", res.status,
                                    res.note, self._where(res.output), self.nightly_id,
                                    res.detail)
            write_step_states(self.warehouse, cid, steps)
            record.steps[step] = res.status + (f": {res.note}" if res.note else "")
            failpoint(step)

    def _write_tables(self, plan: CampaignPlan) -> None:
        from brake_campaign.nightly.tables import outcome_of, write_tables
        from brake_campaign.pipeline.context import load_context

        plan.load_full_states(self.warehouse)
        if plan.ctx is None:
            plan.ctx = load_context(plan.folder)
        outcomes = [outcome_of(plan.states[r]) for r in plan.order if r in plan.states]
        write_tables(self.writer, plan.ctx, outcomes)

    def _run_step(self, step: str, plan: CampaignPlan) -> Any:
        """Run a campaign step; its warnings become notes, its exceptions a failed status."""
        cid = plan.campaign_id
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                if step == "stats":
                    from brake_campaign.warehouse import open_warehouse

                    runs = open_warehouse(self.warehouse).runs_of(cid)
                    from brake_campaign.nightly.stats_step import run_stats

                    res = run_stats(self.warehouse, cid, runs,
                                                   plan.pipeline.step_config("stats"),
                                                   plan.layout.config.baseline_strategy)
                    plan.comparisons = res.comparisons
                else:
                    stats = plan.pipeline.step_config("stats")
                    from brake_campaign.nightly.report_step import run_report

                    res = run_report(
                        self.warehouse, cid, self.reports_dir, config=plan.layout.config,
                        responses=stats["responses"], comparisons=plan.comparisons)
            except Exception as err:  # a step's defect must not stop the other campaigns
                res = StepResult("failed", f"{type(err).__name__}: {err}")
        seen = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
        if seen:
            res.note = "\n".join([res.note, *(f"warning {w}" for w in seen)]).strip()
        return res

    def _remove_step_output(self, step: str, cid: str) -> None:
        if step == "stats":
            from brake_campaign.nightly.stats_step import remove_stats

            remove_stats(self.warehouse, cid)
        else:
            (self.reports_dir / f"{cid}.html").unlink(missing_ok=True)

    def index(self) -> None:
        """The index page of every campaign in the warehouse that has a report."""
        reports = {}
        base = self.warehouse / "nightly_steps"
        for part in sorted(base.glob("campaign_id=*")) if base.is_dir() else []:
            cid = part.name.split("=", 1)[1]
            st = read_step_states(self.warehouse, cid).get("report")
            if st is not None and st.status == "done" and st.detail_json:
                reports[cid] = st
        if not reports:
            return
        key = sha256_json({"reports": sorted((c, s.cache_key) for c, s in reports.items()),
                           "code": code_version("report"), "dir": self._where(self.reports_dir)})
        state_path = control_dir(self.warehouse) / "index-state.json"
        saved = read_json(state_path)
        if saved is not None and saved.get("key") == key:
            return
        failpoint("index")
        from brake_campaign.nightly.report_step import run_index

        try:
            res = run_index(self.warehouse, self.reports_dir,
                            [reports[c].detail_json for c in sorted(reports)])
        except Exception as err:  # recorded in the summary; the night's runs stand
            self.notes.append(f"index page failed: {type(err).__name__}: {err}")
            return
        if res.note:
            self.notes.append(res.note)
        write_json(state_path, {"key": key if res.status == "done" else "",
                                "status": res.status, "output": res.output})

    def _where(self, path: str | Path) -> str:
        """A path as the state keeps it: relative to the warehouse when inside it (a moved
        warehouse keeps its state)."""
        if not str(path):
            return ""
        full = Path(path) if Path(path).is_absolute() else self.warehouse / path
        try:
            return str(full.resolve().relative_to(self.warehouse.resolve()))
        except ValueError:
            return str(full.resolve())
