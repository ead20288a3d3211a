"""The nightly pipeline as config: which steps run, and with which options.

The shipped pipeline is ``pipelines/nightly.toml``. A campaign may change it with a
``pipeline.toml`` beside its ``campaign.toml`` (``campaign.toml`` is the test track's strict
contract; how the campaign is analysed belongs in a file of its own). The override holds only
what it changes: ``steps`` replaces the list, and each step's table is merged key by key over
the shipped one. Both files are validated strictly: an unknown step or key is an error that
names the file, the key path and, for a misspelling, the key that was probably meant. Every
numeric process option must be finite and inside its range
(:data:`brake_campaign.process.options.OPTION_RANGES`, e.g. ``k_bound_fraction`` in (0, 1)), and
the ordered pairs (:data:`~brake_campaign.process.options.ORDERED_PAIRS`) in order: the error
names the file, the key and the allowed range.

Steps, in the order they run::

    ingest    per run: raw files to canonical signals (no options yet)
    process   per run: metrics, QC flags, events; options are the fields of
              brake_campaign.process.ProcessOptions
    stats     per campaign: strategy comparison of every response in ``responses``
    report    per campaign: the HTML report, and the index page of all campaigns

The options of a step are part of its cache key (:meth:`PipelineConfig.step_config`), so a
changed option redoes exactly what depends on that step.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from os import PathLike
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from brake_campaign.campaign.layout import optional_file
from brake_campaign.core.resources import resource_dir
from brake_campaign.core.schema import table_columns
from brake_campaign.core.toml_file import read_toml
from brake_campaign.errors import ConfigError, describe, did_you_mean, quote
from brake_campaign.process.options import OPTION_RANGES, ORDERED_PAIRS, ProcessOptions

#: Every step the nightly knows, in the order it runs them.
STEP_NAMES: tuple[str, ...] = ("ingest", "process", "stats", "report")
#: Steps done once per run (the others once per campaign).
PER_RUN_STEPS: tuple[str, ...] = ("ingest", "process")
#: A step and the step it needs before it.
REQUIRES: dict[str, str] = {"process": "ingest", "stats": "process", "report": "ingest"}
#: File beside ``campaign.toml`` that overrides the pipeline for that campaign.
OVERRIDE_FILE = "pipeline.toml"
DEFAULT_PIPELINE = "nightly"

_TOP_KEYS = ("description", "steps", *STEP_NAMES)
_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True)


class _IngestOptions(BaseModel):
    model_config = _STRICT


#: Responses compared when a pipeline names none (the table's contract, issue 4): the
#: outcomes, then the levers of seed 2.4 (``brake_campaign.stats.DEFAULT_RESPONSES``, not
#: imported here so that the configuration loads without statsmodels)
DEFAULT_RESPONSES = [
    "braking_distance_corrected_m", "velocity_integral_corrected_m2ps", "mfdd_mps2",
    "deceleration_centroid_ratio", "mean_deceleration_onset_mps2", "mu_utilisation",
    "fz_front_std_body_n", "fz_front_std_abs_n", "fz_front_std_hop_n",
    "fz_rear_std_body_n", "fz_rear_std_abs_n", "fz_rear_std_hop_n",
]


class _StatsOptions(BaseModel):
    model_config = _STRICT
    responses: list[str] = Field(default_factory=lambda: list(DEFAULT_RESPONSES),
                                 min_length=1)
    covariates: Literal["auto"] | list[str] = "auto"
    primary: str | None = None
    better: dict[str, Literal["lower", "higher"]] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _primary_compared(self) -> _StatsOptions:
        # unset (None): the report takes the corrected distance where it is compared, else
        # the first response (brake_campaign.report.analysis.analyse)
        if self.primary is not None and self.primary not in self.responses:
            raise PydanticCustomError(
                "primary_not_compared", "primary: '{primary}' is not one of the responses",
                {"primary": self.primary})
        return self

    @field_validator("responses")
    @classmethod
    def _known_responses(cls, names: list[str]) -> list[str]:
        # a response no run has was accepted and nothing compared, with exit 0
        return _runs_columns(names, "response", numeric=True)

    @field_validator("covariates")
    @classmethod
    def _known_covariates(cls, names: Literal["auto"] | list[str]
                          ) -> Literal["auto"] | list[str]:
        return names if names == "auto" else _runs_columns(names, "covariate", numeric=False)


def _runs_columns(names: list[str], what: str, *, numeric: bool) -> list[str]:
    """``names`` if each is a column of the runs table (``data_schema/tables.toml``; a
    response a numeric one), else a PydanticCustomError naming the first that is not."""
    columns = table_columns("runs")
    for name in names:
        spec = columns.get(name)
        if spec is None or (numeric and not spec.dtype.startswith(("float", "int"))):
            kind = "numeric column" if numeric else "column"
            hint = did_you_mean(name, columns) if len(name) <= 200 else ""
            raise PydanticCustomError("unknown_column", "{detail}", {
                "detail": f"{quote(name)} is no {kind} of the runs table{hint} (its columns "
                          "are data_schema/tables.toml's [runs])"})
    return names


class _ReportOptions(BaseModel):
    model_config = _STRICT


@cache
def _process_model() -> type[BaseModel] | None:
    """A strict model of :class:`~brake_campaign.process.ProcessOptions`."""
    hints = typing.get_type_hints(ProcessOptions)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(ProcessOptions):
        rng = OPTION_RANGES.get(f.name)
        if rng is None:
            fields[f.name] = (hints[f.name], f.default)
            continue
        constraints: dict[str, Any] = {("gt" if rng.lo_open else "ge"): rng.lo,
                                       ("lt" if rng.hi_open else "le"): rng.hi}
        if hints[f.name] is float:
            constraints["allow_inf_nan"] = False
        fields[f.name] = (hints[f.name], Field(f.default, **constraints))

    def ordered(model: BaseModel) -> BaseModel:
        for small, large in ORDERED_PAIRS:
            lo, hi = getattr(model, small), getattr(model, large)
            if not lo < hi:
                raise PydanticCustomError(
                    "ordered_options", "{small}: must be smaller than {large} ({hi}), found {lo}",
                    {"small": small, "large": large, "lo": repr(lo), "hi": repr(hi)})
        return model

    validators: dict[str, Any] = {"ordered": model_validator(mode="after")(ordered)}
    model: type[BaseModel] = create_model("ProcessOptionsModel", __config__=_STRICT,
                                          __validators__=validators, **fields)
    return model


#: pydantic's error types of a number outside its bounds (or not finite)
_RANGE_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal",
                 "finite_number")


def _range_text(step: str, key: str) -> str | None:
    """The allowed range of a numeric option, as the error message states it."""
    if step != "process":
        return None

    rng = OPTION_RANGES.get(key)
    return None if rng is None else rng.text()


def _step_model(step: str) -> type[BaseModel] | None:
    if step == "process":
        return _process_model()
    models: dict[str, type[BaseModel]] = {"ingest": _IngestOptions, "stats": _StatsOptions,
                                          "report": _ReportOptions}
    return models[step]


@dataclass(frozen=True)
class PipelineConfig:
    """A validated pipeline: the steps to run and each step's options (defaults filled in,
    except for ``process``, which holds only the options that are set).

    ``sources`` lists the files it was read from, the shipped one first.
    """

    steps: tuple[str, ...]
    options: Mapping[str, Mapping[str, Any]]
    sources: tuple[str, ...]
    description: str = ""

    def enabled(self, step: str) -> bool:
        """Whether ``step`` is one of the pipeline's steps."""
        return step in self.steps

    def step_config(self, step: str) -> dict[str, Any]:
        """Options of ``step`` as plain data (lists for tuples): what its cache key holds."""
        return _plain(dict(self.options.get(step, {})))


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _key(name: str) -> str:
    """A key of a user's file as a message shows it: as it is, escaped and cut short."""
    return quote(name, 80)[1:-1] if len(name) <= 80 else quote(name, 80)


