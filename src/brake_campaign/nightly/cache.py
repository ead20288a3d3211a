"""Cache keys: when a run, or a campaign step, must be redone.

A run's key is the SHA-256 over

* the content hashes of its three raw files,
* its run-sheet row and any problems the campaign layout found with it,
* the campaign's inputs: ``campaign.toml``, the DBC, the measured rim transfer function, the
  weather log and a channel map kept in the campaign folder (content hashes),
* for each per-run step that runs (ingest, process): the step's code version and its options.

A step's *code version* is the SHA-256 over the source files of the modules it is made of
and the shipped data it reads (``data_schema/``, ``reports/``), so an edit to a step redoes
what it produced, and nothing else. A step missing from this installation has the version
``"absent"``: when it appears, what depends on it is redone.

Content hashes are memoised by ``(size, mtime_ns)`` of each file in the warehouse's nightly
state, as git's index does: a file whose size and modification time are unchanged is not
read again. ``rehash=True`` ignores the memo (a share whose clocks cannot be trusted).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from brake_campaign import __version__
from brake_campaign.campaign.layout import RUN_FILES, CampaignLayout
from brake_campaign.core.hashing import sha256_file
from brake_campaign.core.resources import resource_dir

#: Version of the key layout itself: changing how keys are formed redoes everything.
KEY_FORMAT = "nightly-key-1"

#: What each step is made of: modules (a package means every module below it) and shipped
#: data folders or files (relative to the package's resource folders).
STEP_CODE: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "ingest": (("brake_campaign.ingest", "brake_campaign.pipeline.ingest_run",
                "brake_campaign.pipeline.context", "brake_campaign.pipeline.campaign",
                "brake_campaign.campaign", "brake_campaign.align", "brake_campaign.core",
                "brake_campaign.process.rim_transfer", "brake_campaign.process.air",
                "brake_campaign.warehouse", "brake_campaign.errors",
                "brake_campaign.nightly.worker"),
               ("data_schema",)),
    "process": (("brake_campaign.process", "brake_campaign.pipeline.process_step",
                 "brake_campaign.core.masks"), ()),
    "tables": (("brake_campaign.pipeline.campaign", "brake_campaign.warehouse",
                "brake_campaign.nightly.tables", "brake_campaign.nightly.codec"),
               ("data_schema/tables.toml",)),
    "stats": (("brake_campaign.stats", "brake_campaign.nightly.steps"), ()),
    "report": (("brake_campaign.report", "brake_campaign.nightly.steps"), ("reports",)),
}

#: Step -> (module, function) that does it; a step whose module is missing is "absent".
ENTRY_POINTS: dict[str, tuple[str, str]] = {
    "process": ("brake_campaign.pipeline.process_step", "process_signals"),
    "stats": ("brake_campaign.stats", "compare_strategies"),
    "report": ("brake_campaign.report", "build_campaign_report"),
    "index": ("brake_campaign.report", "build_index"),
}


def sha256_json(value: Any) -> str:
    """SHA-256 of ``value`` as canonical JSON (sorted keys, no whitespace)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def _module_files(name: str) -> list[Path] | None:
    """Source files of a brake_campaign module or package, or None if it is not installed.

    Found on disk, without importing anything (a night with nothing new must stay fast).
    """
    parts = name.split(".")
    if parts[0] != "brake_campaign":
        raise ValueError(f"not a brake_campaign module: {name}")
    base = _PACKAGE_DIR.joinpath(*parts[1:])
    if base.is_dir():
        return sorted(p for p in base.rglob("*.py") if "__pycache__" not in p.parts)
    module = base.with_suffix(".py")
    return [module] if module.is_file() else None


def _data_files(rel: str) -> list[Path]:
    top, _, rest = rel.partition("/")
    base = resource_dir(top)
    path = base / rest if rest else base
    if path.is_file():
        return [path]
    return sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts)


