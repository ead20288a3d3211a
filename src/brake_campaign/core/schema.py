"""The canonical registries of ``data_schema/``, loaded once, and the Arrow schemas from them.

``data_schema/channels.toml`` names every canonical channel with its unit, dtype, valid range
and instrument; ``data_schema/nuisance.toml`` classifies the Table 2.1 parameters;
``data_schema/tables.toml`` fixes the warehouse tables, ``data_schema/events.toml`` the kinds of
event rows with the unit of each one's value, and ``data_schema/labels.toml`` the words a
reader sees for a column and a unit. Nothing else defines them.

A column's registry dtype is also its type in Parquet, and what pandas, DuckDB and Polars read
(:data:`DTYPES`): a closed set is a ``category`` (an Arrow dictionary of strings), a calendar
day a ``date``, a time of day a UTC ``timestamp``, a count an ``int64`` (nullable ``Int64`` in
pandas), a flag a ``bool`` (nullable ``boolean`` in pandas).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from typing import Literal, NamedTuple

import pandas as pd
import pyarrow as pa

from brake_campaign.core.resources import resource_dir
from brake_campaign.errors import ConfigError

TimeClass = Literal["short", "medium", "long"]
ControlClass = Literal["controllable", "measurable", "neither"]


@dataclass(frozen=True)
class ChannelSpec:
    """One canonical channel: ``name`` carries its unit (``speed_correvit_mps``)."""

    name: str
    unit: str
    dtype: str
    valid_range: tuple[float, float]
    instrument: str
    description: str


@dataclass(frozen=True)
class NuisanceSpec:
    """One Table 2.1 parameter with its classification."""

    key: str
    label: str
    column: str
    unit: str
    time_class: TimeClass
    control_class: ControlClass
    kind: Literal["numeric", "categorical"]
    source: str
    covariate: bool
    held_constant: str


@dataclass(frozen=True)
class ColumnSpec:
    """One column of a warehouse table: name (with its unit), dtype, unit, description and the step
    that writes it."""

    name: str
    dtype: str
    unit: str
    description: str
    step: str = ""  # the pipeline step that writes it ("process", ...), "" for ingestion
    #: a ``category``'s values, in their order; None: the values the table holds, sorted
    categories: tuple[str, ...] | None = None
    #: whether a ``category``'s order means something (``ok < warn < fail``)
    ordered: bool = False

    @property
    def arrow_type(self) -> pa.DataType:
        """The column's Arrow (and Parquet) type."""
        return arrow_type(self.dtype, ordered=self.ordered)

    @property
    def pandas_dtype(self) -> str | pd.CategoricalDtype:
        """The dtype :class:`~brake_campaign.warehouse.Warehouse` reads it as."""
        if self.dtype == "category":
            return pd.CategoricalDtype(list(self.categories) if self.categories is not None
                                       else None, ordered=self.ordered)
        return DTYPES[self.dtype].pandas


@cache
def _load_toml(name: str) -> dict:
    """A schema file, parsed once per process: ``tables.toml`` (107 kB, about 17 ms of CPU
    for tomllib) is read by :func:`tables` and by :func:`table_columns` for every table.
    Callers only read it; each builds objects of its own."""
    path = resource_dir("data_schema") / name
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise ConfigError(f"{path}: cannot read schema file: {err}") from err


@cache
def channels() -> dict[str, ChannelSpec]:
    """The canonical channel registry, by name."""
    out = {}
    for name, row in _load_toml("channels.toml").items():
        lo, hi = row["range"]
        out[name] = ChannelSpec(
            name=name,
            unit=row["unit"],
            dtype=row["dtype"],
            valid_range=(float(lo), float(hi)),
            instrument=row["instrument"],
            description=row["description"],
        )
    return out


@cache
def nuisance_parameters() -> dict[str, NuisanceSpec]:
    """The Table 2.1 registry, by key."""
    out = {}
    for key, row in _load_toml("nuisance.toml").items():
        out[key] = NuisanceSpec(key=key, **row)
    return out


@cache
def table_columns(table: str) -> dict[str, ColumnSpec]:
    """The columns of a warehouse table (``runs``, ``signals``, ``ingest_log`` ...).

    Parameters
    ----------
    table : str
        A table of ``data_schema/tables.toml``.

    Returns
    -------
    dict of str to ColumnSpec
        Column name -> dtype, unit (``""`` where none, ``"1"`` dimensionless), description
        and the pipeline step that writes it, in the file's order.

    Raises
    ------
    ConfigError
        No such table.
    """
    tables = _load_toml("tables.toml")
    if table not in tables:
        raise ConfigError(f"unknown warehouse table {table!r}; known: {sorted(tables)}")
    return {name: _column_spec(table, name, row) for name, row in tables[table].items()}


def _column_spec(table: str, name: str, row: dict) -> ColumnSpec:
    categories = row.get("categories")
    if categories == "events.toml":  # the kinds of event rows, in that file's order
        categories = list(event_kinds())
    if row["dtype"] != "category" and categories is not None:
        raise ConfigError(f"data_schema/tables.toml [{table}.{name}]: categories given for "
                          f"dtype {row['dtype']!r}; only a category has them")
    arrow_type(row["dtype"])  # a known dtype
    return ColumnSpec(name=name, dtype=row["dtype"], unit=row["unit"],
                      description=row["description"], step=row.get("step", ""),
                      categories=None if categories is None else tuple(categories),
                      ordered=bool(row.get("ordered", False)))


