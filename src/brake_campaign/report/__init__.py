"""Self-contained HTML reports of braking campaigns, and the nightly index of them.

``build_campaign_report(warehouse_root, campaign_id, out_path)`` writes one page per campaign
(plotly.js and the figures' data embedded compressed and inflated by the browser, per-run
figures drawn on demand, every input string escaped);
``build_index(warehouse_root, out_path, reports)`` lists the night's reports with their
headlines. Templates and static files live in the shipped ``reports/`` folder.
"""

from __future__ import annotations

from brake_campaign.errors import ReportError
from brake_campaign.report.build import ReportInfo, build_campaign_report, build_index
from brake_campaign.report.report import Report

__all__ = ["Report", "ReportError", "ReportInfo", "build_campaign_report", "build_index"]
