"""Sphinx directives of the methods pages: accuracy figures computed at build time, and the
processing options of a step with their defaults and ranges.

``.. accuracy-table::`` lists, one figure a content line, how far the processing lands from
the truth on a simulated campaign. The first such directive of a build simulates the campaign
(:data:`RUNS` runs, seed :data:`SEED`, the sensors as they are, the rim's rig-measured
response, no bad runs: the set-up of ``benchmarks/accuracy_wheel_load.py``), ingests and
processes it with the pipeline's defaults (``run_campaign``), and compares it with the
simulator's truth through the functions the accuracy benchmarks and tests use
(:mod:`brake_campaign.synthetic.accuracy`, :mod:`brake_campaign.synthetic.wheel_force_accuracy`);
every table of the build renders rows of that one comparison. The methods pages are read again
on every build, so the figures are those of the code being documented, never copied into a
docstring. The benchmarks run the same comparison on more runs.

``.. process-options:: NAME ...`` renders the named fields of
:class:`~brake_campaign.process.options.ProcessOptions` with their defaults and admitted
values, read from the class, so a page cannot state a stale default. A field that no methods
page lists is a warning (an error under ``-W``).
"""

from __future__ import annotations

import math
import tempfile
import time
import typing
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd
from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

import brake_campaign
from brake_campaign.process.options import OPTION_RANGES, ProcessOptions

LOGGER = logging.getLogger(__name__)

#: the simulated campaign of the accuracy tables: runs, seed, CAN latency added [s]
RUNS = 12
SEED = 11
ADDED_CAN_LATENCY_S = 0.005
#: docnames below this folder are the methods pages (read again on every build)
METHODS_DIR = "methods/"


@dataclass(frozen=True)
class Figure:
    """One figure of an accuracy table: what it is, its unit as shown and the factor from SI."""

    label: str
    unit: str
    scale: float = 1.0
    goal: float | None = None  # in SI, as the goals of the benchmarks are


def _targets() -> dict[str, float]:
    from brake_campaign.synthetic.accuracy import FZ_ERROR_RATIO_TARGET
    from brake_campaign.synthetic.truth import ACCURACY_TARGETS
    from brake_campaign.synthetic.wheel_force_accuracy import GOALS

    goals = {k: v["max_abs"] for k, v in ACCURACY_TARGETS.items() if "max_abs" in v}
    return {**goals, **GOALS, "fz_error_ratio": FZ_ERROR_RATIO_TARGET}


#: figure key -> its description. Keys of the per-run comparison with the truth
#: (:func:`~brake_campaign.synthetic.accuracy.compare_with_truth`), of the wheel-force
#: comparison (:func:`~brake_campaign.synthetic.wheel_force_accuracy.wheel_force_errors`,
#: pooled over runs and wheels), of the conditions (the runs table against the truth table)
#: and of the budgets (``coverage_<response>``, ``u_<response>``).
FIGURES: dict[str, Figure] = {
    "reflector_edge_1_s": Figure("first reflector's edge", "ms", 1e3),
    "reflector_edge_2_s": Figure("second reflector's edge (the trigger)", "ms", 1e3),
    "calibration_factor": Figure("5 m calibration factor *k* (relative)", "%", 1e2),
    "initial_speed_mps": Figure("initial speed *v0*", "m/s"),
    "braking_distance_m": Figure("braking distance from the trigger *s*", "m"),
    "braking_distance_corrected_m": Figure("braking distance corrected to the nominal speed", "m"),
    "braking_distance_onset_m": Figure("braking distance from the brake onset", "m"),
    "stopping_time_s": Figure("stopping time *T*", "ms", 1e3),
    "delay_to_deceleration_s": Figure("delay to the deceleration", "ms", 1e3),
    "mfdd_mps2": Figure("MFDD", "m/s²"),
    "velocity_integral_m2ps": Figure("velocity integral VI", "m²/s"),
    "velocity_integral_corrected_m2ps": Figure("VI corrected to the nominal speed", "m²/s"),
    "correvit_latency_s": Figure("the Correvit's latency (the campaign's estimate)", "ms", 1e3),
    "fz_error_ratio": Figure("contact-patch *F_z* at FL: RMS error (0-40 Hz) over the raw "
                             "rim force's", "1"),
    "fz_dyn_rel": Figure("dynamic wheel load (0.5-20 Hz): RMS error over its RMS", "%", 1e2),
    "steady_sum_rel": Figure("the four steady loads against *m g* (relative)", "%", 1e2),
    "force_balance_rel": Figure("the four braking forces against *m a* + drag (relative)",
                                "%", 1e2),
    "mu_max_rel": Figure("peak friction *μ_max* of the μ-slip fit (relative)", "%", 1e2),
    "bf_front_rel": Figure("front brake factor from the rim's torque, against the pads' "
                           "(relative)", "%", 1e2),
    "bf_rear_rel": Figure("rear brake factor from the force balance, against the pads' "
                          "(relative)", "%", 1e2),
    "slip_opt_abs": Figure("slip at the peak *λ\\**", "1"),
    "lag_rise_err_s": Figure("*F_z* to *F_B* lag, rising load", "ms", 1e3),
    "lag_fall_err_s": Figure("*F_z* to *F_B* lag, falling load", "ms", 1e3),
    "can_latency_err_s": Figure("the CAN wheel speeds' latency", "ms", 1e3),
    "dlc_steady_abs": Figure("dynamic load coefficient in steady driving", "1"),
    "steering_angle_mean_deg": Figure("mean steering-wheel angle", "deg"),
    "steering_angle_max_dev_deg": Figure("largest steering correction", "deg"),
    "clutch_time_s": Figure("clutch uncoupling time *t_C*", "ms", 1e3),
    "disc_temp_start_degc": Figure("disc temperature at the start", "°C"),
    "air_density_kgpm3": Figure("air density (CIPM-2007, from the weather log)", "kg/m³"),
    "wind_along_track_mps": Figure("head wind along the track", "m/s"),
}
for _response, _label, _unit in (
        ("braking_distance_corrected_m", "corrected braking distance", "m"),
        ("velocity_integral_corrected_m2ps", "corrected VI", "m²/s"),
        ("mfdd_mps2", "MFDD", "m/s²")):
    FIGURES[f"coverage_{_response}"] = Figure(
        f"{_label}: share of runs whose error lies within 1.96 *u*", "%", 1e2)
    FIGURES[f"u_{_response}"] = Figure(f"{_label}: the stated standard uncertainty *u*", _unit)