def _hint(name: str, candidates) -> str:
    """``did_you_mean`` for a name of a user's file: none for a name no key is that long
    (difflib on a name of 300,000 characters takes seconds and says nothing)."""
    return did_you_mean(name, candidates) if len(name) <= 200 else ""


def _check_keys(data: Mapping[str, Any], *, file: Path) -> list[str]:
    """Problems with the top-level keys, the step names and the step tables' types."""
    problems = []
    for key, value in data.items():
        if key not in _TOP_KEYS:
            problems.append(f"{_key(key)}: unknown key{_hint(key, _TOP_KEYS)}")
        elif key in STEP_NAMES and not isinstance(value, dict):
            problems.append(f"{key}: expected a table [{key}], found {quote(value)}")
    steps = data.get("steps")
    if steps is not None:
        if not isinstance(steps, list) or not all(isinstance(s, str) for s in steps):
            problems.append(f"steps: expected a list of step names, found {quote(steps)}")
        else:
            for name in steps:
                if name not in STEP_NAMES:
                    problems.append(f"steps: unknown step {quote(name)}"
                                    + _hint(name, STEP_NAMES))
    if "description" in data and not isinstance(data["description"], str):
        problems.append(f"description: expected a string, found {quote(data['description'])}")
    return [describe(p, file=file) for p in problems]


def _option_problems(step: str, options: Mapping[str, Any], *, file: Path) -> list[str]:
    model = _step_model(step)
    if model is None:
        if options:
            return [describe(f"{step}: options given but the {step} step is not part of this "
                             "installation", file=file)]
        return []
    try:
        model.model_validate(dict(options))
    except ValidationError as err:
        lines = []
        for e in err.errors():
            path = _key(".".join(str(p) for p in (step, *e["loc"])))
            if e["type"] == "extra_forbidden":
                key = str(e["loc"][-1])
                lines.append(f"{path}: unknown key{_hint(key, model.model_fields)}")
            elif e["type"] == "missing":
                lines.append(f"{path}: missing required key")
            elif e["type"] in _RANGE_ERRORS and (
                    allowed := _range_text(step, str(e["loc"][-1]))) is not None:
                lines.append(f"{path}: expected a finite number in {allowed}, "
                             f"found {quote(e['input'])}")
            elif e["type"] in ("ordered_options", "primary_not_compared"):
                lines.append(f"{step}.{e['msg']}")
            else:
                lines.append(f"{path}: {e['msg']}, found {quote(e['input'])}")
        return [describe(line, file=file) for line in lines]
    return []


