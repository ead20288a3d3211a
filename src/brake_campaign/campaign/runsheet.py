"""Read ``runsheet.csv``: the test engineer's log sheet, one row per run.

What is fatal and what is not
-----------------------------
A problem with the sheet as a whole raises :class:`~brake_campaign.errors.InputFileError`: the
file is missing, unreadable, not UTF-8, empty, has broken CSV quoting (the rows after it cannot
be trusted), lists no runs, or its header lacks a column or carries an unknown one. Nothing
can be said about any run then.

A problem with one row concerns only that run: an unparseable value, a strategy that
``campaign.toml`` does not define, ``valid`` outside {0, 1}, a road condition or road type
outside its set, a row with the wrong number of fields, a duplicated run id, a field of more
than :data:`MAX_FIELD_CHARS` characters (a remark may be long, but not a megabyte). The
reader records it in :attr:`RunSheet.problems` under the run id and goes on, so the pipeline
can quarantine that run and process the others.

* Rows whose run id is valid stay in :attr:`RunSheet.table`, a value that could not be read as
  missing (NaN, NaT, NA); their run id is in ``problems``.
* Rows with an invalid run id (a bad pattern, ``/`` or ``..``) are left out of the table,
  because such an id must never become a path; ``problems`` keys them by the id as written
  (or ``"line N"`` if the cell is empty).
* Of rows sharing a run id, the first stays in the table and the run is flagged.

The optional columns (:data:`OPTIONAL_COLUMN_KINDS`: ``stop_position_m``, the stop position
taped from the braking reflector, where the team took one) may be present or not; where present
they are read like the others, a negative distance being a problem of its row.

Empty numeric cells are read as NaN (not recorded) without a problem; ``run_id``,
``start_utc``, ``strategy``, ``road_condition``, ``road_type`` and ``valid`` must be filled in.
``remarks`` is kept verbatim (it is untrusted text: escape it before display).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from os import PathLike
from pathlib import Path
from typing import Any

import pandas as pd

from brake_campaign.campaign.config import (
    CATEGORICAL_VALUES,
    CampaignConfig,
    did_you_mean,
    id_problem,
)
from brake_campaign.core.encoding import utf16_kind
from brake_campaign.errors import InputFileError, describe, excerpt, reader_boundary

#: Column -> how its cells are read, in the contract's order.
COLUMN_KINDS: dict[str, str] = {
    "run_id": "id",
    "start_utc": "time",
    "strategy": "strategy",
    "driver": "text",
    "gear": "text",
    "tire_pressure_bar": "float",
    "tire_temp_degc": "float",
    "road_condition": "category",
    "road_type": "category",
    "pavement_temp_degc": "float",
    "slope_pct": "float",
    "valid": "flag",
    "remarks": "verbatim",
}
RUNSHEET_COLUMNS: tuple[str, ...] = tuple(COLUMN_KINDS)
#: Optional columns (the contract's) -> how their cells are read
OPTIONAL_COLUMN_KINDS: dict[str, str] = {"stop_position_m": "float"}
#: optional columns whose values cannot be negative
_NON_NEGATIVE = {"stop_position_m"}
_REQUIRED = {"run_id", "start_utc", "strategy", "road_condition", "road_type", "valid"}
_DTYPES = {"float": "float64", "flag": "boolean", "time": "datetime64[us, UTC]"}
_FLAGS = {"1": True, "0": False}
#: Bounds of plausibility of the numeric columns, in their units: a value beyond them is a wrong
#: unit (psi or kPa for bar, per mille for %) or a typo, and fails its row (``slope_pct =
#: 1e300`` was accepted). Not properties of a test: car tires run at 2-3.5 bar, a braking
#: track is nearly level; the bounds only keep what no road or tire has out.
FLOAT_RANGES: dict[str, tuple[float, float]] = {
    "tire_pressure_bar": (0.0, 10.0),
    "tire_temp_degc": (-60.0, 250.0),
    "pavement_temp_degc": (-60.0, 100.0),
    "slope_pct": (-50.0, 50.0),
}
#: longest field of a row [characters]; a longer one fails its row (not the sheet)
MAX_FIELD_CHARS = 1_000_000


@dataclass(frozen=True)
class RunSheet:
    """A read run sheet.

    Attributes
    ----------
    path : Path
        The file read.
    table : pandas.DataFrame
        One row per run with a valid id, the contract's columns in its order: ``start_utc``
        tz-aware UTC, ``valid`` nullable boolean, numeric columns float64, the rest strings.
    problems : dict[str, list[str]]
        Run id -> messages (file, line, column, expected vs found) of the runs that cannot be
        trusted. Runs not named here are clean.
    """

    path: Path
    table: pd.DataFrame
    problems: dict[str, list[str]] = field(default_factory=dict)

    @property
    def run_ids(self) -> list[str]:
        """Run ids of the table, in file order."""
        return self.table["run_id"].tolist()

    def row_position(self, run_id: str) -> int | None:
        """Position in :attr:`table` of ``run_id``'s first row, None where it has none (the
        positions are found once per sheet: every run of a campaign asks)."""
        return self._positions.get(run_id)

    @cached_property
    def _positions(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for i, run_id in enumerate(self.table["run_id"].tolist()):
            out.setdefault(run_id, i)
        return out

    def clean(self) -> pd.DataFrame:
        """The rows of runs without problems."""
        return self.table[~self.table["run_id"].isin(self.problems)].reset_index(drop=True)


def read_text_file(path: Path) -> str:
    """A UTF-8 text file (BOM dropped); :class:`InputFileError` naming a line that is not UTF-8."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise InputFileError(describe(f"cannot read file: {err.strerror}", file=path)) from err
    utf16 = utf16_kind(data)
    if utf16:
        raise InputFileError(describe(f"the file is UTF-16 text ({utf16}); save it as UTF-8",
                                      file=path))
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        begin = data.rfind(b"\n", 0, err.start) + 1
        raise InputFileError(describe(f"line {line} is not UTF-8 text", file=path,
                                      found=excerpt(data[begin:err.end + 8]))) from err