FIGURES["residual_sd_braking_distance_corrected_m"] = Figure(
    "corrected braking distance: residual standard deviation of the comparison of strategies",
    "m")

#: conditions compared directly: runs-table column = truth-table column
CONDITION_COLUMNS = ("steering_angle_mean_deg", "steering_angle_max_dev_deg", "clutch_time_s",
                     "disc_temp_start_degc", "air_density_kgpm3", "wind_along_track_mps")


@dataclass
class Accuracy:
    """One build's comparison: per figure the absolute values over runs (and wheels)."""

    values: dict[str, np.ndarray]
    n_runs: int
    road_classes: str
    seconds: float


_CACHE: dict[str, Accuracy] = {}


def _compute() -> Accuracy:
    from brake_campaign.pipeline.campaign import run_campaign
    from brake_campaign.stats import compare_strategies
    from brake_campaign.synthetic.accuracy import UNCERTAIN_RESPONSES, compare_with_truth
    from brake_campaign.synthetic.physical.campaign import read_truth, simulate_campaign
    from brake_campaign.synthetic.wheel_force_accuracy import wheel_force_errors

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="methods-accuracy-") as tmp:
        out = Path(tmp)
        sim = simulate_campaign(out / "campaigns", n_runs=RUNS, seed=SEED, bad_run_share=0.0,
                                violation_share=0.0, write_frf=True)
        campaign_id = sim.campaign_dir.name
        run_campaign(sim.campaign_dir, out / "warehouse")
        comparison = compare_with_truth(out / "warehouse", out / "campaigns", campaign_id)
        errors = comparison.errors
        values: dict[str, np.ndarray] = {
            k: np.abs(errors[k].to_numpy(np.float64)) for k in errors.columns
            if k in FIGURES}
        values["fz_error_ratio"] = np.array([comparison.summary["fz_error_ratio"]["value"]])
        for response in UNCERTAIN_RESPONSES:
            e = errors[response].to_numpy(np.float64)
            u = errors[f"{response}_u"].to_numpy(np.float64)
            ok = np.isfinite(e) & np.isfinite(u)
            values[f"coverage_{response}"] = np.array(
                [np.mean(np.abs(e[ok]) <= 1.96 * u[ok]) if ok.any() else math.nan])
            values[f"u_{response}"] = u[np.isfinite(u)]
        wheel = wheel_force_errors(out / "campaigns", out / "warehouse", campaign_id,
                                   latency_s=ADDED_CAN_LATENCY_S)
        values.update({k: np.abs(np.asarray(v, dtype=np.float64)) for k, v in wheel.items()
                       if k in FIGURES})
        runs = brake_campaign.open_warehouse(out / "warehouse").runs_of(campaign_id)
        truth = read_truth(out / "campaigns", campaign_id)
        road_classes = ", ".join(sorted(set(truth["road_class"].astype(str))))
        both = runs.merge(truth, on="run_id", suffixes=("", "_true"))
        for column in CONDITION_COLUMNS:
            diff = (pd.to_numeric(both[column], errors="coerce")
                    - pd.to_numeric(both[f"{column}_true"], errors="coerce"))
            values[column] = np.abs(diff.to_numpy(np.float64))
        fit = compare_strategies(runs, response="braking_distance_corrected_m",
                                 baseline="hard").fit
        values["residual_sd_braking_distance_corrected_m"] = np.array([fit.residual_sd])
    return Accuracy(values=values, n_runs=RUNS, road_classes=road_classes,
                    seconds=time.perf_counter() - start)


