"""``python -m brake_campaign``: the ``brake-campaign`` command."""

import sys

from brake_campaign.cli import main

sys.exit(main())