@cache
def code_version(step: str) -> str:
    """The code version of a step: SHA-256 over its source and data files, or ``"absent"``.

    Computed once per process, as the process's code is loaded once: a long-lived process
    keeps the version of the code it runs, not of files edited since.

    The step's first module must be installed; later modules that are missing count as
    absent files (e.g. the pipeline wiring of a step not yet written).
    """
    modules, data = STEP_CODE[step]
    first = _module_files(modules[0])
    if not first:
        return "absent"
    h = hashlib.sha256(f"{KEY_FORMAT}|{__version__}|{step}".encode())
    for module in modules:
        files = _module_files(module)
        h.update(f"|module {module}".encode())
        if files is None:
            h.update(b" absent")
            continue
        for path in files:
            h.update(f"|{path.name}|".encode())
            h.update(path.read_bytes())
    for rel in data:
        for path in _data_files(rel):
            h.update(f"|data {path.name}|".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def module_available(name: str) -> bool:
    """Whether brake_campaign module ``name`` is installed (without importing it)."""
    return _module_files(name) is not None


@dataclass
class FileMemo:
    """Content hashes of a campaign's files by ``(size, mtime_ns)``; see the module docs.

    ``entries`` maps a path relative to the campaign folder to ``(size, mtime_ns, sha256)``.
    """

    entries: dict[str, tuple[int, int, str]] = field(default_factory=dict)
    rehash: bool = False
    changed: bool = False
    hashed_bytes: int = 0
    _seen: set[str] = field(default_factory=set)

    def sha256(self, campaign_dir: Path, rel: str) -> str:
        """Content hash of ``campaign_dir / rel`` (``""`` if it is not a file)."""
        path = campaign_dir / rel
        self._seen.add(rel)
        try:
            st = path.stat()
        except FileNotFoundError:
            if rel in self.entries:
                self.changed = True
                del self.entries[rel]
            return ""
        if not path.is_file():
            return ""
        known = self.entries.get(rel)
        if not self.rehash and known is not None and known[:2] == (st.st_size, st.st_mtime_ns):
            return known[2]
        digest = sha256_file(path)
        self.hashed_bytes += st.st_size
        new = (st.st_size, st.st_mtime_ns, digest)
        if new != known:
            self.entries[rel] = new
            self.changed = True
        return digest

    def forget_unseen(self) -> None:
        """Drop memo entries of files not asked about (files no longer in the campaign)."""
        for rel in list(self.entries):
            if rel not in self._seen:
                del self.entries[rel]
                self.changed = True


def _channel_map_rel(layout: CampaignLayout) -> str | None:
    """The campaign's own channel-map file (relative), or None for a shipped map."""
    text = layout.config.channel_map
    shipped = resource_dir("data_schema") / "channel_maps" / f"{text}.toml"
    if "/" not in text and not text.endswith(".toml") and shipped.is_file():
        return None  # part of the ingest step's code version (data_schema/)
    return text


def campaign_inputs(layout: CampaignLayout, memo: FileMemo) -> dict[str, str]:
    """Content hashes of what every run of the campaign depends on."""
    root = layout.campaign_dir
    out = {"campaign.toml": memo.sha256(root, layout.config_path.name)}
    if layout.dbc_is_default:
        out["dbc"] = "shipped default"
    else:
        out["dbc"] = memo.sha256(root, str(layout.dbc_path.relative_to(root)))
    for name, path in (("transfer", layout.transfer_frf_path), ("weather", layout.weather_path)):
        out[name] = memo.sha256(root, str(path.relative_to(root))) if path else ""
    rel = _channel_map_rel(layout)
    out["channel_map"] = memo.sha256(root, rel) if rel else f"shipped {layout.config.channel_map}"
    return out


def run_file_hashes(layout: CampaignLayout, run_id: str, memo: FileMemo) -> dict[str, str]:
    """``{autobox_sha256, rim_sha256, can_sha256}`` as :func:`input_hashes` names them."""
    run = layout.runs[run_id]
    root = layout.campaign_dir
    return {f"{inst}_sha256": memo.sha256(root, str(run.path(inst).relative_to(root)))
            for inst in RUN_FILES}


def sheet_rows(layout: CampaignLayout) -> dict[str, dict[str, str]]:
    """Every run's run-sheet row as text (the first row of a run id that repeats)."""
    out: dict[str, dict[str, str]] = {}
    for row in layout.runsheet.table.to_dict("records"):
        out.setdefault(str(row["run_id"]), {str(k): str(v) for k, v in row.items()})
    return out


def run_key(*, run_id: str, files: Mapping[str, str], sheet: Mapping[str, str],
            problems: Iterable[str], campaign: str, steps: Mapping[str, Any]) -> str:
    """The cache key of one run (see the module docs)."""
    return sha256_json({"format": KEY_FORMAT, "run_id": run_id, "files": dict(files),
                        "sheet": dict(sheet), "problems": list(problems),
                        "campaign": campaign, "steps": dict(steps)})
