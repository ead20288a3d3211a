"""The Parquet warehouse: Hive-partitioned tables that pandas, pyarrow, DuckDB and Spark read.

Layout below the warehouse root (see ``data_schema/tables.toml``)::

    signals/campaign_id=<id>/run_id=<id>/part-0.parquet    a run's channels on its 2 kHz grid
    derived/campaign_id=<id>/run_id=<id>/part-0.parquet    processed channels on the same grid
    runs/campaign_id=<id>/part-0.parquet                   one row per run
    events/campaign_id=<id>/part-0.parquet                 one row per detected event
    ingest_log/campaign_id=<id>/part-<stamp>.parquet        one row per run and attempt

Every write goes to a temporary file in the target folder and is renamed into place, so a
reader (or a process killed half-way) never sees a partial file; a write the system refuses
(a full disk, a read-only folder) raises :class:`~brake_campaign.errors.WarehouseWriteError` naming
the file and the reason, and leaves the old file as it was. Float columns are written
without dictionary encoding and with byte-stream-split, zstd-compressed; the unit of every
column is repeated in the Arrow field metadata.
"""

from __future__ import annotations

import os
import re
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from brake_campaign.core import schema
from brake_campaign.core.atomic import atomic_path, remove_file
from brake_campaign.errors import WarehouseError, describe, os_error_text

_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
TABLES = ("signals", "derived", "runs", "events", "ingest_log")


def check_id(value: str, what: str) -> str:
    """Return ``value`` if it is a safe campaign or run id, else raise naming it."""
    if not isinstance(value, str) or not _ID_RE.match(value) or ".." in value:
        raise WarehouseError(
            describe(f"{what} {value!r} is not a valid id",
                     expected="[A-Za-z0-9][A-Za-z0-9_.-]{0,63} without '..'")
        )
    return value


def atomic_write_parquet(table: pa.Table, path: str | PathLike[str], **options) -> Path:
    """Write ``table`` to ``path`` atomically (see :mod:`brake_campaign.core.atomic`)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, **options)
    return path


def parquet_options(table_schema: pa.Schema) -> dict:
    """Writer options: zstd, no dictionary for floats, byte-stream-split for floats."""
    floats = [f.name for f in table_schema if pa.types.is_floating(f.type)]
    others = [f.name for f in table_schema if not pa.types.is_floating(f.type)]
    return {
        "compression": "zstd",
        "use_dictionary": others if others else False,
        "use_byte_stream_split": floats if floats else False,
        "write_statistics": True,
    }


def signals_table(time_s: np.ndarray, channels: Mapping[str, np.ndarray]) -> pa.Table:
    """Arrow table of a run's signals: ``time_s`` then canonical channels in registry dtypes."""
    names = list(channels)
    sch = schema.signals_schema(names)
    arrays = [pa.array(np.asarray(time_s, dtype=np.float64))]
    for name in names:
        field = sch.field(name)
        values = np.asarray(channels[name])
        if values.shape != np.shape(time_s):
            raise WarehouseError(
                describe("channel length differs from the time base", channel=name,
                         expected=str(np.shape(time_s)[0]), found=str(values.shape[0]))
            )
        if pa.types.is_integer(field.type) and np.issubdtype(values.dtype, np.floating):
            mask = ~np.isfinite(values)
            values = np.where(mask, 0, values)
            arrays.append(pa.array(values.astype(field.type.to_pandas_dtype()), mask=mask))
        else:
            arrays.append(pa.array(values.astype(field.type.to_pandas_dtype(), copy=False)))
    return pa.Table.from_arrays(arrays, schema=sch)


