"""Operating characteristics of sequential campaigns, by simulation with a known truth.

Draws run-level campaigns (:func:`brake_campaign.synthetic.stats_campaign.synthetic_campaign`:
three strategies in randomised complete blocks, the Table 2.1 nuisance parameters with the
planted confounding, residual scatter 0.45 m) of at most ``MAX_RUNS`` runs, fits the
covariate-adjusted model of the final comparison after every block of the three strategies
(:func:`brake_campaign.stats.sequential.fit_looks`), and decides with each design at its own
looks (:func:`brake_campaign.stats.sequential.decide`), under no difference and under the
smallest difference that matters (wlc 0.75 m shorter than hard). The same sequences serve
every design:

- ``obrien_fleming_p80``: the default plan, Lan-DeMets O'Brien-Fleming-type spending, a
  beta-spending futility bound, power 0.8, a look every two blocks;
- ``pocock_p95``: Pocock-type spending, the same futility bound, power 0.95, a look after
  every block. O'Brien-Fleming-type spending keeps almost all of the error for the end: even
  with known variance and 20 equally spaced looks its expected information at the target is
  0.78 of the fixed design's at power 0.8 (0.65 at 0.95), so an expected-runs goal of 0.7 x
  needs early spending, frequent looks and a high power.

Prints per design:

- the type I error under no difference (goal <= 0.05 two-sided, within its Monte Carlo
  error), with the fixed design's at the maximum beside it;
- the power at the target difference (goal >= 0.80);
- the expected runs at the target difference, against the runs of the fixed design with the
  same power (goal <= 0.7 x). The fixed design's power at n runs is the share of the same
  sequences whose comparison of their first n runs rejects at alpha = 0.05; the runs with the
  sequential design's power are interpolated between the looks; its Monte Carlo error is the
  sd over bootstrap resamples of the sequences;
- the naive and the median-unbiased estimates at the stop (mean and median against the truth).

    python benchmarks/sequential_campaign.py [--sequences 2000] [--jobs 2] [--seed 1]
                                             [--out out/sequential_campaign]
                                             [--records out/.../records.csv]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats as sps

from brake_campaign.core.atomic import atomic_write_text
from brake_campaign.stats.sequential import (
    OBRIEN_FLEMING,
    POCOCK,
    SequentialPlan,
    decide,
    fit_looks,
)
from brake_campaign.synthetic.stats_campaign import synthetic_campaign

STRATEGIES = ("hard", "soft", "wlc")
DIFFERENCE_M = 0.75       # the smallest difference that matters, about 2 % of 38 m
MAX_RUNS = 72
BLOCK = len(STRATEGIES)   # a look can come after every block of the three strategies
SCENARIOS = {"no_difference": 0.0, "target": DIFFERENCE_M}
ALPHA = 0.05


def plans() -> dict[str, SequentialPlan]:
    """The designs compared: the default, and Pocock-type spending at every block, power 0.95."""
    common = {"baseline": "hard", "primary": ("wlc",), "smallest_difference": DIFFERENCE_M,
              "max_runs": MAX_RUNS, "strategies": STRATEGIES, "alpha": ALPHA,
              "futility": OBRIEN_FLEMING}
    return {
        "obrien_fleming_p80": SequentialPlan(**common, power=0.8, efficacy=OBRIEN_FLEMING,
                                             look_every=2 * BLOCK),
        "pocock_p95": SequentialPlan(**common, power=0.95, efficacy=POCOCK, look_every=BLOCK),
    }


def _chunk(args: tuple[str, int, int]) -> pd.DataFrame:
    scenario, seed, n = args
    warnings.simplefilter("ignore")
    designs = plans()
    first = next(iter(designs.values()))
    effect = SCENARIOS[scenario]
    sizes = list(range(BLOCK, MAX_RUNS + 1, BLOCK))
    rows = []
    for i in range(seed, seed + n):
        camp = synthetic_campaign(i, order="blocks", n_per_strategy=MAX_RUNS // 3,
                                  effects_m={"hard": 0.0, "soft": 0.3, "wlc": -effect})
        fits = fit_looks(camp.runs, first, sizes=sizes)  # every block, once for all designs
        for name, plan in designs.items():
            own = fits[fits["runs"].isin(plan.look_sizes())].copy()
            own["look"] = own["runs"].rank(method="dense").astype(int)
            row = decide(own, plan, runs_driven=MAX_RUNS).contrasts.iloc[0]
            rows.append({"scenario": scenario, "sequence": i, "design": name,
                         "decision": row["decision"], "runs": row["runs"],
                         "naive": row["naive"], "adjusted": row["adjusted"]})
        for r in fits[fits["fitted"].astype(bool)].itertuples():
            p = 2.0 * sps.t.sf(abs(r.estimate / r.se), r.df)
            rows.append({"scenario": scenario, "sequence": i, "design": "fixed",
                         "decision": "reject" if p < ALPHA else "keep", "runs": r.runs,
                         "naive": r.estimate, "adjusted": np.nan})
    return pd.DataFrame(rows)


def simulate(sequences: int, jobs: int, seed: int) -> pd.DataFrame:
    """Records of every sequence, design and scenario (fixed-design tests at each look)."""
    chunk = 100
    tasks = [(name, seed + 1_000_000 * k + start, min(chunk, sequences - start))
             for k, name in enumerate(SCENARIOS) for start in range(0, sequences, chunk)]
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            parts = list(pool.map(_chunk, tasks))
    else:
        parts = [_chunk(t) for t in tasks]
    return pd.concat(parts, ignore_index=True)


def _rate(x: pd.Series) -> tuple[float, float]:
    p = float(x.mean())
    return p, float(np.sqrt(p * (1 - p) / max(len(x), 1)))


def fixed_runs_at(power: float, curve: pd.Series) -> float:
    """Runs at which the fixed design reaches ``power``, interpolated between looks."""
    n = curve.index.to_numpy(dtype=float)
    p = np.maximum.accumulate(curve.to_numpy(dtype=float))
    if power <= p[0]:
        return float(n[0])
    if power > p[-1]:
        return np.nan
    return float(np.interp(power, p, n))


def ratio_mc(records: pd.DataFrame, design: str, draws: int = 400, seed: int = 0) -> float:
    """Monte Carlo error of the expected-runs ratio: its sd over bootstrap resamples of the
    target sequences (the sequential design's power and runs and the fixed design's power
    curve drawn together, as they come from the same sequences)."""
    target = records[records["scenario"] == "target"]
    own = target[target["design"] == design].set_index("sequence").sort_index()
    fixed = target[target["design"] == "fixed"].pivot_table(
        index="sequence", columns="runs", values="decision",
        aggfunc=lambda s: float((s == "reject").mean())).reindex(own.index)
    runs = own["runs"].to_numpy(dtype=float)
    success = ((own["decision"] == "stop_difference") & (own["naive"] < 0)).to_numpy(float)
    reject = fixed.to_numpy(dtype=float)
    rng = np.random.default_rng(seed)
    out = np.empty(draws)
    for k in range(draws):
        i = rng.integers(0, runs.size, runs.size)
        curve = pd.Series(np.nanmean(reject[i], axis=0), index=fixed.columns)
        out[k] = runs[i].mean() / fixed_runs_at(float(success[i].mean()), curve)
    return float(np.nanstd(out, ddof=1))


def summarise(records: pd.DataFrame) -> pd.DataFrame:
    """Per design: type I error, power, expected runs, fixed runs, ratio, estimates."""
    fixed = records[records["design"] == "fixed"]
    curve = fixed[fixed["scenario"] == "target"].groupby("runs")["decision"].apply(
        lambda s: float((s == "reject").mean()))
    null_fixed = fixed[(fixed["scenario"] == "no_difference") & (fixed["runs"] == MAX_RUNS)]
    alpha_fixed, alpha_fixed_se = _rate(null_fixed["decision"] == "reject")
    rows = []
    for name in plans():
        d = records[records["design"] == name]
        null, target = d[d["scenario"] == "no_difference"], d[d["scenario"] == "target"]
        a, a_se = _rate(null["decision"] == "stop_difference")
        pw, pw_se = _rate((target["decision"] == "stop_difference") & (target["naive"] < 0))
        runs_t = float(target["runs"].mean())
        n_fix = fixed_runs_at(pw, curve)
        rows.append({
            "design": name, "sequences": len(null), "type_i_error": a, "type_i_error_mc": a_se,
            "fixed_type_i_error": alpha_fixed, "fixed_type_i_error_mc": alpha_fixed_se,
            "power": pw, "power_mc": pw_se, "expected_runs_null": float(null["runs"].mean()),
            "expected_runs_target": runs_t,
            "expected_runs_target_mc": float(target["runs"].std() / np.sqrt(len(target))),
            "fixed_runs_same_power": n_fix, "ratio": runs_t / n_fix,
            "ratio_mc": ratio_mc(records, name),
            "naive_mean": float(target["naive"].mean()),
            "adjusted_mean": float(target["adjusted"].mean()),
            "naive_median": float(target["naive"].median()),
            "adjusted_median": float(target["adjusted"].median()),
            "truth": -DIFFERENCE_M,
        })
    return pd.DataFrame(rows)


def report(summary: pd.DataFrame, curve: pd.Series) -> str:
    """The summary as text, with each goal and whether it holds."""
    lines = [f"Sequential campaigns: wlc against hard, m = {DIFFERENCE_M} m, at most "
             f"{MAX_RUNS} runs, two-sided alpha {ALPHA}", ""]
    designs = plans()
    for r in summary.itertuples():
        p = designs[r.design]
        ok_a = r.type_i_error <= ALPHA + 2 * r.type_i_error_mc
        lines += [
            f"{r.design}: {p.efficacy.label} efficacy, "
            f"{p.futility.label if p.futility else 'no'} futility, power {p.power:g}, a look "
            f"every {p.look_every} runs ({r.sequences} sequences per scenario)",
            f"  type I error {r.type_i_error:.4f} +- {r.type_i_error_mc:.4f} (goal <= 0.05: "
            f"{'met' if ok_a else 'NOT met'}); the fixed design at {MAX_RUNS} runs "
            f"{r.fixed_type_i_error:.4f} +- {r.fixed_type_i_error_mc:.4f}",
            f"  power at m {r.power:.4f} +- {r.power_mc:.4f} (goal >= 0.80: "
            f"{'met' if r.power >= 0.80 else 'NOT met'})",
            f"  expected runs: {r.expected_runs_target:.1f} +- {r.expected_runs_target_mc:.1f} "
            f"at m, {r.expected_runs_null:.1f} under no difference; the fixed design with the "
            f"same power needs {r.fixed_runs_same_power:.1f}: ratio {r.ratio:.3f} +- "
            f"{r.ratio_mc:.3f} (goal <= 0.7: {'met' if r.ratio <= 0.7 else 'NOT met'})",
            f"  estimate at the stop under m (truth {r.truth:+.2f} m): naive mean "
            f"{r.naive_mean:+.3f}, median {r.naive_median:+.3f}; median-unbiased mean "
            f"{r.adjusted_mean:+.3f}, median {r.adjusted_median:+.3f}", ""]
    lines.append("fixed design's power at m by runs: " + ", ".join(
        f"{int(n)}: {p:.3f}" for n, p in curve.items()))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sequences", type=int, default=2000,
                    help="sequences per scenario (at least 2000 for the issue's figures)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("out/sequential_campaign"))
    ap.add_argument("--records", type=Path, default=None,
                    help="summarise the records.csv of an earlier run instead of simulating")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    if args.records is not None:
        records = pd.read_csv(args.records)
    else:
        records = simulate(args.sequences, args.jobs, args.seed)
    summary = summarise(records)
    fixed = records[(records["design"] == "fixed") & (records["scenario"] == "target")]
    curve = fixed.groupby("runs")["decision"].apply(lambda s: float((s == "reject").mean()))
    text = report(summary, curve)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.records is None:
        atomic_write_text(args.out / "records.csv", records.to_csv(index=False))
    atomic_write_text(args.out / "summary.csv", summary.to_csv(index=False))
    atomic_write_text(args.out / "summary.txt", text + "\n")
    print(text)
    print(f"\n{time.perf_counter() - start:.0f} s; records in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
