"""pipelines/nightly.toml and a campaign's pipeline.toml: strict, merged, with hints."""

from __future__ import annotations

import pytest

from brake_campaign.errors import ConfigError
from brake_campaign.pipeline.config import (
    STEP_NAMES,
    campaign_pipeline,
    load_pipeline,
    shipped_pipeline,
)


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_the_shipped_pipeline_names_every_step_with_its_options():
    config = load_pipeline()
    assert config.steps == STEP_NAMES
    assert config.step_config("stats") == {
        "responses": ["braking_distance_corrected_m", "velocity_integral_corrected_m2ps",
                      "mfdd_mps2"],
        "covariates": "auto"}
    assert config.step_config("process") == {}  # every process option at its default
    assert config.sources == (str(shipped_pipeline()),)


def test_a_campaign_overrides_only_what_it_names(tmp_path):
    _write(tmp_path / "pipeline.toml", '[process]\nk_bound_fraction = 0.05\n'
                                       '[stats]\ncovariates = ["initial_speed_kmh"]\n')
    config = campaign_pipeline(load_pipeline(), tmp_path)
    assert config.step_config("process") == {"k_bound_fraction": 0.05}
    assert config.step_config("stats")["covariates"] == ["initial_speed_kmh"]
    assert len(config.step_config("stats")["responses"]) == 3  # kept from the shipped file
    assert config.sources[-1] == str(tmp_path / "pipeline.toml")
    assert campaign_pipeline(load_pipeline(), tmp_path / "none") == load_pipeline()


def test_steps_are_replaced_as_a_whole(tmp_path):
    _write(tmp_path / "pipeline.toml", 'steps = ["ingest", "process"]\n')
    config = campaign_pipeline(load_pipeline(), tmp_path)
    assert config.steps == ("ingest", "process")
    assert not config.enabled("report")


@pytest.mark.parametrize("text, message", [
    ('[prosess]\n', r"prosess: unknown key; did you mean 'process'\?"),
    ('[process]\nk_bound_fractoin = 0.05\n',
     r"process.k_bound_fractoin: unknown key; did you mean 'k_bound_fraction'\?"),
    ('[stats]\nresponse = ["mfdd_mps2"]\n',
     r"stats.response: unknown key; did you mean 'responses'\?"),
    ('steps = ["ingest", "proces"]\n', r"unknown step 'proces'; did you mean 'process'\?"),
])
def test_unknown_keys_are_errors_with_a_hint(tmp_path, text, message):
    _write(tmp_path / "pipeline.toml", text)
    with pytest.raises(ConfigError, match=message) as err:
        campaign_pipeline(load_pipeline(), tmp_path)
    assert str(tmp_path / "pipeline.toml") in str(err.value)


@pytest.mark.parametrize("text, message", [
    ('[process]\nk_bound_fraction = "3 %"\n', r"process.k_bound_fraction: Input should be a "
                                             r"valid number, found '3 %'"),
    ('[process]\nfx_inversion = "magic"\n', r"process.fx_inversion: Input should be"),
    ('[stats]\nresponses = []\n', r"stats.responses: List should have at least 1 item"),
    ('steps = ["process"]\n', r"'ingest' is required"),
    ('steps = ["ingest", "stats"]\n', r"'stats' needs 'process'"),
    ('steps = ["ingest", "report", "process"]\n', r"steps run in the order"),
    ('steps = "ingest"\n', r"expected a list of step names"),
    ('[stats\n', r"not valid TOML"),
])
def test_wrong_values_are_errors_naming_the_key(tmp_path, text, message):
    _write(tmp_path / "pipeline.toml", text)
    with pytest.raises(ConfigError, match=message):
        campaign_pipeline(load_pipeline(), tmp_path)


def test_a_pipeline_file_of_its_own(tmp_path):
    path = _write(tmp_path / "night.toml", 'steps = ["ingest"]\n')
    assert load_pipeline(path).steps == ("ingest",)
    with pytest.raises(ConfigError, match="steps: missing required key"):
        load_pipeline(_write(tmp_path / "empty.toml", ""))
    with pytest.raises(ConfigError, match="cannot read the pipeline file"):
        load_pipeline(tmp_path / "absent.toml")