def table_from_frame(frame: pd.DataFrame, table: str) -> pa.Table:
    """Arrow table of a warehouse table from a DataFrame.

    Columns the registry knows get its dtype and unit; further columns (metrics added by later
    steps) keep the type pandas infers, with no unit metadata. Registry columns absent from
    the frame are added as nulls so that every campaign's file has the same core schema.
    """
    known = schema.table_columns(table)
    fields, arrays = [], []
    n = len(frame)
    for name, col in known.items():
        field = schema.arrow_field(name, col.dtype, col.unit, col.description)
        if name in frame.columns:
            arrays.append(_to_arrow(frame[name], field.type, name))
        else:
            arrays.append(pa.nulls(n, type=field.type))
        fields.append(field)
    for name in frame.columns:
        if name in known or name == "campaign_id":  # campaign_id is the partition key
            continue
        arr = pa.array(frame[name], from_pandas=True)
        fields.append(pa.field(name, arr.type))
        arrays.append(arr)
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def _to_arrow(series: pd.Series, typ: pa.DataType, name: str) -> pa.Array:
    try:
        if pa.types.is_timestamp(typ):
            values = pd.to_datetime(series, utc=True)
            return pa.array(values, type=typ, from_pandas=True)
        if pa.types.is_string(typ):
            return pa.array([None if pd.isna(v) else str(v) for v in series], type=typ)
        return pa.array(series.tolist(), type=typ, from_pandas=True)
    except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError, TypeError) as err:
        raise WarehouseError(
            describe(f"column cannot be stored as {typ}: {err}", channel=name)
        ) from err


class WarehouseWriter:
    """Writes one warehouse's tables; every write atomic."""

    def __init__(self, root: str | PathLike[str]):
        self.root = Path(root)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise WarehouseError(describe(f"cannot create the warehouse: {os_error_text(err)}",
                                          file=self.root)) from err
        if not os.access(self.root, os.W_OK):
            raise WarehouseError(describe("the warehouse folder is not writable", file=self.root))

    def signals_path(self, campaign_id: str, run_id: str) -> Path:
        return (self.root / "signals" / f"campaign_id={check_id(campaign_id, 'campaign id')}"
                / f"run_id={check_id(run_id, 'run id')}" / "part-0.parquet")

    def write_signals(self, campaign_id: str, run_id: str, time_s: np.ndarray,
                      channels: Mapping[str, np.ndarray]) -> Path:
        table = signals_table(time_s, channels)
        return atomic_write_parquet(table, self.signals_path(campaign_id, run_id),
                                    **parquet_options(table.schema))

    def derived_path(self, campaign_id: str, run_id: str) -> Path:
        return (self.root / "derived" / f"campaign_id={check_id(campaign_id, 'campaign id')}"
                / f"run_id={check_id(run_id, 'run id')}" / "part-0.parquet")

    def write_derived(self, campaign_id: str, run_id: str, frame: pd.DataFrame,
                      units: Mapping[str, str] | None = None) -> Path:
        """Store processed channels (calibrated speed, slip, ...) of a run, float32, with units."""
        units = units or {}
        fields, arrays = [], []
        for name in frame.columns:
            values = frame[name].to_numpy()
            if name != "time_s" and np.issubdtype(values.dtype, np.floating):
                values = values.astype(np.float32)
            fields.append(schema.arrow_field(name, _dtype_name(values), units.get(name, "")))
            arrays.append(pa.array(values))
        table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
        return atomic_write_parquet(table, self.derived_path(campaign_id, run_id),
                                    **parquet_options(table.schema))

    def remove_run_data(self, campaign_id: str, run_id: str) -> None:
        """Drop a run's signals and derived channels (a run that fails must keep no stale data)."""
        remove_file(self.signals_path(campaign_id, run_id))
        remove_file(self.derived_path(campaign_id, run_id))

    def write_table(self, table: str, campaign_id: str, frame: pd.DataFrame) -> Path:
        """Replace a campaign's partition of ``runs`` or ``events`` with ``frame``."""
        if table not in ("runs", "events"):
            raise WarehouseError(f"write_table writes runs or events, not {table!r}")
        arrow = table_from_frame(frame, table) if table == "runs" else _plain_table(frame)
        path = (self.root / table / f"campaign_id={check_id(campaign_id, 'campaign id')}"
                / "part-0.parquet")
        return atomic_write_parquet(arrow, path, **parquet_options(arrow.schema))

    def append_log(self, campaign_id: str, rows: Iterable[Mapping[str, object]]) -> Path | None:
        """Append attempt rows to ``ingest_log`` as a new part file (never rewrites old ones)."""
        frame = pd.DataFrame(list(rows))
        if frame.empty:
            return None
        arrow = table_from_frame(frame, "ingest_log")
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S%f")
        path = (self.root / "ingest_log" / f"campaign_id={check_id(campaign_id, 'campaign id')}"
                / f"part-{stamp}-{uuid.uuid4().hex[:8]}.parquet")
        return atomic_write_parquet(arrow, path, **parquet_options(arrow.schema))


