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
    """Return ``value`` if it is a safe campaign or run id, else raise naming it.

    Parameters
    ----------
    value : str
        The id: ``[A-Za-z0-9][A-Za-z0-9_.-]{0,63}`` without ``..`` (it becomes a folder name).
    what : str
        What the id is (``"run id"``, ``"campaign id"``), for the message.

    Returns
    -------
    str
        ``value`` unchanged.

    Raises
    ------
    WarehouseError
        ``value`` is not a string or not a safe id.
    """
    if not isinstance(value, str) or not _ID_RE.match(value) or ".." in value:
        raise WarehouseError(
            describe(f"{what} {value!r} is not a valid id",
                     expected="[A-Za-z0-9][A-Za-z0-9_.-]{0,63} without '..'")
        )
    return value


def partition_dir(root: str | PathLike[str], table: str, campaign_id: str,
                  run_id: str | None = None) -> Path:
    """A table's Hive partition folder below the warehouse ``root``:
    ``<table>/campaign_id=<id>`` (and ``/run_id=<id>`` for a per-run table), the ids checked
    (:func:`check_id`)."""
    path = Path(root) / table / f"campaign_id={check_id(campaign_id, 'campaign id')}"
    return path if run_id is None else path / f"run_id={check_id(run_id, 'run id')}"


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
            Column -> unit, written to the field metadata (``""`` where absent).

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
        """Drop a run's signals and derived channels (a run that fails must keep no stale data).

        Parameters
        ----------
        campaign_id, run_id : str
            The campaign and the run; files that do not exist are no error.
        """
        remove_file(self.signals_path(campaign_id, run_id))
        remove_file(self.derived_path(campaign_id, run_id))

    def write_table(self, table: str, campaign_id: str, frame: pd.DataFrame) -> Path:
        """Replace a campaign's partition of ``runs`` or ``events`` with ``frame``.

        Parameters
        ----------
        table : {"runs", "events"}
            The table. ``runs`` gets the registry's dtypes and units
            (``data_schema/tables.toml``), registry columns absent from ``frame`` as nulls.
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
        if table not in ("runs", "events"):
            raise WarehouseError(f"write_table writes runs or events, not {table!r}")
        arrow = table_from_frame(frame, table) if table == "runs" else _plain_table(frame)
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


def _plain_table(frame: pd.DataFrame) -> pa.Table:
    return pa.Table.from_pandas(frame.reset_index(drop=True), preserve_index=False)


@dataclass
class Warehouse:
    """Read access to a warehouse for ad-hoc exploration in pandas.

    Made by :func:`open_warehouse`. Every property and method reads the files afresh, so a
    notebook sees what a nightly wrote since. Tables of every campaign come back with a
    ``campaign_id`` column (the Hive partition); a run's signals and derived channels are
    indexed by ``time_s`` [s since the Autobox recording start].

    Attributes
    ----------
    root : Path
        The warehouse folder.

    See Also
    --------
    open_warehouse : open a warehouse folder, checking that it exists.

    Examples
    --------
    >>> wh = open_warehouse("demo/warehouse")                    # doctest: +SKIP
    >>> wh.runs.groupby("strategy")["braking_distance_corrected_m"].mean()  # doctest: +SKIP
    >>> wh.signals("r001", ["speed_correvit_mps"]).plot()       # doctest: +SKIP
    """

    root: Path

    @property
    def campaigns(self) -> list[str]:
        """Campaign ids that have a runs table, sorted (list of str)."""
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
        """One row per run of every campaign (pandas.DataFrame).

        The run sheet, the weather at the run start, file hashes, the rim's clock alignment,
        every metric of the processing and the ingest, process and QC status; columns and
        units as in ``data_schema/tables.toml``, with the unit in every name
        (``braking_distance_corrected_m`` [m], ``mfdd_mps2`` [m/s^2]). Empty (a lone
        ``campaign_id`` column) when the warehouse has no runs table.
        """
        return self._read_partitioned("runs", None)

    def runs_of(self, campaign_id: str) -> pd.DataFrame:
        """The runs table of one campaign.

        Parameters
        ----------
        campaign_id : str
            The campaign (one of :attr:`campaigns`).

        Returns
        -------
        pandas.DataFrame
            One row per run, the columns of :attr:`runs`; empty when the campaign has no
            runs table.
        """
        return self._read_partitioned("runs", campaign_id)

    @property
    def events(self) -> pd.DataFrame:
        """One row per detected event of every processed run (pandas.DataFrame).

        Columns ``campaign_id``, ``run_id``, ``kind`` (reflector edges, pressure rise,
        deceleration onset, first ABS release per wheel, standstill, ...: see
        :data:`brake_campaign.process.columns.EVENT_KINDS`), ``time_s`` [s since the
        Autobox recording start] and ``value``, whose unit depends on the kind (the edge
        uncertainty [s] of a reflector edge, the braking distance [m] at standstill, ...).
        """
        return self._read_partitioned("events", None)

    def events_of(self, campaign_id: str) -> pd.DataFrame:
        return self._read_partitioned("events", campaign_id)

    @property
    def ingest_log(self) -> pd.DataFrame:
        """One row per run, pipeline step and attempt, of every campaign (pandas.DataFrame).

        Columns ``campaign_id``, ``run_id``, ``time_utc`` (when the attempt ended),
        ``step`` (``ingest``, ``process``, ...), ``status`` (``ok`` or ``failed``),
        ``duration_s`` [s], ``error`` and ``file`` (relative to the campaign folder): every
        attempt is kept, so a run retried by the nightly shows each try.
        """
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

        Parameters
        ----------
        run_id : str
            The run.
        channels : list of str, optional
            Canonical channels to read (``data_schema/channels.toml``); default all the run
            has. Reading only some is much faster: Parquet reads columns separately.
        campaign_id : str, optional
            Needed only where the same run id exists in several campaigns.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``time_s`` [s since the Autobox recording start]; one column per
            channel in its canonical unit (the unit is in the name, e.g.
            ``speed_correvit_mps`` [m/s], ``fz_rim_fl_n`` [N]; :meth:`units` gives them).

        Raises
        ------
        WarehouseError
            No such run, the run id exists in several campaigns, or a channel is not stored.
        """
        return self._read_run_table("signals", run_id, channels, campaign_id)

    def derived(self, run_id: str, channels: list[str] | None = None, *,
                campaign_id: str | None = None) -> pd.DataFrame:
        """A run's processed channels (calibrated speed, slip, p_ABS, contact-patch load, ...).

        Parameters
        ----------
        run_id : str
            The run; it must have been processed.
        channels : list of str, optional
            Derived channels to read (e.g. ``speed_calibrated_mps`` [m/s], ``slip_fl`` [1],
            ``p_abs_fl`` [1]: +1 pressure build, 0 hold, -1 release, ``fz_contact_fl_n``
            [N]); default all.
        campaign_id : str, optional
            Needed only where the same run id exists in several campaigns.

        Returns
        -------
        pandas.DataFrame
            Indexed by ``time_s`` [s since the Autobox recording start], on the same grid as
            :meth:`signals`; units in the field metadata (``units(run_id, table="derived")``).

        Raises
        ------
        WarehouseError
            No derived channels for this run, or a channel is not stored.
        """
        return self._read_run_table("derived", run_id, channels, campaign_id)

    def units(self, run_id: str, *, campaign_id: str | None = None,
              table: str = "signals") -> dict[str, str]:
        """Unit of every column of a run's ``signals`` or ``derived`` table (field metadata).

        Parameters
        ----------
        run_id : str
            The run.
        campaign_id : str, optional
            Needed only where the same run id exists in several campaigns.
        table : {"signals", "derived"}
            Which of the run's tables.

        Returns
        -------
        dict of str to str
            Column -> unit as stored in the Arrow field metadata (``"m/s"``, ``"N"``, ``"1"``
            for a dimensionless number, ``""`` where none is stored).
        """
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
    """Open a warehouse folder for reading in pandas.

    Parameters
    ----------
    path : path-like
        The warehouse folder, as given to ``brake-campaign process --warehouse`` or
        ``nightly --warehouse``.

    Returns
    -------
    Warehouse
        ``.campaigns``, ``.runs``, ``.runs_of(campaign_id)``, ``.events``, ``.ingest_log``,
        ``.signals(run_id)``, ``.derived(run_id)``, ``.units(run_id)``; every one reads
        the files afresh.

    Raises
    ------
    WarehouseError
        ``path`` is not a folder.

    Examples
    --------
    A two-run example campaign, ingested and processed into a warehouse:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from brake_campaign.pipeline.campaign import run_campaign
    >>> from brake_campaign.synthetic.example_campaign import write_example_campaign
    >>> tmp = Path(tempfile.mkdtemp())
    >>> folder, truth = write_example_campaign(tmp, n_runs=2, duration_s=8.0)
    >>> _ = run_campaign(folder, tmp / "warehouse")

    >>> wh = open_warehouse(tmp / "warehouse")
    >>> wh.campaigns
    ['example_campaign']
    >>> wh.runs[["run_id", "strategy", "process_status"]]
      run_id strategy process_status
    0   r001     hard             ok
    1   r002     soft             ok
    >>> sig = wh.signals("r001", ["speed_correvit_mps"])
    >>> sig.index.name, len(sig), wh.units("r001")["speed_correvit_mps"]
    ('time_s', 16000, 'm/s')
    """
    root = Path(path)
    if not root.is_dir():
        raise WarehouseError(describe("a file, not a warehouse folder" if root.exists()
                                      else "no such warehouse folder", file=root))
    return Warehouse(root)
