"""Freed memory stays in the process (sphfoam/memory.py): a step's arrays reuse
pages instead of faulting in fresh ones."""
import platform
import subprocess
import sys

import pytest

FAULTS = """
import resource, sys
import numpy as np
if sys.argv[1] == "keep":
    from sphfoam.memory import keep_freed_memory
    assert keep_freed_memory()
def step():                 # ten 2 MB arrays live at once, then freed: a step's pair arrays
    arrays = [np.ones(2_000_000 // 8) for _ in range(10)]
    del arrays
step(); step()              # warm up: the heap grows once
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    step()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
                    reason="glibc's malloc only")
def test_freed_arrays_reuse_their_pages():
    def faults(mode):
        out = subprocess.run([sys.executable, "-c", FAULTS, mode], capture_output=True, text=True, check=True)
        return int(out.stdout)

    default, kept = faults("default"), faults("keep")
    pages = 5 * 10 * 2_000_000 // 4096
    # glibc's defaults: the freed heap top goes back to the kernel (this assumes no
    # MALLOC_* variables and no preloaded allocator: it checks the test's premise)
    assert default > pages / 2
    assert kept < pages / 20
