"""The report in a real browser: headless Debian Chromium driven by Playwright.

Every top-level figure must render (plotly SVG roots counted against the report's own
``data-figure-count``), a run's collapsed figure must draw at its full size when opened, the
console must stay free of errors and the hostile run-sheet remark must open no dialog. A
screenshot goes to ``artifacts/`` (gitignored) for CI to keep.

Needs ``/usr/bin/chromium`` (``apt-get install -y chromium``): skipped without it, except in
CI (``CI`` set), where its absence fails the test.
"""

from __future__ import annotations

import shutil

import pytest

from brake_campaign.report import build_campaign_report
from helpers import ARTIFACTS, CHROMIUM, TOP_LEVEL_RENDERED, browser_unavailable
from report_fakes import write_fake_campaign

pytestmark = pytest.mark.browser

N_RUNS = 12


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("warehouse")
    fake = write_fake_campaign(root, n_runs=N_RUNS, duration_s=6.0)
    out = tmp_path_factory.mktemp("report") / "report.html"
    info = build_campaign_report(fake.root, fake.campaign_id, out, n_resamples=49)
    return info, fake


@pytest.mark.slow
def test_report_renders_in_chromium(page, report):
    info, fake = report
    page.goto(info.path.as_uri(), wait_until="load")
    expected = int(page.get_attribute("#report", "data-figure-count"))
    assert expected == info.figure_count > 0
    page.wait_for_function(f"() => ({TOP_LEVEL_RENDERED})() >= {expected}", timeout=30_000)
    assert page.evaluate(TOP_LEVEL_RENDERED) == expected
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "report_screenshot.png"))

    # the run with the hostile remark: collapsed, drawn at full size when opened
    run = f"#run-{fake.hostile_run}"
    assert page.evaluate(f"document.querySelector('{run}').open") is False
    assert page.locator(f"{run} .js-plotly-plot").count() == 0
    page.click(f"{run} > summary")
    page.wait_for_selector(f"{run} .run-figure svg.main-svg", timeout=15_000)
    box = page.locator(f"{run} .run-figure").bounding_box()
    assert box is not None and box["width"] > 600 and box["height"] > 1000
    drawn = page.locator(f"{run} .js-plotly-plot").count()
    assert drawn == int(page.get_attribute(run, "data-figure-count")) == 1
    assert page.locator(f"{run} .js-plotly-plot g.trace").count() >= 10
    remark = page.inner_text(f"{run} .remarks")
    assert "<script>alert(1)</script>" in remark and "<img src=x" in remark
    page.locator(run).screenshot(path=str(ARTIFACTS / "report_run_screenshot.png"))

    # closing and reopening resizes, does not redraw or fail
    page.click(f"{run} > summary")
    page.click(f"{run} > summary")
    page.wait_for_timeout(200)
    assert page.locator(f"{run} .js-plotly-plot").count() == 1

    assert page.dialogs == []
    assert page.problems == []


@pytest.mark.slow
def test_open_all_draws_every_run_and_the_failed_run_says_why(page, report):
    info, fake = report
    page.goto(info.path.as_uri(), wait_until="load")
    page.click("button.toggle-all[data-open='1']")
    n = info.run_figure_count
    page.wait_for_function(
        f"() => document.querySelectorAll('details.run .run-figure svg.main-svg').length "
        f">= {n}", timeout=60_000)
    failed = page.inner_text(f"#run-{fake.failed_run}")
    assert "no signals of this run" in failed and "truncated <file>" in failed
    assert page.dialogs == []
    assert page.problems == []


@pytest.mark.slow
def test_index_opens_without_errors(page, report, tmp_path):
    from brake_campaign.report import build_index

    info, fake = report
    index = build_index(fake.root, info.path.parent / "index.html", [info])
    page.goto(index.as_uri(), wait_until="load")
    link = page.locator("a", has_text=fake.campaign_id)
    assert link.count() == 1
    link.click()
    page.wait_for_load_state("load")
    assert page.url == info.path.as_uri()
    assert page.problems == []


def test_chromium_is_the_debian_one():
    if not CHROMIUM.is_file():
        browser_unavailable(f"headless Chromium not found at {CHROMIUM}")
    assert shutil.which(str(CHROMIUM)) is not None
