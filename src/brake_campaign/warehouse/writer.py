"""The warehouse's writer: every table written atomically, in the registry's dtypes.

Every write goes to a temporary file in the target folder and is renamed into place, so a
reader (or a process killed half-way) never sees a partial file; a write the system refuses
(a full disk, a read-only folder) raises :class:`~brake_campaign.errors.WarehouseWriteError` naming
the file and the reason, and leaves the old file as it was. Float columns are written
without dictionary encoding and with byte-stream-split, zstd-compressed; the unit of every
column is repeated in the Arrow field metadata. The folders are those of
:mod:`~brake_campaign.warehouse.layout`.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterable, Mapping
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
from brake_campaign.warehouse.layout import partition_dir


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
    """Arrow table of a warehouse table from a DataFrame, in the registry's types.

    Columns the registry knows get its dtype and unit (:data:`brake_campaign.core.schema
    .DTYPES`): a ``category`` becomes an Arrow dictionary of its categories (``""`` and
    missing values are null), a ``date`` an Arrow date, a count a nullable integer; further
    columns (metrics added by later steps) keep the type pandas infers, with no unit metadata.
    Registry columns absent from the frame are added as nulls so that every campaign's file
    has the same core schema.

    Raises
    ------
    WarehouseError
        A value the column's type cannot hold, or outside a closed category's values.
    """
    known = schema.table_columns(table)
    fields, arrays = [], []
    n = len(frame)
    for name, col in known.items():
        field = schema.column_field(col)
        if name in frame.columns:
            arrays.append(_to_arrow(frame[name], col, table))
        elif pa.types.is_dictionary(field.type):
            arrays.append(_dictionary([None] * n, col, table))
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


def _text(value: object) -> str | None:
    """A category's value as text; None for a missing one or ``""``."""
    if value is None or (not isinstance(value, str) and pd.isna(value)):
        return None
    text = str(value)
    return text or None


def _dictionary(values: list[object], col: schema.ColumnSpec, table: str) -> pa.Array:
    texts = [_text(v) for v in values]
    if col.categories is not None:
        categories = list(col.categories)
        unknown = sorted({t for t in texts if t is not None} - set(categories))
        if unknown:
            raise WarehouseError(describe(
                f"column {col.name} of the {table} table holds values outside its categories",
                expected=", ".join(categories), found=", ".join(unknown)))
    else:
        categories = sorted({t for t in texts if t is not None})
    index = {c: i for i, c in enumerate(categories)}
    codes = pa.array([None if t is None else index[t] for t in texts], type=pa.int32())
    return pa.DictionaryArray.from_arrays(codes, pa.array(categories, type=pa.string()),
                                          ordered=col.ordered)


def _to_arrow(series: pd.Series, col: schema.ColumnSpec, table: str) -> pa.Array:
    typ = col.arrow_type
    try:
        if pa.types.is_dictionary(typ):
            return _dictionary(series.tolist(), col, table)
        if pa.types.is_timestamp(typ):
            values = pd.to_datetime(series, utc=True)
            return pa.array(values, type=typ, from_pandas=True)
        if pa.types.is_date(typ):
            days = pd.to_datetime(series.astype(object).where(series.notna(), None))
            return pa.array([None if pd.isna(d) else d.date() for d in days], type=typ)
        if pa.types.is_string(typ):
            return pa.array([None if pd.isna(v) else str(v) for v in series], type=typ)
        return pa.array(series.tolist(), type=typ, from_pandas=True)
    except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError, TypeError) as err:
        raise WarehouseError(
            describe(f"column cannot be stored as {typ}: {err}", channel=col.name)
        ) from err


