"""The levers section: which lever a strategy moved, said only where the decision rule
shows it (behind a verdict that shows a difference)."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from brake_campaign.report import build_campaign_report
from brake_campaign.report.levers import PHI, lever_sentences
from brake_campaign.stats import LEVER_RESPONSES
from brake_campaign.stats.compare import compare_strategies
from brake_campaign.stats.decision import decide
from report_fakes import write_fake_campaign

N = 12
DISTANCE = "braking_distance_corrected_m"
RESPONSES = (DISTANCE, "deceleration_centroid_ratio", "mean_deceleration_onset_mps2",
             "mu_utilisation", "fz_front_std_abs_n")


def _runs(seed: int = 5) -> pd.DataFrame:
    """Strategies with known levers: ``early`` moves braking force earlier (phi -2 %),
    ``harder`` raises the mean deceleration (+3 %, and the utilisation), ``both`` does both,
    ``none`` neither; the distance follows by s = phi v0^2 / a. ``phantom`` moves phi as
    ``early`` does but not the distance: its lever stays behind the closed gate."""
    rng = np.random.default_rng(seed)
    effects = {"hard": (0.0, 0.0), "early": (-0.02, 0.0), "harder": (0.0, 0.03),
               "both": (-0.02, 0.03), "none": (0.0, 0.0), "phantom": (-0.02, 0.0)}
    rows = []
    for s, (d_phi, d_a) in effects.items():
        moved = (1 + d_phi) / (1 + d_a) if s != "phantom" else 1.0
        for i in range(N):
            rows.append({
                "run_id": f"{s}{i:02d}", "strategy": s,
                DISTANCE: 38.0 * moved + rng.normal(0, 0.12),
                "deceleration_centroid_ratio": 0.5 * (1 + d_phi) + rng.normal(0, 0.0015),
                "mean_deceleration_onset_mps2": 9.6 * (1 + d_a) + rng.normal(0, 0.05),
                "mu_utilisation": 0.92 + (0.02 if d_a else 0.0) + rng.normal(0, 0.004),
                "fz_front_std_abs_n": 100.0 * (1.5 if s == "early" else 1.0)
                                      + rng.normal(0, 5.0)})
    return pd.DataFrame(rows)


def _decision(seed: int = 5):
    runs = _runs(seed)
    return decide({r: compare_strategies(runs, r, baseline="hard", covariates=[])
                   for r in RESPONSES})


def test_each_strategy_gets_the_lever_it_moved():
    sentences = {s.split(" against ")[0]: s for s in lever_sentences(_decision())}
    assert set(sentences) == {"early", "harder", "both", "none", "phantom"}
    assert re.search(r"moved braking force earlier \(φ \u2212[12]\.[0-9] %\)", sentences["early"])
    assert "time-average" not in sentences["early"]
    # the band was planted +50 %
    assert re.search(r"wheel loads \(exploratory\): Wheel-load std 3-8 Hz, front up "
                     r"\+(4[5-9]|5[0-5])\.[0-9] %", sentences["early"])
    assert re.search(r"raised the time-average of the braking force \(ā \+[234]\.[0-9] %\)",
                     sentences["harder"])
    assert "φ" not in sentences["harder"]
    assert "used more of the friction available" in sentences["harder"]
    both = sentences["both"]
    assert "moved braking force earlier" in both and "raised the time-average" in both
    # s = phi v0^2 / a: -2 % and +3 % make about -5 %
    implied = re.search(r"move the distance by about ([-+\u22120-9.]+) %", both).group(1)
    assert float(implied.replace("\u2212", "-")) == pytest.approx(-5.0, abs=1.0)
    for s in ("none", "phantom"):  # no difference in the distance: nothing tested
        assert sentences[s] == (f"{s} against hard: the corrected distance shows no "
                                "difference, so its levers were not tested (a lever that "
                                "moved without moving the distance is not named).")


def test_a_lever_is_named_exactly_where_the_decision_rule_shows_it():
    """Checked against the rule's own tests, whatever the draw."""
    for seed in range(4):
        decision = _decision(seed)
        for sentence in lever_sentences(decision):
            strategy = sentence.split(" against ")[0]
            named = set(decision.named(strategy)["response"])
            for response, words in ((PHI, "braking force e"), ("mean_deceleration_onset_mps2",
                                                               "time-average")):
                assert (words in sentence) == (response in named), (seed, sentence)
        t = decision.tests
        assert not t[(t["strategy"] == "phantom") & (t["family"] != "primary")]["tested"].any()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("warehouse")
    fake = write_fake_campaign(root, n_runs=12, duration_s=6.0)
    out = tmp_path_factory.mktemp("report") / "report.html"
    # the plain page: its run specs are JSON to read here (the compressed one's are tested in
    # test_report_payload)
    info = build_campaign_report(fake.root, fake.campaign_id, out, n_resamples=49, compress=False,
                                 responses=("braking_distance_corrected_m",
                                            *LEVER_RESPONSES))
    return info, out.read_text(encoding="utf-8")


