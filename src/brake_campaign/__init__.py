"""brake_campaign: analysis pipeline for ABS full-braking test campaigns.

For ad-hoc exploration::

    import brake_campaign
    wh = brake_campaign.open_warehouse("warehouse/")
    wh.runs                      # one row per run (pandas DataFrame)
    wh.signals("r001")           # the run's canonical channels on its 2 kHz grid
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from brake_campaign.errors import BrakeCampaignError

__version__ = "0.1.0"
__all__ = ["BrakeCampaignError", "open_warehouse", "__version__"]

if TYPE_CHECKING:
    from brake_campaign.warehouse import open_warehouse


def __getattr__(name: str) -> Any:
    # the warehouse pulls in pyarrow.dataset; import it only when it is asked for
    if name == "open_warehouse":
        from brake_campaign.warehouse import open_warehouse

        return open_warehouse
    raise AttributeError(f"module 'brake_campaign' has no attribute {name!r}")
