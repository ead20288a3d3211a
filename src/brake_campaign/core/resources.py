"""Locate the data folders that ship with the package.

``data_schema/``, ``pipelines/`` and ``reports/`` live at the top of the repository and are
copied into the wheel as ``brake_campaign/<name>/``. An editable install finds them in the
repository, an installed wheel inside the package.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from brake_campaign.errors import BrakeCampaignError

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # brake_campaign/
SHIPPED_DIRS = ("data_schema", "pipelines", "reports")


@cache
def resource_dir(name: str) -> Path:
    """Return the folder of a shipped resource (``data_schema``, ``pipelines``, ``reports``)."""
    if name not in SHIPPED_DIRS:
        raise BrakeCampaignError(f"unknown resource folder {name!r}; one of {SHIPPED_DIRS}")
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parents[1] / name):
        if candidate.is_dir():
            return candidate
    raise BrakeCampaignError(
        f"resource folder {name!r} not found beside {_PACKAGE_DIR}: the package is incomplete"
    )
