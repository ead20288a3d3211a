"""glibc malloc's thresholds fixed: the memory freed by large arrays serves the next ones."""

import subprocess
import sys

import pytest

SCRIPT = """
import resource, sys
import numpy as np
from brake_campaign.core.heap import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory() is True
    assert keep_freed_memory() is True   # once per process; a second call changes nothing
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
def work():   # four 16 MB arrays at a time, then freed: 64 MB of free heap at its top
    arrays = [np.ones(2_000_000) for _ in range(4)]
    return sum(float(a.sum()) for a in arrays)
work()
before = faults()
for _ in range(10):
    work()
print(faults() - before)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_arrays_freed_and_taken_again_fault_their_pages_in_once_not_each_time():
    def faults(mode):
        out = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True,
                             text=True, check=True)
        return int(out.stdout)

    # by default the free heap beyond twice the largest block freed (32 MB) is handed back
    # each time, and its pages taken anew (some 1,800 faults of 4 kB pages each time here)
    assert faults("default") > 10 * 1000
    assert faults("keep") < 500
