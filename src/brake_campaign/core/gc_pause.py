"""Python's cyclic garbage collector paused while a process loads the code it keeps.

The imports of the pipeline's code (pandas, scipy, asammdf, numba, the package) allocate a few
hundred thousand objects that live as long as the process; each full collection during the
imports walks all of them and frees nothing: 0.45 s of the nightly fork server's 1.7 s of CPU
(``benchmarks/bench_nightly.py``), 0.23 s of the 1.0 s that the ``ingest`` command's imports
take. :func:`collector_paused` pauses the collector while a block loads code and then freezes
what is loaded (:func:`gc.freeze`): those objects are left out of every later collection, in
this process and in the processes forked from it, which then do not write to the pages that
hold them either (the copy-on-write sharing that CPython's documentation of :func:`gc.freeze`
describes for a pre-forking server). Only for blocks that load code: data made meanwhile
would stay uncollected for the life of the process.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector for the block, then freeze what it loaded (module
    docs); a collector already paused stays paused."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if was_enabled:
            gc.enable()
