"""Which Table 2.1 nuisance parameters enter the model, and a note for each one that does not.

Candidates (``covariates="auto"``) are the entries of ``data_schema/nuisance.toml`` with
``covariate = true`` whose ``column`` the runs table holds; a list names them explicitly.
The initial speed stays a candidate when the response is already corrected to the nominal
speed: the correction is approximate, and what it leaves is estimated, not assumed away.
Each candidate is then checked, in the registry's order (medium-term parameters first):

1. not measured in any compared run: dropped;
2. measured for only some runs: kept, and the runs lacking it left out of the model, when they
   are at most ``max_missing_fraction`` of the runs and every strategy keeps two runs; dropped
   otherwise. Dropping the runs keeps the adjustment (dropping the covariate could bring its
   confounding back); beyond a few runs the loss of runs costs more than it saves;
3. constant over the compared runs (held constant, as Table 2.1 asks): dropped;
4. categorical with a level seen in only one run, or numeric with only one run off the common
   value (a slope measured once): dropped, the run named (the model would fit that run
   exactly, its residual would be zero and the robust errors undefined);
5. aliased with the strategy or with the covariates before it (the design loses rank):
   dropped;
6. practically a copy of the other covariates (variance inflation factor among the
   covariates above ``vif_limit``, i.e. R^2 > 0.99 on the others): the worst is dropped,
   repeatedly. Milder collinearity is kept, with a note: it blurs the collinear covariates'
   own coefficients but not the strategy contrast, whereas dropping a covariate that drifts
   with the others (disc, tyre and pavement temperature all rise over a day) would bring its
   confounding back. Correlation with the *strategy* is never a reason to drop: that is the
   confounding the adjustment is for; it is reported instead;
7. too many covariates for the runs (fewer than ``min_resid_df`` residual degrees of
   freedom): the last in priority order are dropped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from brake_campaign.core import schema
from brake_campaign.errors import StatisticsError, describe
from brake_campaign.stats._runs import column_label, column_unit, did_you_mean

Kind = Literal["numeric", "categorical"]

COVARIATE_COLUMNS: tuple[str, ...] = (
    "column", "key", "label", "unit", "kind", "status", "reason",
    "n_missing", "r2_with_strategy", "vif",
)
_RESERVED = {"strategy", "run_id", "valid", "test_day", "run_order"}


@dataclass(frozen=True)
class CovariateSelection:
    """Outcome of :func:`select_covariates`.

    Attributes
    ----------
    used : tuple of str
        Columns that enter the model, in priority order.
    kinds : dict
        ``numeric`` or ``categorical`` per used column.
    table : DataFrame
        One row per candidate (columns :data:`COVARIATE_COLUMNS`); ``status`` is ``used`` or
        ``dropped``, ``reason`` says why.
    row_mask : ndarray of bool
        Runs (rows of the input) the model keeps: False where a kept covariate is missing.
    notes : tuple of str
        One sentence per dropped covariate or left-out run group.
    """

    used: tuple[str, ...]
    kinds: dict[str, Kind]
    table: pd.DataFrame
    row_mask: np.ndarray
    notes: tuple[str, ...]


def candidate_covariates(runs: pd.DataFrame) -> list[str]:
    """Registry columns with ``covariate = true`` that ``runs`` holds, in registry order."""
    out = []
    for spec in schema.nuisance_parameters().values():
        if spec.covariate and spec.column and spec.column in runs.columns:
            out.append(spec.column)
    return out


def _registry_by_column() -> dict[str, schema.NuisanceSpec]:
    return {s.column: s for s in schema.nuisance_parameters().values() if s.column}


def covariate_kind(runs: pd.DataFrame, column: str) -> Kind:
    """``numeric`` or ``categorical``: the registry ``kind``, else from the column's dtype."""
    spec = _registry_by_column().get(column)
    if spec is not None:
        return spec.kind
    values = runs[column]
    if pd.api.types.is_bool_dtype(values.dtype) or not pd.api.types.is_numeric_dtype(values.dtype):
        return "categorical"
    return "numeric"


