"""The warehouse's reader for pandas (:func:`open_warehouse`), and the check of a part file.

Every table of every campaign reads as one frame with a ``campaign_id`` column; a run's
signals and derived channels are indexed by ``time_s``. A part file that cannot be read (cut
short, corrupt) raises :class:`~brake_campaign.errors.WarehouseError` naming it.

The runs, events and ingest-log tables come back in the registry's pandas dtypes
(:data:`brake_campaign.core.schema.DTYPES`): categoricals for closed sets (the categories of
``data_schema/tables.toml``, or the values every campaign holds, sorted), ``datetime64`` for
``test_day``, tz-aware UTC timestamps, nullable ``Int64`` counts and ``boolean`` flags; a file
written before a column got its dtype is read into it all the same. Signals and derived
channels keep their stored NumPy dtypes (float32, uint8 bits: they have no missing values).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from brake_campaign.core import schema
from brake_campaign.core.display import html_block, size_text
from brake_campaign.errors import (
    ConfigError,
    WarehouseError,
    describe,
    did_you_mean,
    os_error_text,
)
from brake_campaign.warehouse.catalog import describe_columns, last_night, table_sizes, union_schema
from brake_campaign.warehouse.layout import check_id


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
                df = frame_of(read_part(f))
            except WarehouseError as err:
                unreadable.append(str(err))
                continue
            df.insert(0, "campaign_id", cid)
            frames.append(df)
        if not frames:
            return pd.DataFrame({"campaign_id": pd.Series(dtype="str")}), unreadable
        frames = [f for f in frames if not f.empty] or frames[:1]
        return conform(pd.concat(frames, ignore_index=True), table), unreadable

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

    def campaign_runs(self, campaign_id: str) -> pd.DataFrame:
        """The runs table of a campaign that must have one (a report's or an export's).

        Parameters
        ----------
        campaign_id : str
            The campaign (one of :attr:`campaigns`).

        Returns
        -------
        pandas.DataFrame
            As :meth:`runs_of`, never empty.

        Raises
        ------
        WarehouseError
            The campaign has no runs table: the message names the warehouse, the campaigns
            it holds and the nearest id.
        """
        runs = self.runs_of(campaign_id)
        if runs.empty:
            known = self.campaigns
            raise WarehouseError(describe(
                f"campaign {campaign_id!r} has no runs table{did_you_mean(campaign_id, known)}",
                file=self.root, expected=f"one of {known}", found=repr(campaign_id)))
        return runs

    @property
    def events(self) -> pd.DataFrame:
        """One row per detected event of every processed run (pandas.DataFrame).

        Columns ``campaign_id``, ``run_id``, ``kind`` (a categorical: reflector edges,
        pressure rise, deceleration onset, first ABS release per wheel, standstill, ...: see
        ``data_schema/events.toml``), ``time_s`` [s since the Autobox recording start],
        ``value``, whose unit depends on the kind (the edge uncertainty [s] of a reflector
        edge, the braking distance [m] at standstill, ...), and ``value_unit``, that unit.
        """
        return self._read_partitioned("events", None)

    def events_of(self, campaign_id: str) -> pd.DataFrame:
        """The events table of one campaign.

        Parameters
        ----------
        campaign_id : str
            The campaign (one of :attr:`campaigns`).

        Returns
        -------
        pandas.DataFrame
            One row per detected event of the campaign's processed runs, the columns of
            :attr:`events` (``value_unit`` is the unit of ``value``, by ``kind``); empty
            when the campaign has no events table.
        """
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

    @property
    def campaign_qc(self) -> pd.DataFrame:
        """One row per campaign-level QC finding of every campaign (pandas.DataFrame).

        Columns ``campaign_id``, ``code`` (what the finding is about:
        :data:`brake_campaign.process.campaign_qc.FINDING_CODES`), ``severity`` and
        ``finding`` (what was seen, the cause it suggests, what the processing did); a
        campaign without findings has no rows.
        """
        return self._read_partitioned("campaign_qc", None)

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

    def describe(self, table: str = "runs", run_id: str | None = None, *,
                 campaign_id: str | None = None) -> pd.DataFrame:
        """Every column of a table with its label, unit, dtype and description.

        Parameters
        ----------
        table : {"runs", "events", "ingest_log", "campaign_qc", "signals", "derived"}
            The table.
        run_id : str, optional
            For ``signals`` and ``derived``: the columns that run's file stores (its units
            from the field metadata). Without it, the registry's: every canonical channel
            for ``signals``.
        campaign_id : str, optional
            For ``runs``, ``events``, ``ingest_log`` and ``campaign_qc``: that campaign's
            files only; with a
            ``run_id``, needed only where the run id exists in several campaigns.

        Returns
        -------
        pandas.DataFrame
            ``column``, ``label`` (the words the report uses: ``"Corrected braking
            distance"``), ``unit`` (``"m"``, ``"m/s^2"``, ``"1"`` for a number without a
            unit, ``""`` for none), ``dtype`` (the pandas dtype the column reads as) and
            ``description``. For the tables, the registry's columns and any further column
            the files store; for a run's file, exactly its columns.

        Raises
        ------
        WarehouseError
            Not a table of the warehouse, or no such run.

        Examples
        --------
        >>> wh = open_warehouse("demo/warehouse")                            # doctest: +SKIP
        >>> wh.describe("runs").set_index("column").loc["mfdd_mps2", "unit"]  # doctest: +SKIP
        'm/s^2'
        """
        if table in ("signals", "derived"):
            if run_id is None:
                return describe_columns(table)
            path = self._run_file(table, run_id, campaign_id)
            try:
                stored = pq.read_schema(path)
            except (pa.ArrowException, OSError) as err:
                raise unreadable_error(path, err, run_id=run_id) from err
            return describe_columns(table, stored)
        frame = describe_columns(table)
        files = [f for _, f in self._partition_files(table, campaign_id)]
        stored = union_schema(files)
        if stored is None:
            return frame
        extra = [f for f in stored if f.name not in set(frame["column"])]
        if not extra:
            return frame
        return pd.concat([frame, describe_columns(table, pa.schema(extra))],
                         ignore_index=True)

    def _repr_html_(self) -> str:
        """The warehouse in a notebook: its campaigns with their runs and QC, the size of
        every table and what the last nightly did."""
        runs, unreadable = self.read_parts("runs")
        facts: dict[str, object] = {"folder": str(self.root),
                                    "campaigns": len(self.campaigns), "runs": len(runs)}
        night = last_night(self.root)
        if night is None:
            facts["last nightly"] = "none"
        else:
            code = night.get("exit_status")
            status = {0: "all done", 1: "some runs or steps failed",
                      2: "stopped early"}.get(code if isinstance(code, int) else -1, "unknown")
            counts = night.get("counts")
            counted = ", ".join(f"{k} {v}" for k, v in counts.items()) \
                if isinstance(counts, dict) else ""
            facts["last nightly"] = (
                f"{night.get('nightly_id') or '?'}, finished {night.get('finished_utc') or '?'}"
                f": {status} (exit {code}); {counted}")
        sizes = table_sizes(self.root)
        facts["size"] = size_text(int(sizes["size_bytes"].sum()))
        tables = [("Campaigns", campaign_overview(runs)),
                  ("Tables", sizes.assign(size=[size_text(int(b)) for b in sizes["size_bytes"]])
                   .drop(columns="size_bytes"))]
        return html_block(f"Warehouse {self.root.name}", facts, tables, notes=unreadable)


#: Arrow type -> the nullable pandas dtype a table's column reads as (not signals: no NAs there)
_NULLABLE: dict[pa.DataType, object] = {
    **{t: pd.Int64Dtype() for t in (pa.int64(), pa.int32(), pa.int16(), pa.int8(), pa.uint32(),
                                    pa.uint16(), pa.uint8())},
    pa.bool_(): pd.BooleanDtype(),
}


def frame_of(table: pa.Table) -> pd.DataFrame:
    """A part file's Arrow table as pandas: integers as ``Int64``, flags as ``boolean``, dates
    as ``datetime64``, dictionaries as categoricals (the Arrow types of
    :data:`brake_campaign.core.schema.DTYPES`)."""
    return table.to_pandas(date_as_object=False, types_mapper=_NULLABLE.get)


def conform(frame: pd.DataFrame, table: str) -> pd.DataFrame:
    """``frame``'s registry columns in their pandas dtypes (see the module docs).

    A category without fixed categories gets the values of ``frame``, sorted, so that the
    campaigns of one frame share them. A column that does not convert (a file that predates
    its dtype and holds something else) is left as it was.
    """
    try:
        known = schema.table_columns(table)
    except ConfigError:
        return frame
    for name, spec in known.items():
        if name not in frame.columns:
            continue
        col = frame[name]
        want = spec.pandas_dtype
        try:
            if spec.dtype == "category":
                if spec.categories is None:
                    text = col.astype(object).where(col.notna(), None)
                    text = text.where(text != "", None)
                    want = pd.CategoricalDtype(sorted({str(v) for v in text.dropna()}),
                                               ordered=spec.ordered)
                    frame[name] = text.astype(want)
                elif col.dtype != want:
                    text = col.astype(object).where(col.notna() & (col != ""), None)
                    if set(text.dropna()) <= set(spec.categories):
                        frame[name] = text.astype(want)
            elif str(col.dtype) != str(want):
                frame[name] = (pd.to_datetime(col).astype(want) if spec.dtype == "date"
                               else col.astype(want))
        except (TypeError, ValueError):
            continue
    return frame


def campaign_overview(runs: pd.DataFrame) -> pd.DataFrame:
    """Per campaign: runs, test days, strategies, runs processed and runs per QC status."""
    rows = []
    if "run_id" not in runs.columns:
        return pd.DataFrame(columns=["campaign_id", "runs"])
    for cid, frame in runs.groupby("campaign_id", sort=True, observed=True):
        row: dict[str, object] = {"campaign_id": cid, "runs": len(frame)}
        if "test_day" in frame:
            row["test days"] = int(frame["test_day"].nunique())
        if "strategy" in frame:
            row["strategies"] = ", ".join(sorted(str(s) for s in frame["strategy"].dropna()
                                                 .unique()))
        if "process_status" in frame:
            row["processed"] = int((frame["process_status"] == "ok").sum())
        if "qc_status" in frame:
            for status in ("ok", "warn", "fail"):
                row[f"QC {status}"] = int((frame["qc_status"] == status).sum())
        rows.append(row)
    return pd.DataFrame(rows)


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
