"""One BLAS thread while a run is read and processed.

numpy and scipy each ship an OpenBLAS that starts a thread per core. A run's least-squares
fits and products are small (a few hundred to a few thousand rows, a handful of columns), too
small to gain from a second thread, and after each call that did use one, OpenBLAS's idle
threads keep waiting in a ``sched_yield`` loop for a while (OpenBLAS issues 1560 and 4496)
instead of sleeping: CPU that does nothing, taken from the other worker of a night or from the
run's own store thread. On a 40-run simulated campaign (20 s runs) that waiting was a quarter
of ``run_campaign``'s CPU: 10.5 s with a thread per core on a 2-core machine, 8.0 s with
one, and the same tables to the byte. With one thread a run's figures also no longer depend on
how many cores the machine has (a product split over threads may sum in another order).

:func:`one_blas_thread` limits every BLAS library loaded in the process to one thread for a
block, through threadpoolctl (the joblib project's library for it, which scikit-learn uses),
and gives back the previous limits on leaving; the libraries are looked up once per process
(about 5 ms of CPU), the limit itself costs microseconds.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from typing import Any


@cache
def _controller() -> Any:
    """The BLAS libraries of this process (numpy's and scipy's), as threadpoolctl sees them."""
    # scipy's OpenBLAS is loaded with scipy.linalg, which a run's code imports in any case;
    # the controller sees only the libraries loaded when it is made
    # start-up: +125 ms CPU if at the top (median of 5 fresh processes)
    import scipy.linalg  # noqa: F401

    # start-up: +2 ms CPU if at the top (median of 5 fresh processes)
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Limit numpy's and scipy's BLAS to one thread for the block (see the module docs)."""
    with _controller().limit(limits=1, user_api="blas"):
        yield
