"""The README's promises: two one-line set-up commands first, and a DuckDB query that runs."""

import re

import duckdb

from brake_campaign.pipeline.campaign import run_campaign
from brake_campaign.synthetic.example_campaign import write_example_campaign
from conftest import REPO_ROOT

README = (REPO_ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_starts_with_the_two_one_line_commands():
    first_two = re.findall(r"```(\w*)\n(.*?)```", README, flags=re.S)[:2]
    assert [lang for lang, _ in first_two] == ["bash", "bash"]
    main_job, tests = (body.strip() for _, body in first_two)
    assert "\n" not in main_job and "\n" not in tests
    assert "brake-campaign demo" in main_job
    assert "pytest" in tests and "pip install" in tests
    for command in (main_job, tests):  # the tested versions (test_constraints.py)
        assert "pip install -q -c constraints.txt " in command


def test_the_readme_duckdb_query_runs_on_a_warehouse(tmp_path):
    root, truth = write_example_campaign(tmp_path, n_runs=2, duration_s=8.0)
    run_campaign(root, tmp_path / "demo" / "warehouse")
    (query,) = _blocks("sql")
    query = query.replace("demo/warehouse", str(tmp_path / "demo" / "warehouse"))
    rows = duckdb.sql(query).fetchall()
    assert sorted(r[1] for r in rows) == ["hard", "soft"]
    by_strategy = {r[1]: r[3] for r in rows}
    for run in truth:  # one run per strategy: the mean is that run's corrected distance
        corrected = run.braking_distance_m * (100 / 3.6 / run.initial_speed_mps) ** 2
        assert abs(by_strategy[run.strategy] - corrected) < 0.15
