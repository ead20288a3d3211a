r"""A campaign's runs table and comparisons as a file an engineer opens: CSV or Excel.

``brake-campaign export CAMPAIGN_ID --warehouse DIR -o FILE`` writes, by the file's suffix:

- ``.csv``: the runs table, one row per run in driving order: the columns of the report's
  per-run results table first (run, strategy, v0, distance, corrected distance and its
  uncertainty, MFDD, stopping time, status, QC findings in words), then every other column of
  the runs table; every header carries its unit (``Corrected braking distance [m]``,
  ``air_density_kgpm3 [kg/m³]``), numbers at full precision;
- ``.xlsx`` (openpyxl): the same as a sheet ``Runs``, and a sheet ``Comparisons``: every
  compared response's contrasts against the baseline (estimate, 95 % interval, per cent,
  p-value, runs) with, for the primary response and the gated levers, what the decision rule
  did (the level each was tested at, and whether it was shown).

Times are written as UTC without a zone (Excel has none), control characters a worksheet
cannot hold as ``\xNN``; the file is written atomically.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Mapping, Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from openpyxl.cell.cell import ILLEGAL_CHARACTERS_RE

from brake_campaign.core.atomic import atomic_write_bytes, atomic_write_text
from brake_campaign.errors import (
    BrakeCampaignError,
    ReportError,
    WarehouseWriteError,
    describe,
)
from brake_campaign.report.labels import header, unit_text
from brake_campaign.report.results import RESULT_COLUMNS, results_frame
from brake_campaign.report.status import driving_order
from brake_campaign.stats import DEFAULT_RESPONSES, column_unit, compare_strategies
from brake_campaign.stats.compare import Comparison
from brake_campaign.stats.decision import PRIMARY_RESPONSE, decide
from brake_campaign.warehouse import open_warehouse

SUFFIXES: tuple[str, ...] = (".csv", ".xlsx")
COMPARISON_COLUMNS: tuple[tuple[str, str], ...] = (
    ("strategy", "Strategy"), ("baseline", "Baseline"), ("response", "Response"),
    ("unit", "Unit"), ("estimate", "Difference"), ("ci_low", "95 % interval from"),
    ("ci_high", "95 % interval to"), ("estimate_pct", "Difference [%]"),
    ("p_value", "p"), ("n", "Runs"), ("n_baseline", "Runs of the baseline"),
    ("model", "Model"), ("family", "Decision rule: question"),
    ("level", "Decision rule: tested at level"), ("rejected", "Decision rule: shown"),
)


def _for_excel(frame: pd.DataFrame) -> pd.DataFrame:
    r"""``frame`` with the control characters a worksheet cannot hold written as ``\xNN``
    (a run sheet's driver name can carry an escape sequence or a NUL byte)."""
    def clean(value: object) -> object:
        if isinstance(value, str) and ILLEGAL_CHARACTERS_RE.search(value):
            return ILLEGAL_CHARACTERS_RE.sub(lambda m: f"\\x{ord(m.group()):02x}", value)
        return value

    out = frame.copy()
    for col in out.columns:
        if not pd.api.types.is_numeric_dtype(out[col]):
            out[col] = out[col].map(clean)
    return out


def _plain(values: pd.Series) -> pd.Series:
    """A column as a spreadsheet holds it: times in UTC without a zone."""
    if isinstance(values.dtype, pd.DatetimeTZDtype):
        return values.dt.tz_convert("UTC").dt.tz_localize(None)
    return values


def runs_export(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs in driving order: the results table's columns, then every other column; each
    header with its unit."""
    results = results_frame(runs)
    ordered = driving_order(runs)
    out = {c.title: results[c.column].to_numpy() for c in RESULT_COLUMNS
           if c.column in results.columns}
    shown = {c.column for c in RESULT_COLUMNS}
    for col in ordered.columns:
        if col in shown:
            continue
        unit = unit_text(column_unit(col))
        out[f"{col} [{unit}]" if unit else col] = _plain(ordered[col]).to_numpy()
    return pd.DataFrame(out)


def comparisons_export(comparisons: Mapping[str, Comparison],
                       primary: str = PRIMARY_RESPONSE) -> pd.DataFrame:
    """Every contrast of every response, with what the decision rule did where it applies."""
    frames = [c.contrasts for c in comparisons.values()]
    if not frames:
        return pd.DataFrame(columns=[title for _, title in COMPARISON_COLUMNS])
    table = pd.concat(frames, ignore_index=True)
    if primary in comparisons:
        tests = decide(comparisons, primary=primary).tests
        table = table.merge(tests[["strategy", "response", "family", "level", "rejected"]],
                            on=["strategy", "response"], how="left")
    table["response"] = [header(r, "") for r in table["response"]]
    table["unit"] = [unit_text(u) for u in table["unit"]]
    cols = [(c, t) for c, t in COMPARISON_COLUMNS if c in table.columns]
    return table[[c for c, _ in cols]].rename(columns=dict(cols))


def _comparisons(runs: pd.DataFrame, responses: Sequence[str], baseline: str | None
                 ) -> dict[str, Comparison]:
    out = {}
    for r in responses:
        if r not in runs.columns:
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                out[r] = compare_strategies(runs, response=r, baseline=baseline)
        except (BrakeCampaignError, np.linalg.LinAlgError, ValueError, ZeroDivisionError):
            continue  # a response that cannot be compared has no rows
    return out


def export_campaign(warehouse_root: str | PathLike[str], campaign_id: str,
                    out_path: str | PathLike[str], *, config: Any = None,
                    responses: Sequence[str] = DEFAULT_RESPONSES,
                    primary: str = PRIMARY_RESPONSE) -> Path:
    """Write a campaign's runs (and, to Excel, its comparisons) to ``out_path``.

    Parameters
    ----------
    warehouse_root : path
        The Parquet warehouse.
    campaign_id : str
    out_path : path
        ``.csv`` or ``.xlsx``; written atomically.
    config : CampaignConfig or mapping, optional
        The campaign's config, for its baseline strategy.
    responses : sequence of str
        Responses compared for the ``Comparisons`` sheet.
    primary : str
        The primary response of the decision rule.

    Returns
    -------
    Path

    Raises
    ------
    ReportError
        A suffix other than ``.csv`` or ``.xlsx``, or the file cannot be written.
    WarehouseError
        The warehouse has no such campaign.
    """
    out = Path(out_path)
    if out.suffix.lower() not in SUFFIXES:
        raise ReportError(describe("cannot export to this kind of file", file=out,
                                   expected=" or ".join(SUFFIXES), found=repr(out.suffix)))
    wh = open_warehouse(warehouse_root)
    runs = wh.campaign_runs(campaign_id)
    table = runs_export(runs)
    try:
        if out.suffix.lower() == ".csv":
            return atomic_write_text(out, table.to_csv(index=False))
        baseline = _baseline(config)
        comps = _comparisons(runs, responses, baseline)
        buf = io.BytesIO()
        with pd.ExcelWriter(buf, engine="openpyxl") as xl:
            _for_excel(table).to_excel(xl, sheet_name="Runs", index=False)
            _for_excel(comparisons_export(comps, primary)).to_excel(
                xl, sheet_name="Comparisons", index=False)
        return atomic_write_bytes(out, buf.getvalue())
    except WarehouseWriteError as err:
        raise ReportError(f"cannot write the export: {err}") from err


def _baseline(config: Any) -> str | None:
    if config is None:
        return None
    if isinstance(config, Mapping):
        return config.get("baseline_strategy")
    return getattr(config, "baseline_strategy", None)