def _dtype_name(values: np.ndarray) -> str:
    kind = values.dtype
    for name in ("float64", "float32", "int64", "int32", "int16", "uint8", "bool"):
        if kind == np.dtype(name):
            return name
    raise WarehouseError(f"derived channels must be numeric, found dtype {kind}")


def _plain_table(frame: pd.DataFrame) -> pa.Table:
    return pa.Table.from_pandas(frame.reset_index(drop=True), preserve_index=False)


@dataclass
class Warehouse:
    """Read access for ad-hoc exploration. Every property reads the files afresh."""

    root: Path

    @property
    def campaigns(self) -> list[str]:
        """Campaign ids that have a runs table."""
        base = self.root / "runs"
        if not base.is_dir():
            return []
        return sorted(p.name.split("=", 1)[1] for p in base.glob("campaign_id=*") if p.is_dir()
                      and (p / "part-0.parquet").is_file())

    def _partition_files(self, table: str, campaign_id: str | None) -> list[tuple[str, Path]]:
        base = self.root / table
        if not base.is_dir():
            return []
        ids = [campaign_id] if campaign_id is not None else sorted(
            p.name.split("=", 1)[1] for p in base.glob("campaign_id=*"))
        return [(cid, f) for cid in ids
                for f in sorted((base / f"campaign_id={cid}").glob("*.parquet"))]

    def read_parts(self, table: str, campaign_id: str | None = None
                   ) -> tuple[pd.DataFrame, list[str]]:
        """A partitioned table (one campaign's, or every campaign's) from the part files that
        can be read, and a sentence for each that cannot (the file and the reason)."""
        frames, unreadable = [], []
        for cid, f in self._partition_files(table, campaign_id):
            try:
                df = read_part(f).to_pandas()
            except WarehouseError as err:
                unreadable.append(str(err))
                continue
            df.insert(0, "campaign_id", cid)
            frames.append(df)
        if not frames:
            return pd.DataFrame({"campaign_id": pd.Series(dtype="string")}), unreadable
        frames = [f for f in frames if not f.empty] or frames[:1]
        return pd.concat(frames, ignore_index=True), unreadable

    def _read_partitioned(self, table: str, campaign_id: str | None) -> pd.DataFrame:
        frame, unreadable = self.read_parts(table, campaign_id)
        if unreadable:
            raise WarehouseError(unreadable[0] + (f" (and {len(unreadable) - 1} more part "
                                                  "file(s))" if len(unreadable) > 1 else ""))
        return frame

    @property
    def runs(self) -> pd.DataFrame:
        """One row per run of every campaign (run sheet, hashes, alignment, metrics, status)."""
        return self._read_partitioned("runs", None)

    def runs_of(self, campaign_id: str) -> pd.DataFrame:
        return self._read_partitioned("runs", campaign_id)

    @property
    def events(self) -> pd.DataFrame:
        return self._read_partitioned("events", None)

    def events_of(self, campaign_id: str) -> pd.DataFrame:
        return self._read_partitioned("events", campaign_id)

    @property
    def ingest_log(self) -> pd.DataFrame:
        return self._read_partitioned("ingest_log", None)

    def _run_file(self, table: str, run_id: str, campaign_id: str | None) -> Path:
        check_id(run_id, "run id")
        pattern = f"campaign_id={campaign_id}" if campaign_id else "campaign_id=*"
        paths = sorted((self.root / table).glob(f"{pattern}/run_id={run_id}/part-0.parquet"))
        if not paths:
            raise WarehouseError(describe(f"no {table} for this run in the warehouse",
                                          file=self.root, run_id=run_id))
        if len(paths) > 1:
            found = ", ".join(p.parts[-3].split("=", 1)[1] for p in paths)
            raise WarehouseError(describe("run id exists in several campaigns", file=self.root,
                                          run_id=run_id, expected="campaign_id=...",
                                          found=found))
        return paths[0]

    def _read_run_table(self, table: str, run_id: str, channels: list[str] | None,
                        campaign_id: str | None) -> pd.DataFrame:
        path = self._run_file(table, run_id, campaign_id)
        cols = None if channels is None else ["time_s", *[c for c in channels if c != "time_s"]]
        try:
            arrow = pq.read_table(path, columns=cols)
        except KeyError as err:
            raise WarehouseError(describe(f"cannot read {table}: no column {err}", file=path,
                                          run_id=run_id)) from err
        except (pa.ArrowException, OSError) as err:
            raise unreadable_error(path, err, run_id=run_id) from err
        return arrow.to_pandas().set_index("time_s")

    def signals(self, run_id: str, channels: list[str] | None = None, *,
                campaign_id: str | None = None) -> pd.DataFrame:
        """A run's canonical channels on its 2 kHz grid, indexed by ``time_s``.

        ``time_s`` is seconds since the Autobox recording start. ``campaign_id`` is needed only
        where the same run id exists in several campaigns.
        """
        return self._read_run_table("signals", run_id, channels, campaign_id)

    def derived(self, run_id: str, channels: list[str] | None = None, *,
                campaign_id: str | None = None) -> pd.DataFrame:
        """A run's processed channels (calibrated speed, slip, p_ABS, contact-patch load, ...)."""
        return self._read_run_table("derived", run_id, channels, campaign_id)

    def units(self, run_id: str, *, campaign_id: str | None = None,
              table: str = "signals") -> dict[str, str]:
        """Unit of every column of a run's ``signals`` or ``derived`` table (field metadata)."""
        path = self._run_file(table, run_id, campaign_id)
        try:
            sch = pq.read_schema(path)
        except (pa.ArrowException, OSError) as err:
            raise unreadable_error(path, err, run_id=run_id) from err
        return {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in sch}


