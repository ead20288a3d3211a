"""Ingest + process on an analytic example campaign: metrics land in the runs table."""

import numpy as np
import pytest

from brake_campaign import open_warehouse
from brake_campaign.cli import main
from brake_campaign.synthetic.example_campaign import write_example_campaign


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaigns")
    root, truth = write_example_campaign(out, n_runs=3, duration_s=9.0, seed=5)
    wh = out / "wh"
    code = main(["process", str(root), "--warehouse", str(wh)])
    return open_warehouse(wh), truth, code


def test_process_command_fills_the_public_metric_columns(processed):
    wh, truth, code = processed
    assert code == 0
    runs = wh.runs.set_index("run_id")
    for run in truth:
        row = runs.loc[run.run_id]
        assert row["process_status"] == "ok"
        assert row["calibration_factor"] == pytest.approx(1 / run.correvit_scale, rel=1e-3)
        assert row["initial_speed_mps"] == pytest.approx(run.initial_speed_mps, rel=2e-3)
        assert row["braking_distance_m"] == pytest.approx(run.braking_distance_m, abs=0.15)
        assert row["mfdd_mps2"] == pytest.approx(run.deceleration_mps2, rel=0.02)
        for name in ("braking_distance_corrected_m", "velocity_integral_m2ps",
                     "braking_distance_uncertainty_m", "stopping_time_s", "abs_cycles_fl"):
            assert np.isfinite(row[name]), name


def test_derived_channels_and_events_are_stored(processed):
    wh, truth, _ = processed
    derived = wh.derived(truth[0].run_id)
    assert len(derived) > 10_000
    units = wh.units(truth[0].run_id, table="derived")
    assert any(u == "m/s" for u in units.values())
    events = wh.events
    assert set(events["run_id"]) == {r.run_id for r in truth}


def test_every_runs_column_the_pipeline_writes_is_documented_in_tables_toml(processed):
    from brake_campaign.core.schema import table_columns

    wh, _, _ = processed
    documented = table_columns("runs")
    # campaign_id is the partition column, not stored inside the files (tables.toml's header)
    undocumented = sorted(set(wh.runs.columns) - set(documented) - {"campaign_id"})
    assert undocumented == []
    assert all(documented[c].description for c in wh.runs.columns if c in documented)


def test_process_applies_the_campaigns_pipeline_toml_as_the_nightly_does(tmp_path):
    # process ignored pipeline.toml: the same campaign gave two runs tables (process, nightly)
    from brake_campaign.pipeline.campaign import run_campaign
    from brake_campaign.process.options import ProcessOptions

    root, _ = write_example_campaign(tmp_path / "c", n_runs=1, duration_s=6.0, seed=5)
    default = run_campaign(root, tmp_path / "wh0").runs.set_index("run_id")
    (root / "pipeline.toml").write_text("[process]\nmfdd_start_fraction = 0.6\n",
                                        encoding="utf-8")
    assert main(["process", str(root), "--warehouse", str(tmp_path / "wh1")]) == 0
    tuned = open_warehouse(tmp_path / "wh1").runs.set_index("run_id")
    given = run_campaign(root, tmp_path / "wh2",
                         process_options=ProcessOptions(mfdd_start_fraction=0.6)
                         ).runs.set_index("run_id")
    np.testing.assert_array_equal(tuned["mfdd_mps2"], given.loc[tuned.index, "mfdd_mps2"])
    assert not np.allclose(tuned["mfdd_mps2"], default.loc[tuned.index, "mfdd_mps2"])
    (root / "pipeline.toml").write_text("[process]\nmfdd_start_fracton = 0.6\n", encoding="utf-8")
    for command in ("ingest", "process"):
        assert main([command, str(root), "--warehouse", str(tmp_path / "wh3")]) == 2


def test_a_runs_sheet_row_and_weather_are_those_of_its_own_start(tmp_path):
    import pandas as pd

    from brake_campaign.campaign.weather import weather_at
    from brake_campaign.pipeline.context import load_context
    from brake_campaign.pipeline.process_step import runsheet_row, weather_at_start

    root, _ = write_example_campaign(tmp_path, n_runs=3, duration_s=8.0, seed=3)
    ctx = load_context(root)
    table = ctx.layout.runsheet.table
    for i, run_id in enumerate(table["run_id"]):
        row = runsheet_row(ctx, run_id)
        assert row["run_id"] == run_id and row["start_utc"] == table["start_utc"].iloc[i]
        alone = weather_at(ctx.weather, pd.DatetimeIndex([row["start_utc"]]))
        # the first run interpolates every start at once, the others look theirs up
        assert weather_at_start(ctx, row) == {c: float(alone[c].iloc[0])
                                              for c in ("wind_speed_mps", "wind_dir_deg",
                                                        "air_temp_degc", "air_pressure_hpa",
                                                        "rel_humidity_pct")}
    assert ctx.weather_at_starts is not None and len(ctx.weather_at_starts) == 3
    assert runsheet_row(ctx, "r999") == {"run_id": "r999"}
    # a row from elsewhere than the sheet: its own start
    later = {"start_utc": table["start_utc"].iloc[0] + pd.Timedelta(seconds=30)}
    alone = weather_at(ctx.weather, pd.DatetimeIndex([later["start_utc"]]))
    assert weather_at_start(ctx, later)["air_temp_degc"] == float(alone["air_temp_degc"].iloc[0])