def _numeric(runs: pd.DataFrame, column: str, ids: np.ndarray) -> np.ndarray:
    values = runs[column]
    if pd.api.types.is_numeric_dtype(values.dtype) and not pd.api.types.is_bool_dtype(values.dtype):
        return values.to_numpy(dtype=float, na_value=np.nan)
    coerced = pd.to_numeric(values, errors="coerce")
    bad = coerced.isna() & values.notna() & (values.astype(str).str.strip() != "")
    if bad.any():
        pos = int(np.flatnonzero(bad.to_numpy())[0])
        raise StatisticsError(describe(
            f"covariate {column!r} is numeric in data_schema/nuisance.toml but holds text",
            run_id=str(ids[pos]), expected=f"a number [{column_unit(column)}]",
            found=repr(values.iloc[pos]),
        ))
    return coerced.to_numpy(dtype=float, na_value=np.nan)


def _categorical(values: pd.Series) -> np.ndarray:
    """Levels as stripped strings, None where missing or empty."""
    out = np.empty(len(values), dtype=object)
    for i, v in enumerate(values.tolist()):
        text = "" if v is None or (isinstance(v, float) and np.isnan(v)) or v is pd.NA \
            else str(v).strip()
        out[i] = text or None
    return out


def _missing(values: np.ndarray) -> np.ndarray:
    if values.dtype == object:
        return np.array([v is None for v in values], dtype=bool)
    return ~np.isfinite(values)


def _levels(values: np.ndarray) -> tuple[list, np.ndarray]:
    """Levels by decreasing count (ties alphabetical) and their counts."""
    levels, counts = np.unique(values.astype(str), return_counts=True)
    order = sorted(range(len(levels)), key=lambda i: (-counts[i], levels[i]))
    return [str(levels[i]) for i in order], counts[order]


def _design_block(values: np.ndarray, kind: Kind) -> np.ndarray:
    """Columns a covariate contributes (standardised numeric, or treatment dummies)."""
    if kind == "numeric":
        x = values.astype(float)
        sd = np.std(x)
        return ((x - np.mean(x)) / (sd if sd > 0 else 1.0))[:, None]
    levels, _ = _levels(values)
    text = values.astype(str)
    return np.column_stack([(text == lev).astype(float) for lev in levels[1:]])


def _rank(a: np.ndarray) -> int:
    if a.size == 0:
        return 0
    s = np.linalg.svd(a, compute_uv=False)
    return int(np.sum(s > s[0] * 1e-9 * max(a.shape)))


def _r2(target: np.ndarray, regressors: np.ndarray) -> float:
    """Largest R^2 of the columns of ``target`` regressed on ``regressors`` (with intercept)."""
    ones = np.ones((target.shape[0], 1))
    base = np.hstack([ones, regressors]) if regressors.size else ones
    best = 0.0
    for j in range(target.shape[1]):
        t = target[:, j]
        tc = t - t.mean()
        sst = float(tc @ tc)
        if sst <= 0:
            return 1.0
        coef, *_ = np.linalg.lstsq(base, t, rcond=None)
        r = t - base @ coef
        best = max(best, 1.0 - float(r @ r) / sst)
    return best