def check_header(header: list[str], expected: tuple[str, ...], *, file: Path,
                 optional: tuple[str, ...] = ()) -> None:
    """Raise :class:`InputFileError` naming missing, unknown and repeated columns
    (``optional`` ones may be there or not)."""
    problems = []
    missing = [c for c in expected if c not in header]
    if missing:
        problems.append(f"missing columns {missing}")
    for name in dict.fromkeys(c for c in header if c not in expected and c not in optional):
        problems.append(f"unknown column {excerpt(name)}"
                        f"{did_you_mean(name[:100], missing or (*expected, *optional))}")
    repeated = sorted({c for c in header if header.count(c) > 1})
    if repeated:
        problems.append(f"columns {repeated} appear more than once")
    if problems:
        raise InputFileError(describe("bad header: " + "; ".join(problems), file=file,
                                      expected=", ".join(expected)))


@contextmanager
def _field_limit(chars: int) -> Iterator[None]:
    """Python's csv module refuses fields over ``csv.field_size_limit()`` (131,072 characters)
    with a message about quoting; within the block it takes any field of the text at hand
    (sized by the caller), and the limit is put back after, for the rest of the process."""
    before = csv.field_size_limit()
    csv.field_size_limit(max(before, chars))
    try:
        yield
    finally:
        csv.field_size_limit(before)


