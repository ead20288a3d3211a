"""Campaign-level QC findings: what the runs together show that no run alone does.

A finding is a check on the campaign as a whole (the latency estimates sit at the search's
bound in most runs, the runs scatter beyond their uncertainties, a calibration disagrees with
the campaign's own estimate, the taped stop positions disagree with the distances); it names
what it saw with its figures, the cause it suggests and what the processing did about it (an
interval widened by the measured scatter, a fallback). :func:`brake_campaign.process.pooling
.pool_runs` makes them; they travel with the runs table, one line per finding in the column
``campaign_qc`` of every row (the same text in each, so that any run's row tells), and
:func:`findings_of` reads them back for the report's first screen.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import pandas as pd

#: every finding's code and what it is about
FINDING_CODES: dict[str, str] = {
    "latency_at_bound": "the Correvit latency's estimate sits at the search bound in most runs",
    "latency_height_scatter": "the runs' latency and height estimates scatter beyond their "
                              "uncertainties (Birge ratio)",
    "latency_not_estimated": "no run gave a latency estimate: its prior range is carried",
    "height_calibration_disagrees": "the campaign's height sensitivity differs from the "
                                    "vehicle.toml calibration",
    "latency_calibration_disagrees": "the campaign's latency differs from the vehicle.toml "
                                     "calibration",
    "height_unbounded": "the height sensitivity is neither calibrated, estimated nor bounded",
    "factor_scatter": "a test day's calibration factors disagree beyond their uncertainties",
    "edge_fit_failed": "the light barrier's front-end fit failed in most runs",
    "light_barrier_prior_off": "the pulses of most runs contradict the light barrier's "
                               "calibration",
    "stop_position_check": "the taped stop positions and the measured distances disagree",
    "vbox_disagrees": "the accelerometer's and the VBOX's estimates of the Correvit's latency "
                      "and height sensitivity disagree",
}
COLUMN = "campaign_qc"


@dataclass(frozen=True)
class Finding:
    """One finding: its code (:data:`FINDING_CODES`), what was seen, the suggested cause and
    what the processing did."""

    code: str
    seen: str
    cause: str
    action: str

    def __post_init__(self) -> None:
        if self.code not in FINDING_CODES:
            raise KeyError(f"unknown campaign QC code {self.code!r}; known: "
                           f"{sorted(FINDING_CODES)}")

    def line(self) -> str:
        """``"<code>: <seen>. Suggested cause: <cause>. <action>."``, one line."""
        return f"{self.code}: {self.seen}. Suggested cause: {self.cause}. {self.action}."


def encode(findings: Iterable[Finding]) -> str:
    """The column's text: one line per finding."""
    return "\n".join(f.line() for f in findings)


def findings_frame(findings: Iterable[Finding]) -> pd.DataFrame:
    """The findings as rows ``code, severity, finding`` (the report's first screen's form)."""
    return pd.DataFrame([{"code": f.code, "severity": "warn",
                          "finding": f"{f.seen}. Suggested cause: {f.cause}. {f.action}."}
                         for f in findings], columns=["code", "severity", "finding"])


def findings_of(runs: pd.DataFrame) -> list[Finding]:
    """The campaign's findings from its runs table (none where the column is absent)."""
    if COLUMN not in runs.columns:
        return []
    texts = [t for t in runs[COLUMN] if isinstance(t, str) and t]
    if not texts:
        return []
    out = []
    for line in texts[0].split("\n"):
        code, _, rest = line.partition(": ")
        seen, _, tail = rest.partition(". Suggested cause: ")
        cause, _, action = tail.partition(". ")
        if code in FINDING_CODES:
            out.append(Finding(code, seen, cause, action.rstrip(".")))
    return out
