"""What a warehouse holds, for a person: every table's columns with their units and labels,
its size, and what the last nightly did.

:func:`describe_columns` is behind :meth:`Warehouse.describe
<brake_campaign.warehouse.reader.Warehouse.describe>`: the registry's columns
(``data_schema/tables.toml``, the channels of ``data_schema/channels.toml``) joined with what
the files store (a column the registry does not know keeps the unit of its field metadata).
:func:`table_sizes` and :func:`last_night` feed the warehouse's notebook display.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from brake_campaign.core import schema
from brake_campaign.errors import WarehouseError, describe
from brake_campaign.warehouse.layout import TABLES

#: the columns of :func:`describe_columns`' frame
DESCRIBE_COLUMNS: tuple[str, ...] = ("column", "label", "unit", "dtype", "description")

#: tables read with the registry's nullable pandas dtypes (the per-run ones keep NumPy's)
FRAME_TABLES: tuple[str, ...] = ("runs", "events", "ingest_log", "campaign_qc")


def _stored_dtype(field: pa.Field) -> str:
    """The pandas dtype a stored field reads as (:func:`~brake_campaign.warehouse.reader
    .frame_of` for the tables, NumPy's for signals and derived channels)."""
    typ = field.type
    if pa.types.is_dictionary(typ):
        return "category"
    if pa.types.is_integer(typ):
        return "Int64"
    if pa.types.is_boolean(typ):
        return "boolean"
    if pa.types.is_string(typ) or pa.types.is_large_string(typ):
        return "str"
    if pa.types.is_date(typ):
        return "datetime64[ms]"
    if pa.types.is_timestamp(typ):
        return f"datetime64[{typ.unit}{', ' + typ.tz if typ.tz else ''}]"
    return _numpy_dtype(field)


def _numpy_dtype(field: pa.Field) -> str:
    try:
        return np.dtype(field.type.to_pandas_dtype()).name
    except (NotImplementedError, TypeError):
        return str(field.type)


def _field_text(field: pa.Field, key: bytes) -> str:
    return (field.metadata or {}).get(key, b"").decode("utf-8", "replace")


def _registry_rows(table: str) -> list[dict[str, str]]:
    if table == "signals":
        time = schema.table_columns("signals")["time_s"]
        rows = [{"column": time.name, "unit": time.unit, "dtype": time.dtype,
                 "description": time.description}]
        rows += [{"column": c.name, "unit": c.unit, "dtype": c.dtype,
                  "description": c.description} for c in schema.channels().values()]
        return rows
    return [{"column": c.name, "unit": c.unit,
             "dtype": str(c.pandas_dtype) if table in FRAME_TABLES else c.dtype,
             "description": c.description} for c in schema.table_columns(table).values()]


def describe_columns(table: str, stored: pa.Schema | None = None) -> pd.DataFrame:
    """Column, label, unit, pandas dtype and description of every column of ``table``.

    Parameters
    ----------
    table : {"runs", "events", "ingest_log", "campaign_qc", "signals", "derived"}
        A warehouse table.
    stored : pyarrow.Schema, optional
        What a file of that table stores: then exactly its columns, in its order, the
        registry's words where it knows them and the field metadata's unit where not. Without
        it, every column of the registry (for ``signals``, every canonical channel).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`DESCRIBE_COLUMNS`; ``unit`` as the registry writes it (``"m/s^2"``,
        ``"1"`` for a number without a unit, ``""`` for none), ``label`` the words the report
        uses (:func:`brake_campaign.core.schema.label`).

    Raises
    ------
    WarehouseError
        Not a table of the warehouse.
    """
    if table not in TABLES:
        raise WarehouseError(describe(f"no table {table!r} in a warehouse",
                                      expected=", ".join(TABLES), found=repr(table)))
    known = {row["column"]: row for row in _registry_rows(table)}
    if stored is None:
        rows = list(known.values())
    else:
        rows = []
        for field in stored:
            row = dict(known.get(field.name) or {
                "column": field.name, "unit": _field_text(field, b"unit"),
                "description": _field_text(field, b"description")})
            row["dtype"] = (_stored_dtype(field) if table in FRAME_TABLES
                            else _numpy_dtype(field))
            if field.metadata and b"unit" in field.metadata and field.name in known:
                row["unit"] = _field_text(field, b"unit")
            rows.append(row)
    frame = pd.DataFrame(rows, columns=[c for c in DESCRIBE_COLUMNS if c != "label"])
    frame.insert(1, "label", [schema.label(c, table) for c in frame["column"]])
    return frame


def union_schema(paths: list[Path]) -> pa.Schema | None:
    """The fields of every file in ``paths`` (a table's partitions), first seen first; None
    without a file. A file that cannot be read is left out here (reading it names it)."""
    fields: dict[str, pa.Field] = {}
    for path in paths:
        try:
            sch = pq.read_schema(path)
        except (pa.ArrowException, OSError):
            continue
        for field in sch:
            fields.setdefault(field.name, field)
    return pa.schema(list(fields.values())) if fields else None


def table_sizes(root: Path) -> pd.DataFrame:
    """Files and bytes of every table below the warehouse ``root`` (``table, files,
    size_bytes``)."""
    rows = []
    for table in TABLES:
        files = list((root / table).glob("**/*.parquet")) if (root / table).is_dir() else []
        rows.append({"table": table, "files": len(files),
                     "size_bytes": sum(f.stat().st_size for f in files)})
    return pd.DataFrame(rows)


#: the nightly's summary of its last night, below the warehouse root
LAST_SUMMARY = Path("_nightly") / "last-summary.json"


def last_night(root: Path) -> dict[str, object] | None:
    """What the last nightly over the warehouse ``root`` did (its ``last-summary.json``):
    ``nightly_id``, ``finished_utc``, ``duration_s``, ``exit_status`` and ``counts``; None
    where no nightly ran (or its summary cannot be read)."""
    try:
        data = json.loads((root / LAST_SUMMARY).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict):
        return None
    return {key: data.get(key) for key in ("nightly_id", "finished_utc", "duration_s",
                                           "exit_status", "counts", "error")}