def unreadable_error(path: str | PathLike[str], err: Exception, *, run_id: str | None = None
                     ) -> WarehouseError:
    """The error of a part file that cannot be read (truncated, corrupt, not Parquet)."""
    reason = os_error_text(err) if isinstance(err, OSError) else str(err)
    return WarehouseError(describe(f"unreadable Parquet file (truncated or corrupt): {reason}",
                                   file=path, run_id=run_id))


def read_part(path: str | PathLike[str], columns: list[str] | None = None) -> pa.Table:
    """One part file, whole; an unreadable one raises :class:`WarehouseError` naming it."""
    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowException, OSError) as err:
        raise unreadable_error(path, err) from err


#: The magic bytes at both ends of a Parquet file.
PARQUET_MAGIC = b"PAR1"


def part_problem(path: str | PathLike[str], *, full: bool = False) -> str | None:
    """None if the part file is whole, else why not (naming it).

    ``full=False`` reads 12 bytes: the magic at both ends and the footer's length, which must
    fit in the file. A truncated file (a copy cut short, a write on a full disk without the
    atomic rename) never passes, and the check is cheap enough for every run's files on every
    night. ``full=True`` reads the whole file (for small tables), which also finds damaged
    pages.
    """
    path = Path(path)
    if full:
        try:
            read_part(path)
        except WarehouseError as err:
            return str(err)
        return None
    try:
        with path.open("rb") as fh:
            head = fh.read(4)
            size = fh.seek(0, os.SEEK_END)
            if size >= 12:
                fh.seek(size - 8)
                tail = fh.read(8)
    except OSError as err:
        return str(unreadable_error(path, err))
    if size < 12 or head != PARQUET_MAGIC or tail[4:] != PARQUET_MAGIC:
        return str(unreadable_error(path, ValueError(
            f"{size} bytes, without the Parquet magic at both ends (truncated?)")))
    footer = int.from_bytes(tail[:4], "little")
    if footer + 12 > size:
        return str(unreadable_error(path, ValueError(
            f"footer of {footer} bytes in a file of {size} bytes")))
    return None


def open_warehouse(path: str | PathLike[str]) -> Warehouse:
    """Open a warehouse folder for reading (``.runs``, ``.signals(run_id)``, ``.campaigns``)."""
    root = Path(path)
    if not root.is_dir():
        raise WarehouseError(describe("no such warehouse folder", file=root))
    return Warehouse(root)