def accuracy() -> Accuracy:
    """The build's comparison, computed at its first use."""
    if "result" not in _CACHE:
        LOGGER.info("methods: simulating and processing %d runs for the accuracy tables", RUNS)
        _CACHE["result"] = _compute()
        LOGGER.info("methods: accuracy computed in %.1f s", _CACHE["result"].seconds)
    return _CACHE["result"]


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "--"
    if x == 0:
        return "0"
    return f"{x:.2g}" if abs(x) < 100 else f"{x:.0f}"


def _list_table(header: list[str], rows: list[list[str]], widths: str) -> list[str]:
    lines = [".. list-table::", "   :header-rows: 1", f"   :widths: {widths}", ""]
    for row in [header, *rows]:
        lines.append(f"   * - {row[0]}")
        lines.extend(f"     - {c}" for c in row[1:])
    return lines


class _Table(SphinxDirective):
    def render(self, lines: list[str]) -> list[nodes.Node]:
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source=self.env.docname), self.content_offset,
                                container)
        return container.children


class AccuracyTable(_Table):
    """Median and worst absolute error of the figures named in the content, one a line."""

    has_content = True

    def run(self) -> list[nodes.Node]:
        keys = [line.strip() for line in self.content if line.strip()]
        unknown = [k for k in keys if k not in FIGURES]
        if not keys or unknown:
            raise self.error(f"accuracy-table: unknown figures {unknown} (known: "
                             f"{sorted(FIGURES)})" if unknown else "accuracy-table: no figure")
        result = accuracy()
        goals = _targets()
        rows = []
        for key in keys:
            fig = FIGURES[key]
            v = result.values.get(key, np.array([]))
            v = v[np.isfinite(v)] * fig.scale
            single = key.startswith(("coverage_", "residual_sd_")) or key == "fz_error_ratio"
            median = _fmt(float(np.median(v))) if v.size else "--"
            worst = _fmt(float(np.max(v))) if v.size and not single else "--"
            goal = goals.get(key)
            rows.append([fig.label, median, worst,
                         _fmt(goal * fig.scale) if goal is not None else "--", fig.unit])
        caption = (f"On {result.n_runs} runs of a simulated campaign (seed {SEED}; an ISO 8608 "
                   f"class {result.road_classes} road [ISO8608]_; the sensors as they are, the "
                   f"rim's rig-measured response, {ADDED_CAN_LATENCY_S * 1e3:g} ms added to the "
                   "CAN wheel speeds' latency), processed with the defaults of "
                   f"brake_campaign {brake_campaign.__version__} when this page was built. "
                   "Median and worst are of the absolute error against the simulator's truth, "
                   "over runs (and wheels where a figure has one per wheel); for a stated "
                   "uncertainty *u* they are its median and largest value; a single value is the "
                   "campaign's. The goal is the project's, where it set one.")
        lines = _list_table(["figure", "median", "worst", "goal", "unit"], rows,
                            "52 12 12 12 12")
        return self.render([*lines, "", caption])


def _admitted(field_type: object, name: str) -> str:
    if typing.get_origin(field_type) is typing.Literal:
        return ", ".join(f"``{a!r}``" for a in typing.get_args(field_type))
    if field_type is bool:
        return "``True``, ``False``"
    rng = OPTION_RANGES.get(name)
    return rng.text() if rng is not None else "any"


class ProcessOptionsTable(_Table):
    """The named fields of ProcessOptions: default and admitted values."""

    required_arguments = 1
    final_argument_whitespace = True

    def run(self) -> list[nodes.Node]:
        names = self.arguments[0].split()
        hints = typing.get_type_hints(ProcessOptions)
        default = ProcessOptions()
        known = {f.name for f in fields(ProcessOptions)}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise self.error(f"process-options: not fields of ProcessOptions: {unknown}")
        _LISTED.setdefault(self.env.docname, set()).update(names)
        rows = [[f"``{n}``", f"``{getattr(default, n)!r}``", _admitted(hints[n], n)]
                for n in names]
        return self.render(_list_table(["option", "default", "admitted"], rows, "40 25 35"))


#: docname -> the options its process-options tables list (this build's)
_LISTED: dict[str, set[str]] = {}


def _always_read(app, env, added, changed, removed) -> list[str]:  # noqa: ANN001
    """The methods pages are outdated on every build: their figures are the code's."""
    return [d for d in env.found_docs if d.startswith(METHODS_DIR)]


def _check_options(app, env) -> None:  # noqa: ANN001
    """Warn about a ProcessOptions field that no methods page lists."""
    listed = set().union(*_LISTED.values()) if _LISTED else set()
    if not any(d.startswith(METHODS_DIR) for d in env.found_docs):
        return
    missing = [f.name for f in fields(ProcessOptions) if f.name not in listed]
    if missing:
        LOGGER.warning("methods: ProcessOptions fields on no methods page: %s",
                       ", ".join(missing))


def setup(app) -> dict[str, object]:  # noqa: ANN001
    app.add_directive("accuracy-table", AccuracyTable)
    app.add_directive("process-options", ProcessOptionsTable)
    app.connect("env-get-outdated", _always_read)
    app.connect("env-check-consistency", _check_options)
    return {"parallel_read_safe": False, "parallel_write_safe": True}