def select_covariates(
    runs: pd.DataFrame,
    covariates: str | Sequence[str] = "auto",
    *,
    response: str | None = None,
    max_missing_fraction: float = 0.10,
    vif_limit: float = 100.0,
    min_resid_df: int = 6,
) -> CovariateSelection:
    """Choose the covariates of the comparison model (rules in the module docstring).

    Parameters
    ----------
    runs : DataFrame
        The compared runs (one strategy per run in ``strategy``).
    covariates : "auto" or sequence of str
        ``"auto"``: registry candidates present in ``runs``; else the columns to consider.
    response : str, optional
        The response column (it cannot be a covariate).
    max_missing_fraction : float
        Largest share of runs [1] that may be left out for lacking a covariate.
    vif_limit : float
        Largest variance inflation factor [1] among the covariates.
    min_resid_df : int
        Fewest residual degrees of freedom the model must keep.

    Returns
    -------
    CovariateSelection
    """
    registry = _registry_by_column()
    if isinstance(covariates, str):
        if covariates != "auto":
            raise StatisticsError(describe(
                "covariates must be 'auto' or a list of column names",
                expected="'auto' or a list", found=repr(covariates),
            ))
        candidates = candidate_covariates(runs)
    else:
        candidates = list(dict.fromkeys(covariates))
        for col in candidates:
            if col not in runs.columns:
                raise StatisticsError(describe(
                    f"covariate {col!r} is not a column of the runs table"
                    f"{did_you_mean(col, map(str, runs.columns))}",
                    expected="a runs-table column", found=repr(col),
                ))
            if col in _RESERVED or col == response:
                raise StatisticsError(describe(
                    f"column {col!r} cannot be a covariate",
                    expected="a nuisance-parameter column",
                    found=f"{col!r} (the response or a design column)",
                ))
    ids = (runs["run_id"].astype(str).to_numpy() if "run_id" in runs.columns
           else np.asarray(runs.index.astype(str)))
    strategy = runs["strategy"].astype(str).to_numpy()
    strategy_levels = sorted(set(strategy))
    n = len(runs)
    rows: dict[str, dict] = {}
    values: dict[str, np.ndarray] = {}
    kinds: dict[str, Kind] = {}
    notes: list[str] = []
    mask = np.ones(n, dtype=bool)

    def drop(col: str, reason: str) -> None:
        rows[col].update(status="dropped", reason=reason)
        notes.append(f"covariate {col} dropped: {reason}")

    def listed(which: np.ndarray, limit: int = 8) -> str:
        names = list(ids[which])
        return ", ".join(names[:limit]) + (" ..." if len(names) > limit else "")

    for col in candidates:
        kind = covariate_kind(runs, col)
        spec = registry.get(col)
        rows[col] = {
            "column": col, "key": spec.key if spec else "", "label": column_label(col),
            "unit": column_unit(col), "kind": kind, "status": "used", "reason": "",
            "n_missing": 0, "r2_with_strategy": np.nan, "vif": np.nan,
        }
        v = _numeric(runs, col, ids) if kind == "numeric" else _categorical(runs[col])
        missing = _missing(v)
        rows[col]["n_missing"] = int(missing.sum())
        if missing.all():
            drop(col, "not measured in any compared run")
            continue
        new_missing = missing & mask
        if new_missing.any():
            trial = mask & ~missing
            keeps_two = all(np.sum(strategy[trial] == s) >= 2 for s in strategy_levels)
            if (~trial).sum() <= max_missing_fraction * n and keeps_two:
                mask = trial
                notes.append(
                    f"runs {listed(new_missing, n)} left out of the model: no {col} value "
                    "(covariate kept: dropping it could bring back its confounding)"
                )
            else:
                drop(col, f"missing for {int(missing.sum())} of {n} runs ({listed(missing)}); "
                          "leaving them out would cost too many runs")
                continue
        values[col] = v
        kinds[col] = kind

    # the remaining checks run on the rows the model keeps
    kept_strategy = strategy[mask]
    kept_levels = sorted(set(kept_strategy))
    dummies = np.column_stack(
        [np.zeros(int(mask.sum()))] + [(kept_strategy == s).astype(float) for s in kept_levels[1:]]
    )[:, 1:]
    used: list[str] = []
    blocks: dict[str, np.ndarray] = {}
    for col in list(values):
        v = values[col][mask]
        kind = kinds[col]
        if kind == "categorical":
            levels, counts = _levels(v)
            constant, shown = len(levels) < 2, levels[0]
        else:
            levels, counts = [], np.array([2])
            constant, shown = bool(np.ptp(v) == 0), f"{v[0]:g}"
            values_, n_at = np.unique(v, return_counts=True)
            mode = values_[np.argmax(n_at)]
            if not constant and np.sum(v != mode) < 2:
                odd = np.flatnonzero(mask)[v != mode]
                drop(col, f"varies in only one run ({listed(odd)}, {v[v != mode][0]:g} against "
                          f"{mode:g}): its effect cannot be told apart from that run's scatter; "
                          "the run is shown as a residual")
                continue
        if constant:
            drop(col, f"constant at {shown} over the compared runs (held constant)")
            continue
        if counts[-1] < 2:
            at_level = np.flatnonzero(mask)[v.astype(str) == levels[-1]]
            drop(col, f"level {levels[-1]!r} seen in only one run ({listed(at_level)}): its "
                      "effect cannot be told apart from that run's scatter; the run is shown "
                      "as a residual")
            continue
        block = _design_block(v, kind)
        previous = np.hstack([dummies] + [blocks[c] for c in used])
        with_it = np.hstack([np.ones((len(v), 1)), previous, block])
        r2s = _r2(block, dummies) if dummies.size else 0.0
        if _rank(with_it) < with_it.shape[1]:
            if r2s > 1 - 1e-9:
                drop(col, "aliased with the strategy (each strategy ran at its own value): "
                          "the adjustment cannot separate them; change the test plan")
            else:
                drop(col, f"collinear with {', '.join(used) or 'the strategy'}: "
                          "it adds no information of its own")
            continue
        rows[col]["r2_with_strategy"] = r2s
        blocks[col] = block
        used.append(col)

    # collinearity among the covariates themselves
    while len(used) > 1:
        vifs = {}
        for c in used:
            others = np.hstack([blocks[o] for o in used if o != c])
            vifs[c] = 1.0 / max(1.0 - _r2(blocks[c], others), 1e-12)
            rows[c]["vif"] = vifs[c]
        worst = max(used, key=lambda c: vifs[c])
        if vifs[worst] <= vif_limit:
            break
        used.remove(worst)
        drop(worst, f"variance inflation factor {vifs[worst]:.1f} among the covariates "
                    f"(> {vif_limit:g}): carried by the others")
    if len(used) == 1:
        rows[used[0]]["vif"] = 1.0

    # degrees of freedom
    n_kept = int(mask.sum())
    while used and n_kept - len(kept_levels) - sum(blocks[c].shape[1] for c in used) \
            < min_resid_df:
        last = used.pop()
        drop(last, f"too few runs ({n_kept}) for all covariates: the model keeps at least "
                   f"{min_resid_df} residual degrees of freedom; lowest in priority order")

    collinear = [c for c in used if rows[c]["vif"] > 10.0]
    if collinear:
        shown = ", ".join(f"{c} ({rows[c]['vif']:.0f})" for c in collinear)
        notes.append(f"covariates {shown} are collinear with the other covariates (variance "
                     "inflation factor > 10): kept, their own coefficients are imprecise, the "
                     "strategy contrast is not affected by that")
    for c in used:
        r2s = rows[c]["r2_with_strategy"]
        if r2s > 0.8:
            notes.append(
                f"covariate {c} is strongly confounded with the strategy (R^2 = {r2s:.2f}): the "
                "adjusted contrast leans on the linear model; interleave or hold it tighter"
            )
    # runs left out only for a covariate that was dropped later come back into the model
    final_mask = np.ones(n, dtype=bool)
    for c in used:
        final_mask &= ~_missing(values[c])
    if final_mask.sum() > mask.sum():
        notes = [t for t in notes if not t.startswith("runs ")
                 or any(t.endswith(f"no {c} value (covariate kept: dropping it could bring "
                                   "back its confounding)") for c in used)]
    table = pd.DataFrame(list(rows.values()), columns=list(COVARIATE_COLUMNS))
    return CovariateSelection(
        used=tuple(used), kinds={c: kinds[c] for c in used}, table=table,
        row_mask=final_mask, notes=tuple(notes),
    )
