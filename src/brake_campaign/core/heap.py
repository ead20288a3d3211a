"""Freed memory kept for the next array of a run, not handed back to the system at once.

glibc's malloc serves a block larger than its mmap threshold with pages mapped for that block
alone and unmaps them when it is freed; the threshold starts at 128 kB and follows the largest
such block freed so far (up to 32 MB), and the free top of the heap is handed back as soon as
it exceeds twice the threshold (glibc's ``mallopt(3)``: ``M_MMAP_THRESHOLD``,
``M_TRIM_THRESHOLD``). A run allocates and frees arrays of a few hundred kB to 16 MB
hundreds of times (a channel of 40,000 samples, the least-squares sums of 325 relaxation-length
pairs over a window), so the same memory can go back and forth: every page of it taken anew
is a page fault, and the system clears the page first. Whether it does depends on the order of
the allocations before: on a 40-run simulated campaign (20 s runs) processed one run after
the other, 4,900 page faults a run and 12 to 27 ms more CPU per run (of some 170 ms) in three
runs of it, in ``run_campaign`` between 77,000 and 234,000 faults for the 40 runs from one
run of it to the next.

:func:`keep_freed_memory` fixes the thresholds for the process: blocks up to 32 MB (glibc's
largest mmap threshold) come from the heap, and up to 128 MB of it that is free stays with the
process. On that campaign: 210 page faults a run one run after the other, 68,700 for the 40
runs in ``run_campaign`` every time, and the same peak resident memory within 1-2 %. Nothing
else does this for Python (it is two calls of glibc's ``mallopt`` through ctypes); elsewhere
than on glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import sys
from functools import cache

#: ``mallopt`` parameters (glibc's ``malloc.h``)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: blocks up to this size [bytes] come from the heap: glibc's largest mmap threshold on 64-bit
#: systems (``DEFAULT_MMAP_THRESHOLD_MAX``, 4 * 1024 * 1024 * sizeof(long))
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: free heap kept up to this size [bytes]: four of the largest blocks from the heap
TRIM_THRESHOLD_BYTES = 4 * MMAP_THRESHOLD_BYTES


@cache
def keep_freed_memory() -> bool:
    """Fix glibc malloc's thresholds for this process (module docs), once; False where the
    C library is not glibc or refuses."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and others: no glibc, nothing to tune
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # the trim threshold first: fixing the mmap threshold ends the dynamic adjustment of both
    return bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
                and mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))
