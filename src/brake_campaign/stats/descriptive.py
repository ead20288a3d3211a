"""Per-strategy descriptive statistics of the responses, compared runs only.

One tidy row per response and strategy: ``n``, mean, standard deviation, standard error and the
t-based 95 % confidence interval of the mean, with the runs that were not compared counted and
named (discarded on the track, aborted, failed to ingest or process, response missing).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from brake_campaign.errors import StatisticsError, describe
from brake_campaign.stats._runs import (
    DEFAULT_RESPONSES,
    RunSelection,
    column_label,
    column_unit,
    require_columns,
    select_runs,
)

DESCRIPTIVE_COLUMNS: tuple[str, ...] = (
    "response", "label", "unit", "strategy", "n", "mean", "sd", "sem", "ci_low", "ci_high",
    "median", "min", "max", "n_excluded", "excluded_run_ids",
)


def describe_values(values: np.ndarray, confidence: float = 0.95) -> dict[str, float]:
    """n, mean, sd, standard error and t interval of the mean of one sample (NaN where undefined).

    Parameters
    ----------
    values : ndarray
        Finite sample values [unit of the response].
    confidence : float
        Coverage of the interval of the mean [1].
    """
    x = np.asarray(values, dtype=float)
    n = int(x.size)
    mean = float(np.mean(x)) if n else np.nan
    sd = float(np.std(x, ddof=1)) if n > 1 else np.nan
    sem = sd / np.sqrt(n) if n > 1 else np.nan
    half = float(sps.t.ppf(0.5 + confidence / 2, n - 1)) * sem if n > 1 else np.nan
    return {
        "n": n, "mean": mean, "sd": sd, "sem": sem,
        "ci_low": mean - half, "ci_high": mean + half,
        "median": float(np.median(x)) if n else np.nan,
        "min": float(np.min(x)) if n else np.nan,
        "max": float(np.max(x)) if n else np.nan,
    }


def describe_strategies(
    runs: pd.DataFrame,
    responses: Sequence[str] | str | None = None,
    *,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """Descriptive statistics per response and strategy, over the compared runs.

    Parameters
    ----------
    runs : DataFrame
        Runs table (``strategy``, the responses; ``valid`` etc. where present).
    responses : str or sequence of str, optional
        Response columns. Default: those of ``braking_distance_corrected_m`` [m],
        ``velocity_integral_m2ps`` [m^2/s] and ``mfdd_mps2`` [m/s^2] the table holds.
    confidence : float
        Coverage of the interval of each mean [1].

    Returns
    -------
    DataFrame
        Columns :data:`DESCRIPTIVE_COLUMNS`; strategies without a compared run appear with
        ``n = 0`` so that their excluded runs stay visible.
    """
    require_columns(runs, ["strategy"], "descriptive statistics")
    if responses is None:
        responses = [r for r in DEFAULT_RESPONSES if r in runs.columns]
        if not responses:
            raise StatisticsError(describe(
                "runs table holds none of the default responses",
                expected=f"one of {list(DEFAULT_RESPONSES)}",
                found=f"columns {sorted(map(str, runs.columns))}",
            ))
    elif isinstance(responses, str):
        responses = [responses]
    frames = [describe_selection(select_runs(runs, r), confidence) for r in responses]
    return pd.concat(frames, ignore_index=True)


def describe_selection(selection: RunSelection, confidence: float = 0.95) -> pd.DataFrame:
    """Descriptive rows of one response from its :class:`RunSelection`."""
    response = selection.response
    strategy = selection.compared["strategy"].to_numpy()
    values = selection.compared[response].to_numpy(dtype=float)
    ex_strategy = selection.excluded["strategy"].to_numpy()
    ex_ids = selection.excluded["run_id"].to_numpy()
    named = set(strategy) | {s for s in ex_strategy if isinstance(s, str) and s}
    rows = []
    for s in sorted(named):
        ex = ex_strategy == s
        rows.append({
            "response": response,
            "label": column_label(response),
            "unit": column_unit(response),
            "strategy": s,
            **describe_values(values[strategy == s], confidence),
            "n_excluded": int(ex.sum()),
            "excluded_run_ids": ", ".join(ex_ids[ex]),
        })
    return pd.DataFrame(rows, columns=list(DESCRIPTIVE_COLUMNS))


def excluded_runs(runs: pd.DataFrame, response: str = DEFAULT_RESPONSES[0]) -> pd.DataFrame:
    """The runs not compared for ``response``, one row each: ``run_id, strategy, reason``.

    Parameters
    ----------
    runs : DataFrame
        The warehouse runs table (or any frame with its columns).
    response : str
        The response column, e.g. ``braking_distance_corrected_m`` [m].

    Returns
    -------
    DataFrame
        ``run_id, strategy, reason``: discarded on the track (``valid = 0``), aborted,
        ingest or processing failed, QC failed, or no value of ``response``.
    """
    return select_runs(runs, response).excluded