def _section(html: str, key: str) -> str:
    start = html.index(f'<section id="sec-{key}"')
    return html[start:html.index("</section>", start)]


def test_the_report_has_the_levers_section(report):
    info, html = report
    levers = _section(html, "levers")
    for title in ("The levers by strategy", "Friction per wheel",
                  "Wheel-load dynamics per wheel", "Adjusted contrasts of the levers",
                  "Which lever each strategy moved", "The tests of the decision rule",
                  "Contrasts of the levers, each on its own"):
        assert title in levers
    assert levers.count('class="plotly-graph-div"') == 4
    # the sentences come first, before the figures
    assert levers.index("Which lever each strategy moved") < levers.index("plotly-graph-div")
    # the fake's soft lengthens the distance: its levers are tested; wlc keeps two runs
    # only, its distance shows no difference: not tested
    assert "soft against hard: " in levers
    assert "wlc against hard: the corrected distance shows no difference, so its levers " \
           "were not tested" in levers
    assert "Levers not compared" not in levers and info.unavailable == ()
    # the lever responses stay out of the headline and of the outcome blocks
    assert {h["response"].split(" [")[0] for h in info.headline} == {
        "Corrected braking distance"}
    comparison = _section(html, "comparison")
    assert "Deceleration centroid ratio" not in comparison


def test_every_run_figure_carries_the_wheel_forces_and_its_curves(report):
    _, html = report
    specs = re.findall(r'<script type="application/json" id="run-spec-\d+">(.*?)</script>',
                       html, re.S)
    assert specs
    for spec in specs:
        for name in ("Fz FL", "F_B RR", "mu RL", "mu(slip) FR", "fitted curve FL",
                     "fitted curve RR"):
            assert f'"name":"{name}"' in spec


def test_the_tire_table_shows_intervals_and_says_where_one_is_a_bound_only():
    import pandas as pd

    from brake_campaign.report.levers import tire_table

    rows = []
    for i in range(3):
        row = {"strategy": "hard"}
        for w in ("fl", "fr", "rl", "rr"):
            row.update({f"mu_max_{w}": 1.0 + 0.01 * i, f"mu_max_lo_{w}": 0.98 + 0.01 * i,
                        f"mu_max_hi_{w}": 1.02 + 0.01 * i, f"slip_opt_pooled_{w}": 0.12,
                        f"slip_opt_pooled_lo_{w}": 0.11,
                        f"slip_opt_pooled_hi_{w}": 0.13 if w != "rr" else float("nan"),
                        f"slip_opt_pooled_runs_{w}": 3.0})
        rows.append(row)
    table = tire_table(pd.DataFrame(rows), ["hard"]).set_index("wheel")
    assert table.loc["FL", "mu_max"] == pytest.approx(1.01)
    assert table.loc["FL", "mu_max 95 %"] == "[0.990, 1.030]"
    assert table.loc["FL", "slip_opt 95 %"] == "[0.110, 0.130]"
    assert table.loc["RR", "slip_opt 95 %"] == ">= 0.110"     # a lower bound only