@cache
def tables() -> tuple[str, ...]:
    """The warehouse tables of ``data_schema/tables.toml``, in its order."""
    return tuple(_load_toml("tables.toml"))


class EventKind(NamedTuple):
    """One kind of event row: what it marks, what its ``value`` is and that value's unit."""

    kind: str
    description: str
    value: str
    unit: str


@cache
def event_kinds() -> dict[str, EventKind]:
    """The kinds of the events table (``data_schema/events.toml``), by name, in its order."""
    return {kind: EventKind(kind, row["description"], row["value"], row["unit"])
            for kind, row in _load_toml("events.toml").items()}


class Dtype(NamedTuple):
    """A registry dtype: its Arrow type and the pandas dtype the warehouse reads it as."""

    arrow: pa.DataType
    pandas: str


#: registry dtype -> Arrow (Parquet) type and pandas dtype. DuckDB reads the same Parquet as
#: DOUBLE, FLOAT, BIGINT, ..., BOOLEAN, VARCHAR (a category too), DATE and TIMESTAMP WITH
#: TIME ZONE; Polars as Float64, ..., Boolean, String, Categorical, Date and Datetime(UTC).
DTYPES: dict[str, Dtype] = {
    "float64": Dtype(pa.float64(), "float64"),
    "float32": Dtype(pa.float32(), "float32"),
    "int64": Dtype(pa.int64(), "Int64"),
    "int32": Dtype(pa.int32(), "Int32"),
    "int16": Dtype(pa.int16(), "Int16"),
    "uint8": Dtype(pa.uint8(), "UInt8"),
    "bool": Dtype(pa.bool_(), "boolean"),
    "string": Dtype(pa.string(), "str"),
    "category": Dtype(pa.dictionary(pa.int32(), pa.string()), "category"),
    "date": Dtype(pa.date32(), "datetime64[ms]"),
    "timestamp[us, tz=UTC]": Dtype(pa.timestamp("us", tz="UTC"), "datetime64[us, UTC]"),
}


def arrow_type(dtype: str, *, ordered: bool = False) -> pa.DataType:
    """Arrow type of a registry dtype string (``ordered``: of a ``category``)."""
    try:
        typ = DTYPES[dtype].arrow
    except KeyError:
        raise ConfigError(
            f"unknown dtype {dtype!r} in data_schema; known: {sorted(DTYPES)}"
        ) from None
    return pa.dictionary(pa.int32(), pa.string(), ordered=True) if ordered else typ


def arrow_field(name: str, dtype: str, unit: str, description: str = "", *,
                ordered: bool = False) -> pa.Field:
    """An Arrow field whose metadata repeats the unit (and the description)."""
    meta = {b"unit": unit.encode(), b"description": description.encode()}
    return pa.field(name, arrow_type(dtype, ordered=ordered), nullable=True, metadata=meta)


def column_field(spec: ColumnSpec) -> pa.Field:
    """The Arrow field of a registry column, its unit and description in the metadata."""
    return arrow_field(spec.name, spec.dtype, spec.unit, spec.description, ordered=spec.ordered)


def table_schema(table: str) -> pa.Schema:
    """Arrow schema of a warehouse table, fields in registry order, units in the metadata."""
    return pa.schema([column_field(c) for c in table_columns(table).values()])


def signals_schema(channel_names: list[str]) -> pa.Schema:
    """Arrow schema of a run's signals table: ``time_s`` then the named canonical channels."""
    reg = channels()
    time = table_columns("signals")["time_s"]
    fields = [arrow_field(time.name, time.dtype, time.unit, time.description)]
    for name in channel_names:
        spec = reg[name]
        fields.append(arrow_field(name, spec.dtype, spec.unit, spec.description))
    return pa.schema(fields)


@cache
def _labels() -> tuple[dict[str, str], dict[str, str]]:
    data = _load_toml("labels.toml")
    return dict(data.get("columns", {})), dict(data.get("units", {}))


def unit_text(unit: str) -> str:
    """A registry unit as a reader writes it (``m^2/s`` -> ``m²/s``, ``degC`` -> ``°C``,
    ``"1"`` -> ``""``), after ``data_schema/labels.toml``."""
    unit = (unit or "").strip()
    units = _labels()[1]
    if unit in units:
        return units[unit]
    return unit.replace("^2", "²").replace("^3", "³").replace("degC", "°C")


def label(column: str, table: str = "runs") -> str:
    """The short human label of a warehouse column.

    ``data_schema/labels.toml`` first (the labels the report shows), then the Table 2.1 label
    of ``data_schema/nuisance.toml``, then the column's registry description, else its name.

    Parameters
    ----------
    column : str
        A column of ``table`` (``"braking_distance_corrected_m"``) or a canonical channel.
    table : str
        The warehouse table (``runs``, ``events``, ``ingest_log``, ``signals``, ``derived``).

    Returns
    -------
    str
        E.g. ``"Corrected braking distance"``.
    """
    own = _labels()[0].get(column)
    if own:
        return own
    if table == "runs":
        for spec in nuisance_parameters().values():
            if spec.column == column:
                return spec.label
    if table == "signals" and column in channels():
        return channels()[column].description
    try:
        known = table_columns(table)
    except ConfigError:
        return column
    return known[column].description if column in known else column


def header(column: str, unit: str, table: str = "runs") -> str:
    """``"Label [unit]"`` of a column for an axis or a table header; no brackets without a
    unit (:func:`label`, :func:`unit_text`)."""
    text = unit_text(unit)
    return f"{label(column, table)} [{text}]" if text else label(column, table)