class WarehouseWriter:
    """Writes one warehouse's tables; every write atomic.

    Each file goes to a temporary name in its target folder and is renamed into place, so a
    reader, or a process killed half-way, never sees a partial file. The pipeline
    (:func:`brake_campaign.pipeline.campaign.run_campaign`) and the nightly batch write
    through it; readers use :class:`Warehouse`.

    Parameters
    ----------
    root : path-like
        The warehouse folder; created with its parents if absent.

    Raises
    ------
    WarehouseError
        The folder cannot be created or is not writable.
    """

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
        """Path of a run's signals file (``signals/campaign_id=<id>/run_id=<id>/part-0.parquet``).

        Parameters
        ----------
        campaign_id, run_id : str
            The campaign and the run; both must be safe ids (:func:`check_id`).

        Returns
        -------
        Path
            Below :attr:`root`; the file need not exist.
        """
        return partition_dir(self.root, "signals", campaign_id, run_id) / "part-0.parquet"

    def write_signals(self, campaign_id: str, run_id: str, time_s: np.ndarray,
                      channels: Mapping[str, np.ndarray]) -> Path:
        """Store a run's canonical channels on its grid, in the registry dtypes, with units.

        Parameters
        ----------
        campaign_id, run_id : str
            The campaign and the run.
        time_s : numpy.ndarray
            The run's grid [s since the Autobox recording start].
        channels : mapping of str to numpy.ndarray
            Canonical channel name -> values on ``time_s`` in the canonical unit.

        Returns
        -------
        Path
            The file written (replacing any earlier one atomically).

        Raises
        ------
        WarehouseError
            A channel's length differs from the time base.
        """
        table = signals_table(time_s, channels)
        return atomic_write_parquet(table, self.signals_path(campaign_id, run_id),
                                    **parquet_options(table.schema))

    def derived_path(self, campaign_id: str, run_id: str) -> Path:
        """Path of a run's derived-channels file (``derived/.../part-0.parquet``).

        Parameters
        ----------
        campaign_id, run_id : str
            The campaign and the run; both must be safe ids (:func:`check_id`).

        Returns
        -------
        Path
            Below :attr:`root`; the file need not exist.
        """
        return partition_dir(self.root, "derived", campaign_id, run_id) / "part-0.parquet"

    def write_derived(self, campaign_id: str, run_id: str, frame: pd.DataFrame,
                      units: Mapping[str, str] | None = None) -> Path:
        """Store processed channels (calibrated speed, slip, ...) of a run, float32, with units.

        Parameters
        ----------
        campaign_id, run_id : str
            The campaign and the run.
        frame : pandas.DataFrame
            ``time_s`` [s since the Autobox recording start] (kept float64) and numeric
            derived channels (floats stored as float32).
        units : mapping of str to str, optional
            Column -> unit, written to the field metadata; where absent, the registry's
            (``[derived.*]`` of ``data_schema/tables.toml``), else ``""``. The registry's
            description goes beside it.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        WarehouseError
            A column is not numeric.
        """
        units = units or {}
        known = schema.table_columns("derived")
        fields, arrays = [], []
        for name in frame.columns:
            values = frame[name].to_numpy()
            if name != "time_s" and np.issubdtype(values.dtype, np.floating):
                values = values.astype(np.float32)
            spec = known.get(name)
            unit = units.get(name, spec.unit if spec else "")
            fields.append(schema.arrow_field(name, _dtype_name(values), unit,
                                             spec.description if spec else ""))
            arrays.append(pa.array(values))
        table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
        return atomic_write_parquet(table, self.derived_path(campaign_id, run_id),
                                    **parquet_options(table.schema))

    def remove_run_data(self, campaign_id: str, run_id: str) -> None:
        """Drop a run's signals and derived channels (a run that fails must keep no stale data).

        Parameters
        ----------
        campaign_id, run_id : str
            The campaign and the run; files that do not exist are no error.
        """
        remove_file(self.signals_path(campaign_id, run_id))
        remove_file(self.derived_path(campaign_id, run_id))

    def write_table(self, table: str, campaign_id: str, frame: pd.DataFrame) -> Path:
        """Replace a campaign's partition of ``runs``, ``events`` or ``campaign_qc`` with
        ``frame``.

        Parameters
        ----------
        table : {"runs", "events", "campaign_qc"}
            The table; it gets the registry's dtypes and units (``data_schema/tables.toml``),
            registry columns absent from ``frame`` as nulls. An event row's ``value_unit`` is
            its kind's (``data_schema/events.toml``).
        campaign_id : str
            The campaign (the partition; not stored as a column).
        frame : pandas.DataFrame
            The campaign's rows.

        Returns
        -------
        Path
            ``<root>/<table>/campaign_id=<id>/part-0.parquet``.

        Raises
        ------
        WarehouseError
            Another table, an unsafe campaign id, or a column the registry dtype cannot hold.
        """
        if table not in ("runs", "events", "campaign_qc"):
            raise WarehouseError(f"write_table writes runs, events or campaign_qc, not "
                                 f"{table!r}")
        if table == "events" and "kind" in frame.columns:
            units = {k: spec.unit for k, spec in schema.event_kinds().items()}
            frame = frame.assign(value_unit=frame["kind"].map(units))
        arrow = table_from_frame(frame, table)
        path = partition_dir(self.root, table, campaign_id) / "part-0.parquet"
        return atomic_write_parquet(arrow, path, **parquet_options(arrow.schema))

    def append_log(self, campaign_id: str, rows: Iterable[Mapping[str, object]]) -> Path | None:
        """Append attempt rows to ``ingest_log`` as a new part file (never rewrites old ones).

        Parameters
        ----------
        campaign_id : str
            The campaign (the partition).
        rows : iterable of mapping
            One mapping per run, step and attempt, with the ``ingest_log`` columns of
            ``data_schema/tables.toml`` (``run_id``, ``time_utc``, ``step``, ``status``,
            ``duration_s`` [s], ``error``, ``file``).

        Returns
        -------
        Path or None
            The part file written (``part-<UTC stamp>-<random>.parquet``); None when ``rows``
            is empty.
        """
        frame = pd.DataFrame(list(rows))
        if frame.empty:
            return None
        arrow = table_from_frame(frame, "ingest_log")
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S%f")
        path = (partition_dir(self.root, "ingest_log", campaign_id)
                / f"part-{stamp}-{uuid.uuid4().hex[:8]}.parquet")
        return atomic_write_parquet(arrow, path, **parquet_options(arrow.schema))


def _dtype_name(values: np.ndarray) -> str:
    kind = values.dtype
    for name in ("float64", "float32", "int64", "int32", "int16", "uint8", "bool"):
        if kind == np.dtype(name):
            return name
    raise WarehouseError(f"derived channels must be numeric, found dtype {kind}")