def _check_order(steps: list[str], *, file: Path) -> list[str]:
    problems = []
    if len(set(steps)) != len(steps):
        problems.append(f"steps: a step is named twice in {quote(steps)}")
    if "ingest" not in steps:
        problems.append("steps: 'ingest' is required (every other step reads its output)")
    for step in steps:
        need = REQUIRES.get(step)
        if need is not None and need not in steps:
            problems.append(f"steps: {step!r} needs {need!r} in the list")
    known = [s for s in STEP_NAMES if s in steps]
    if not problems and steps != known:
        problems.append(f"steps: steps run in the order {list(STEP_NAMES)!r}, found "
                        f"{quote(steps)}")
    return [describe(p, file=file) for p in problems]


def _merge(base: dict[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    merged = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in override.items():
        if key in STEP_NAMES and isinstance(value, dict):
            merged[key] = {**merged.get(key, {}), **value}
        else:
            merged[key] = value
    return merged


def _validated(data: dict[str, Any], sources: tuple[Path, ...]) -> PipelineConfig:
    last = sources[-1]
    problems = []
    steps = data.get("steps")
    if steps is None:
        problems.append(describe("steps: missing required key", file=last))
    else:
        problems += _check_order(list(steps), file=last)
    options: dict[str, dict[str, Any]] = {}
    for step in STEP_NAMES:
        given = data.get(step, {})
        if step == "process" and not given:
            options[step] = {}  # the defaults: no need to import the process code to know
            continue
        problems += _option_problems(step, given, file=last)
        model = _step_model(step)
        if model is None or problems:
            options[step] = {}
            continue
        # process: only the options set (its defaults are part of its code version)
        options[step] = model.model_validate(dict(given)).model_dump(
            exclude_unset=step == "process")
    if problems:
        raise ConfigError("\n".join(problems))
    return PipelineConfig(steps=tuple(steps or ()), options=options,
                          sources=tuple(str(p) for p in sources),
                          description=str(data.get("description", "")))


def shipped_pipeline(name: str = DEFAULT_PIPELINE) -> Path:
    """Path of a pipeline shipped with brake_campaign (``pipelines/<name>.toml``)."""
    path = resource_dir("pipelines") / f"{name}.toml"
    if not path.is_file():
        found = sorted(p.stem for p in resource_dir("pipelines").glob("*.toml"))
        raise ConfigError(describe(f"no shipped pipeline {name!r}" + did_you_mean(name, found),
                                   file=path, found=", ".join(found) or "none"))
    return path


def load_pipeline(path: str | PathLike[str] | None = None) -> PipelineConfig:
    """Read and validate a pipeline file (default: the shipped ``pipelines/nightly.toml``).

    Raises
    ------
    ConfigError
        The file cannot be read or is not TOML, or it names an unknown step or key (with a
        "did you mean" hint), a step without the step it needs, or an option of the wrong type.
    """
    file = Path(path) if path is not None else shipped_pipeline()
    data = read_toml(file, "the pipeline file")
    problems = _check_keys(data, file=file)
    if problems:
        raise ConfigError("\n".join(problems))
    return _validated(data, (file,))


def _raw(config: PipelineConfig) -> dict[str, Any]:
    out: dict[str, Any] = {"steps": list(config.steps), "description": config.description}
    for step, opts in config.options.items():
        out[step] = dict(opts)
    return out


def campaign_pipeline(base: PipelineConfig, campaign_dir: str | PathLike[str]
                      ) -> PipelineConfig:
    """``base`` with the campaign's ``pipeline.toml`` applied, if it has one.

    Raises
    ------
    CampaignLayoutError
        ``pipeline.toml`` links out of the campaign folder (refused unread, as the other
        campaign files are).
    ConfigError
        It is not valid, or names an unknown step or key.
    """
    file = optional_file(Path(campaign_dir), OVERRIDE_FILE)
    if file is None:
        return base
    data = read_toml(file, "the pipeline file")
    problems = _check_keys(data, file=file)
    for step in STEP_NAMES:
        if isinstance(data.get(step), dict):
            problems += _option_problems_keys_only(step, data[step], file=file)
    if problems:
        raise ConfigError("\n".join(problems))
    merged = _merge(_raw(base), data)
    return _validated(merged, (*(Path(s) for s in base.sources), file))


def _option_problems_keys_only(step: str, options: Mapping[str, Any], *, file: Path
                               ) -> list[str]:
    """Unknown keys of an override's step table (types are checked once merged)."""
    model = _step_model(step)
    known = model.model_fields if model is not None else {}
    return [describe(f"{step}.{_key(key)}: unknown key{_hint(key, known)}", file=file)
            for key in options if key not in known]
