"""Deciding what to redo: every campaign's runs against the state the warehouse remembers.

This is the path a night with nothing new takes from start to end, so it reads only the
campaign's config and run sheet, the file sizes and modification times, and three small state
tables; it imports none of the ingest code.

It also finds what the nightly wrote and can no longer be read, and redoes it from the raw
files: a state table that cannot be read is treated as absent (the runs it described are
redone, a memo is rebuilt by hashing), and a run whose signals or derived channels are not a
whole Parquet file (:func:`brake_campaign.warehouse.reader.part_problem`, 12 bytes read per file) is
redone. Each is a note of the night.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brake_campaign.campaign.layout import CampaignLayout, discover_campaign
from brake_campaign.errors import WarehouseError
from brake_campaign.nightly.cache import (
    FileMemo,
    campaign_inputs,
    run_file_hashes,
    run_key,
    sha256_json,
    sheet_rows,
)
from brake_campaign.nightly.code import code_version
from brake_campaign.nightly.state import RunState, read_file_memo, read_run_states
from brake_campaign.pipeline.config import PipelineConfig, campaign_pipeline
from brake_campaign.warehouse.layout import check_id
from brake_campaign.warehouse.reader import part_problem


@dataclass
class CampaignPlan:
    """One campaign: its keys, what the warehouse knew, and what tonight must redo."""

    folder: Path
    layout: CampaignLayout
    pipeline: PipelineConfig
    memo: FileMemo
    campaign_key: str
    run_steps: dict[str, Any]
    process: bool
    order: list[str]
    keys: dict[str, str]
    file_hashes: dict[str, dict[str, str]]
    states: dict[str, RunState]
    previous: dict[str, RunState]
    todo: list[str]
    invalid: dict[str, str]
    removed: list[str]
    notes: list[str] = field(default_factory=list)
    pending: int = 0
    dirty: bool = False
    fresh: set[str] = field(default_factory=set)
    full_loaded: bool = False  # also when the state could not be read: nothing to load
    log_rows: list[dict[str, Any]] = field(default_factory=list)
    attempt_rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def campaign_id(self) -> str:
        """The campaign's id."""
        return self.layout.config.campaign_id

    def ordered_states(self) -> list[RunState]:
        """The run states in the campaign's run order."""
        return [self.states[r] for r in self.order if r in self.states]

    def load_full_states(self, warehouse: Path) -> None:
        """Replace the light state rows read at planning (no outcome JSON) by full ones."""
        if self.full_loaded:
            return
        for run_id, st in read_run_states(warehouse, self.campaign_id).items():
            if run_id in self.states and run_id not in self.fresh:
                self.states[run_id] = st
        self.full_loaded = True


def per_run_steps(pipeline: PipelineConfig) -> tuple[dict[str, Any], bool]:
    """The per-run steps' part of every run key, and whether to process."""
    steps: dict[str, Any] = {"ingest": {"code": code_version("ingest"),
                                        "config": pipeline.step_config("ingest")}}
    process = pipeline.enabled("process")
    steps["process"] = ({"code": code_version("process"),
                         "config": pipeline.step_config("process")} if process else "off")
    return steps, process


def plan_campaign(folder: Path, warehouse: Path, base: PipelineConfig, *,
                  rehash: bool = False) -> CampaignPlan:
    """Discover one campaign and decide which runs to redo. Raises for a campaign that
    cannot be used at all (its ``campaign.toml`` or run sheet, its ``pipeline.toml``)."""
    layout = discover_campaign(folder)
    cid = check_id(layout.config.campaign_id, "campaign id")
    pipeline = campaign_pipeline(base, folder)
    notes = list(layout.warnings)
    try:
        memo = read_file_memo(warehouse, cid, rehash=rehash)
    except WarehouseError as err:
        memo = FileMemo(rehash=rehash)
        memo.changed = True
        notes.append(f"{err}; treated as absent: every file is hashed again")
    inputs = campaign_inputs(layout, memo)
    campaign_key = sha256_json(inputs)
    run_steps, process = per_run_steps(pipeline)
    state_readable = True
    try:
        previous = read_run_states(warehouse, cid, full=False)
    except WarehouseError as err:
        previous, state_readable = {}, False
        notes.append(f"{err}; treated as absent: every run is redone")

    order = list(layout.runs) + [k for k in layout.problems if k not in layout.runs]
    keys, hashes, states, todo, invalid = {}, {}, {}, [], {}
    rows = sheet_rows(layout)
    signals = warehouse / "signals" / f"campaign_id={cid}"
    for run_id in order:
        # messages name files by absolute path: the key must not move with the mount point
        problems = [p.replace(str(layout.campaign_dir), "<campaign>")
                    for p in layout.problems.get(run_id, [])]
        if run_id in layout.runs:
            hashes[run_id] = run_file_hashes(layout, run_id, memo)
        else:
            invalid[run_id] = "; ".join(problems)
        keys[run_id] = run_key(run_id=run_id, files=hashes.get(run_id, {}),
                               sheet=rows.get(run_id, {}), problems=problems,
                               campaign=campaign_key, steps=run_steps)
        prev = previous.get(run_id)
        if prev is not None:
            states[run_id] = prev
        if run_id in invalid:
            continue  # decided here, below
        unchanged = prev is not None and prev.cache_key == keys[run_id] and (
            prev.status == "quarantined"
            or (prev.status == "ok" and (signals / f"run_id={run_id}" / "part-0.parquet")
                .is_file()))
        if unchanged and prev is not None and prev.status == "ok":
            broken = run_data_problem(warehouse, cid, run_id)
            if broken is not None:
                notes.append(f"run {run_id}: {broken}; redone from its raw files")
                unchanged = False
        if not unchanged:
            todo.append(run_id)
    memo.sha256(layout.campaign_dir, layout.runsheet_path.name)
    memo.forget_unseen()
    removed = [r for r in previous if r not in keys]
    return CampaignPlan(folder=folder, layout=layout, pipeline=pipeline, memo=memo,
                        campaign_key=campaign_key, run_steps=run_steps, process=process,
                        order=order, keys=keys, file_hashes=hashes, states=states,
                        previous=previous, todo=todo, invalid=invalid, removed=removed,
                        notes=notes, pending=len(todo), full_loaded=not state_readable)


def run_data_problem(warehouse: Path, campaign_id: str, run_id: str) -> str | None:
    """Why a done run's signals or derived channels cannot be read (None when both are
    whole; derived channels only where the run has them)."""
    for table in ("signals", "derived"):
        path = warehouse / table / f"campaign_id={campaign_id}" / f"run_id={run_id}" / \
            "part-0.parquet"
        if table == "derived" and not path.exists():
            continue
        problem = part_problem(path)
        if problem is not None:
            return problem
    return None


def tables_key(plan: CampaignPlan) -> str:
    """Key of the campaign's runs and events tables: every run's key and status, the run
    sheet and the campaign inputs (the weather lands in the runs table), the table code."""
    runs = [(r, plan.states[r].cache_key, plan.states[r].status) if r in plan.states
            else (r, "", "") for r in plan.order]
    sheet = plan.memo.entries.get(plan.layout.runsheet_path.name, (0, 0, ""))[2]
    return sha256_json({"runs": runs, "runsheet": sheet, "campaign": plan.campaign_key,
                        "code": code_version("tables")})


def step_key(previous_key: str, step: str, pipeline: PipelineConfig) -> str:
    """Key of a campaign step: the key of what it reads, its code version and its options."""
    return sha256_json({"input": previous_key, "step": step, "code": code_version(step),
                        "config": pipeline.step_config(step)})
