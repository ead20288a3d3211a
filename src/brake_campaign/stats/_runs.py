"""Which runs of a runs table are compared, which are not and why; units and labels of columns.

A run is compared when the engineer kept it on the track (``valid``), it was not aborted
(``abort_reason`` empty), it was ingested and processed (``ingest_status`` / ``process_status``
``"ok"``), it did not fail the processing's quality checks (``qc_status`` not ``"fail"``; a
``"warn"`` is compared), where those columns exist, and it has a finite value of the response.
Every other run is listed with its reason, never dropped silently.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from brake_campaign.core import schema
from brake_campaign.errors import BrakeCampaignError, StatisticsError, describe, did_you_mean

#: what a braking achieved: the distance corrected to the nominal speed, VI and MFDD
OUTCOME_RESPONSES: tuple[str, ...] = (
    "braking_distance_corrected_m",
    "velocity_integral_corrected_m2ps",
    "mfdd_mps2",
)
#: why it moved (seed 2.4): s = phi v0^2 / a_mean, so a strategy shortens the distance by
#: raising the time-average of the braking force (a_mean up, helped by a higher friction
#: utilisation) or by moving braking force earlier (phi down); it acts through the wheel
#: loads, whose dynamics per band are compared per axle
LEVER_RESPONSES: tuple[str, ...] = (
    "deceleration_centroid_ratio",
    "mean_deceleration_onset_mps2",
    "mu_utilisation",
    *(f"fz_{axle}_std_{band}_n" for axle in ("front", "rear") for band in ("body", "abs", "hop")),
)
DEFAULT_RESPONSES: tuple[str, ...] = OUTCOME_RESPONSES + LEVER_RESPONSES

# what a response column means, where the runs registry does not say it
_RESPONSE_LABELS: dict[str, str] = {
    "braking_distance_corrected_m": "Braking distance corrected to the nominal speed",
    "braking_distance_m": "Braking distance as measured",
    "velocity_integral_m2ps": "Velocity integral VI (integral of the squared speed)",
    "velocity_integral_corrected_m2ps": "Velocity integral VI corrected to the nominal speed",
    "braking_distance_onset_m": "Braking distance from the brake onset (ISO 21994)",
    "mfdd_mps2": "Mean fully developed deceleration MFDD",
    "deceleration_centroid_ratio": "Deceleration centroid ratio phi = t_c / T from the brake "
                                   "onset (below 0.5: braking force early)",
    "mean_deceleration_onset_mps2": "Mean deceleration v_onset / T from the brake onset "
                                    "(time-average of the braking force over the mass)",
    "mu_utilisation": "Friction utilisation of the four wheels in the MFDD window",
    **{f"fz_{axle}_std_{band}_n": f"Wheel-load std {hz}, {axle} axle"
       for axle in ("front", "rear")
       for band, hz in (("body", "0.5-3 Hz"), ("abs", "3-8 Hz"), ("hop", "8-20 Hz"))},
}

# unit of a column from the suffix its name carries (longest suffixes first)
_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_m2ps", "m^2/s"),
    ("_mps2", "m/s^2"),
    ("_kgpm3", "kg/m^3"),
    ("_barps", "bar/s"),
    ("_degc", "degC"),
    ("_mps", "m/s"),
    ("_kmh", "km/h"),
    ("_bar", "bar"),
    ("_pct", "%"),
    ("_hpa", "hPa"),
    ("_deg", "deg"),
    ("_ppm", "ppm"),
    ("_s", "s"),
    ("_n", "N"),
    ("_m", "m"),
)

_STATUS_COLUMNS: tuple[str, ...] = ("ingest_status", "process_status")
_TRUE = {"true", "1", "yes", "y", "t"}
_FALSE = {"false", "0", "no", "n", "f"}


def column_unit(column: str) -> str:
    """Unit of a runs-table column: Table 2.1 registry, warehouse registry, or name suffix.

    Parameters
    ----------
    column : str
        A runs-table column, e.g. ``"braking_distance_corrected_m"``.

    Returns
    -------
    str
        E.g. ``"m"``; ``""`` where neither a registry nor the name's suffix says.
    """
    for spec in schema.nuisance_parameters().values():
        if spec.column == column:
            return spec.unit
    try:
        runs_columns = schema.table_columns("runs")
    except BrakeCampaignError:
        runs_columns = {}
    if column in runs_columns:
        return runs_columns[column].unit
    for suffix, unit in _UNIT_SUFFIXES:
        if column.endswith(suffix):
            return unit
    return ""


def column_label(column: str) -> str:
    """Human label of a runs-table column (Table 2.1 label, registry description, or the name).

    Parameters
    ----------
    column : str
        A runs-table column, e.g. ``"initial_speed_kmh"``.

    Returns
    -------
    str
        E.g. ``"Initial velocity v_x,0"``; the column name itself where no registry has it.
    """
    for spec in schema.nuisance_parameters().values():
        if spec.column == column:
            return spec.label
    if column in _RESPONSE_LABELS:
        return _RESPONSE_LABELS[column]
    try:
        runs_columns = schema.table_columns("runs")
    except BrakeCampaignError:
        runs_columns = {}
    if column in runs_columns:
        return runs_columns[column].description
    return column


def run_ids(runs: pd.DataFrame) -> pd.Series:
    """The run ids as strings: the ``run_id`` column, or the index where there is none."""
    if "run_id" in runs.columns:
        return runs["run_id"].astype(str)
    return pd.Series([str(i) for i in runs.index], index=runs.index, name="run_id")


def _as_bool(values: pd.Series, ids: pd.Series, column: str) -> pd.Series:
    if pd.api.types.is_bool_dtype(values.dtype) and not values.isna().any():
        return values.astype(bool)
    out = []
    for value, run in zip(values, ids, strict=True):
        if isinstance(value, bool | np.bool_):
            out.append(bool(value))
            continue
        text = "" if pd.isna(value) else str(value).strip().lower()
        if text.endswith(".0"):
            text = text[:-2]
        if text in _TRUE:
            out.append(True)
        elif text in _FALSE:
            out.append(False)
        else:
            raise StatisticsError(describe(
                f"cannot read column {column!r} as true/false", run_id=run,
                expected="True/False or 1/0", found=repr(value),
            ))
    return pd.Series(out, index=values.index, dtype=bool)


def _missing_value(value: object) -> bool:
    """None, NaN, pandas NA, or text that is empty after stripping."""
    if value is None or value is pd.NA:
        return True
    if isinstance(value, float) and np.isnan(value):
        return True
    return isinstance(value, str) and not value.strip()


def _is_empty_text(values: pd.Series) -> pd.Series:
    return values.isna() | (values.astype(str).str.strip() == "")


@dataclass(frozen=True)
class RunSelection:
    """The runs that are compared for one response, and the ones that are not.

    Attributes
    ----------
    compared : DataFrame
        Compared runs, fresh integer index, ``run_id`` and ``strategy`` as strings.
    excluded : DataFrame
        One row per run not compared: ``run_id, strategy, reason``.
    response : str
        The response column the selection was made for.
    """

    compared: pd.DataFrame
    excluded: pd.DataFrame
    response: str


def require_columns(runs: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    """Raise :class:`StatisticsError` naming every column of ``columns`` that ``runs`` lacks."""
    if not isinstance(runs, pd.DataFrame):
        raise StatisticsError(describe(
            f"{what} needs the runs table as a pandas DataFrame",
            expected="DataFrame", found=type(runs).__name__,
        ))
    for col in columns:
        if col not in runs.columns:
            raise StatisticsError(describe(
                f"runs table has no column {col!r}{did_you_mean(col, map(str, runs.columns))}",
                expected=f"a column {col!r} for {what}",
                found=f"columns {sorted(map(str, runs.columns))}",
            ))


def select_runs(runs: pd.DataFrame, response: str) -> RunSelection:
    """Split a runs table into the runs compared for ``response`` and the excluded ones.

    Parameters
    ----------
    runs : DataFrame
        Runs table with ``strategy`` and the response; ``valid``, ``abort_reason``,
        ``ingest_status``, ``process_status`` and ``qc_status`` are honoured where present.
    response : str
        Numeric response column, e.g. ``braking_distance_corrected_m`` [m].

    Returns
    -------
    RunSelection
    """
    require_columns(runs, ["strategy", response], "the comparison of strategies")
    ids = run_ids(runs)
    duplicated = ids[ids.duplicated()]
    if len(duplicated):
        raise StatisticsError(describe(
            "runs table holds the same run more than once", run_id=str(duplicated.iloc[0]),
            expected="one row per run", found=f"duplicated ids {sorted(set(duplicated))}",
        ))
    values = runs[response]
    if not (pd.api.types.is_numeric_dtype(values.dtype) or values.isna().all()):
        raise StatisticsError(describe(
            f"response column {response!r} is not numeric",
            expected="numbers", found=f"dtype {values.dtype}",
        ))
    values = pd.to_numeric(values, errors="coerce").astype(float)

    reasons: list[list[str]] = [[] for _ in range(len(runs))]

    def flag(mask: pd.Series, text: pd.Series | str) -> None:
        texts = text if isinstance(text, pd.Series) else pd.Series(text, index=runs.index)
        for pos in np.flatnonzero(mask.to_numpy()):
            reasons[pos].append(str(texts.iloc[pos]))

    strategy_missing = _is_empty_text(runs["strategy"])
    flag(strategy_missing, "no strategy named")
    if "valid" in runs.columns:
        flag(~_as_bool(runs["valid"], ids, "valid"), "discarded on the track (valid = False)")
    if "abort_reason" in runs.columns:
        reasons_text = ["" if _missing_value(v) else str(v).strip()
                        for v in runs["abort_reason"].tolist()]
        flag(pd.Series([bool(t) for t in reasons_text], index=runs.index),
             pd.Series([f"aborted: {t}" for t in reasons_text], index=runs.index))
    ingest_failed = np.zeros(len(runs), dtype=bool)
    for col in _STATUS_COLUMNS:
        if col not in runs.columns:
            continue
        errors = (runs[col.replace("_status", "_error")].tolist()
                  if col.replace("_status", "_error") in runs.columns else [None] * len(runs))
        bad, texts = [], []
        for pos, (value, error) in enumerate(zip(runs[col].tolist(), errors, strict=True)):
            status = "" if _missing_value(value) else str(value).strip()
            # a run that failed its ingestion was never processed: one reason is enough
            failed = status.lower() != "ok" and not (col == "process_status"
                                                     and ingest_failed[pos])
            bad.append(failed)
            detail = "" if _missing_value(error) else str(error).strip()
            texts.append(f"{col} = {status or 'missing'}" + (f" ({detail})" if detail else ""))
        bad_mask = pd.Series(bad, index=runs.index)
        if col == "ingest_status":
            ingest_failed = bad_mask.to_numpy()
        flag(bad_mask, pd.Series(texts, index=runs.index))
    if "qc_status" in runs.columns:
        qc_flags = (runs["qc_flags"].tolist() if "qc_flags" in runs.columns
                    else [None] * len(runs))
        qc_failed, texts = [], []
        for value, flags in zip(runs["qc_status"].tolist(), qc_flags, strict=True):
            qc_failed.append(not _missing_value(value) and str(value).strip().lower() == "fail")
            shown = "" if _missing_value(flags) else "; ".join(
                f.strip() for f in str(flags).splitlines() if f.strip())
            texts.append("qc_status = fail" + (f" ({shown})" if shown else ""))
        flag(pd.Series(qc_failed, index=runs.index), pd.Series(texts, index=runs.index))
    flag(~np.isfinite(values), f"no {response} value")

    keep = np.array([not r for r in reasons])
    compared = runs.loc[keep].copy()
    compared["run_id"] = ids[keep].to_numpy()
    compared["strategy"] = compared["strategy"].astype(str).str.strip()
    compared[response] = values[keep].to_numpy()
    compared = compared.reset_index(drop=True)
    strategy_text = runs["strategy"].astype("string").fillna("").str.strip()
    excluded = pd.DataFrame({
        "run_id": ids[~keep].to_numpy(),
        "strategy": strategy_text[~keep].to_numpy(dtype=object),
        "reason": ["; ".join(r) for r in reasons if r],
    })
    return RunSelection(compared=compared, excluded=excluded, response=response)


def choose_baseline(strategies: Sequence[str], baseline: str | None) -> tuple[str, str]:
    """The baseline strategy and why it was chosen.

    The ``baseline`` argument wins (normally the campaign's ``baseline_strategy``); without it,
    ``"hard"`` (the series damper setting) if the campaign ran it, else the first strategy in
    alphabetical order.
    """
    present = sorted(set(strategies))
    if not present:
        raise StatisticsError("no compared run: every run is discarded, aborted, failed or "
                              "lacks the response, so there is no strategy to compare")
    if baseline is not None:
        if baseline not in present:
            raise StatisticsError(describe(
                f"baseline strategy {baseline!r} has no compared run"
                f"{did_you_mean(baseline, present)}",
                expected=f"one of {present}", found=repr(baseline),
            ))
        return baseline, "given as the baseline"
    if "hard" in present:
        return "hard", "'hard' (series damper setting) is present and no baseline was given"
    return present[0], "first strategy in alphabetical order (no baseline given, no 'hard')"
