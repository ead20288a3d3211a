"""What the nightly's fork server loads before it forks a worker (:mod:`.executor`).

The per-run code (:mod:`brake_campaign.nightly.worker`, which imports the ingest and process
path) and its first-use costs: numba's start and the compiled kernels of the rim export's
parse and of the filters, loaded from numba's on-disk cache (or compiled, on the first night
after an install), and scipy.optimize for the mu-slip fit. Every worker forked afterwards
starts with them, so they are paid once per night, not once per worker, and while the driver
prepares the campaigns. The cyclic garbage collector is paused meanwhile and what is loaded
frozen (:func:`~brake_campaign.core.gc_pause.collector_paused`).
"""

from __future__ import annotations

from brake_campaign.core.gc_pause import collector_paused

with collector_paused():
    from brake_campaign.nightly.worker import warm_up

    warm_up()