def _records(text: str, path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and ``(first line, cells)`` of every non-blank record."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    records: list[tuple[int, list[str]]] = []
    header = None
    start = 1
    try:
        with _field_limit(len(text) + 1):
            for row in reader:
                if header is None:
                    header = [c.strip() for c in row]
                elif any(c.strip() for c in row):
                    records.append((start, row))
                start = reader.line_num + 1
    except csv.Error as err:
        raise InputFileError(describe(f"broken CSV quoting near line {reader.line_num}: {err}",
                                      file=path)) from err
    if header is None:
        raise InputFileError(describe("empty file", file=path,
                                      expected="a header row " + ",".join(RUNSHEET_COLUMNS)))
    return header, records


def _cell(kind: str, text: str, config: CampaignConfig | None, column: str
          ) -> tuple[Any, str | None]:
    """Value of one cell and, if it cannot be used, what is wrong with it."""
    if kind == "verbatim":
        return text, None
    text = text.strip()
    if not text:
        if column in _REQUIRED:
            return None, "is empty"
        return (math.nan, None) if kind == "float" else (text, None)
    if kind == "float":
        try:
            value = float(text)
        except ValueError:
            return math.nan, f"is not a number, found {excerpt(text)}"
        if not math.isfinite(value):
            return math.nan, f"is not a finite number, found {excerpt(text)}"
        lo, hi = FLOAT_RANGES.get(column, (-math.inf, math.inf))
        if not lo <= value <= hi:
            return math.nan, f"expected a value in [{lo:g}, {hi:g}], found {excerpt(text)}"
        return value, None
    if kind == "flag":
        if text not in _FLAGS:
            return None, f"expected 1 or 0, found {excerpt(text)}"
        return _FLAGS[text], None
    if kind == "category":
        allowed = CATEGORICAL_VALUES[column]
        if text not in allowed:
            return None, (f"expected one of {list(allowed)}, found {excerpt(text)}"
                          + did_you_mean(text, allowed))
        return text, None
    if kind == "strategy" and config is not None and text not in config.strategies:
        return text, (f"strategy not defined in campaign.toml; expected one of "
                      f"{sorted(config.strategies)}, found {excerpt(text)}"
                      + did_you_mean(text, config.strategies))
    return text, None  # id, text, time (parsed for the whole column below)


def _row(run_id: str, cells: list[str], n_columns: int, index: dict[str, int],
         config: CampaignConfig | None, kinds: dict[str, str]
         ) -> tuple[dict[str, Any], list[str]]:
    """The values of one record and what is wrong with them (each after ``line N``)."""
    row: dict[str, Any] = {"run_id": run_id}
    if len(cells) != n_columns:
        return row, [f" has {len(cells)} fields, expected {n_columns} "
                     "(an unquoted comma or line break in a text field?)"]
    problems = []
    for column, kind in kinds.items():
        if column == "run_id":
            continue
        text = cells[index[column]]
        if len(text) > MAX_FIELD_CHARS:
            row[column] = None
            problems.append(f", column {column}: a field of {len(text):,} characters, more "
                            f"than the {MAX_FIELD_CHARS:,} a run sheet cell may hold; the row "
                            "is not used")
            continue
        row[column], problem = _cell(kind, text, config, column)
        if problem is None and column in _NON_NEGATIVE and row[column] < 0:
            problem = f"a distance cannot be negative, found {excerpt(text.strip())}"
            row[column] = math.nan
        if problem is not None:
            problems.append(f", column {column}: {problem}")
    return row, problems


def read_runsheet(path: str | PathLike[str], config: CampaignConfig | None) -> RunSheet:
    """Read ``runsheet.csv`` into a typed table plus the problems of single runs.

    Parameters
    ----------
    path : path-like
        The run sheet.
    config : CampaignConfig or None
        The campaign's config: strategies are checked against it. ``None`` skips that check
        (for validating a folder whose ``campaign.toml`` is itself broken).

    Returns
    -------
    RunSheet
        The typed table (``start_utc`` UTC, ``tire_pressure_bar`` [bar], ``tire_temp_degc``
        [degC], ``pavement_temp_degc`` [degC], ``slope_pct`` [%], ...) and, by run id, the
        problems of runs that cannot be trusted.

    Raises
    ------
    InputFileError
        For problems with the sheet as a whole (see the module docstring).
    """
    path = Path(path)
    with reader_boundary("run sheet", file=path):
        return _read(path, config)


def _read(path: Path, config: CampaignConfig | None) -> RunSheet:
    header, records = _records(read_text_file(path), path)
    check_header(header, RUNSHEET_COLUMNS, file=path, optional=tuple(OPTIONAL_COLUMN_KINDS))
    if not records:
        raise InputFileError(describe("the run sheet lists no runs", file=path))
    kinds = {**COLUMN_KINDS, **{c: k for c, k in OPTIONAL_COLUMN_KINDS.items() if c in header}}
    index = {name: header.index(name) for name in kinds}

    rows: list[dict[str, Any]] = []
    lines: list[int] = []
    problems: dict[str, list[str]] = {}

    def note(key: str, msg: str, run_id: str | None) -> None:
        problems.setdefault(key, []).append(describe(msg, file=path, run_id=run_id))

    first_line: dict[str, int] = {}
    for line, cells in records:
        raw_id = cells[index["run_id"]].strip() if len(cells) > index["run_id"] else ""
        bad_id = "is empty" if not raw_id else id_problem(raw_id)
        if bad_id is not None:
            note(raw_id or f"line {line}",
                 f"line {line}, column run_id: not a valid run id: {bad_id}", raw_id or None)
        elif raw_id in first_line:
            note(raw_id, f"line {line}: run id already used on line {first_line[raw_id]}",
                 raw_id)
        else:
            first_line[raw_id] = line
            row, row_problems = _row(raw_id, cells, len(header), index, config, kinds)
            for msg in row_problems:
                note(raw_id, f"line {line}{msg}", raw_id)
            rows.append(row)
            lines.append(line)

    table = pd.DataFrame(rows, columns=list(kinds))
    times = pd.to_datetime(table["start_utc"], format="ISO8601", utc=True, errors="coerce")
    for pos in (times.isna() & table["start_utc"].notna()).to_numpy().nonzero()[0]:
        run_id = table["run_id"].iat[pos]
        note(run_id, f"line {lines[pos]}, column start_utc: not an ISO 8601 time, found "
                     f"{excerpt(table['start_utc'].iat[pos])}", run_id)
    table["start_utc"] = times
    for column, kind in kinds.items():
        table[column] = table[column].astype(_DTYPES.get(kind, "string"))
    return RunSheet(path=path, table=table, problems=problems)
