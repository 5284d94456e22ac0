"""Keep freed memory in the process (glibc's malloc), so that the per-step
arrays (pair quantities, the PPE matrix: 0.1-4 MB each) reuse pages instead of
taking fresh ones from the kernel every step.

By default glibc serves allocations above a threshold (128 kB, raised as big
blocks are freed) with ``mmap`` and hands freed memory at the top of the heap
back to the kernel above 2x that. Each step then touches new zero pages: the
damBreakHu run to 1 s (d0 = 4 mm, 4095 steps) took 5.3 million page faults
and a 96.5 s time loop; with these settings 33 thousand and 88.8 s, the same
peak memory (224 MB) and bit-identical results (``benchmarks/README.md``).

A no-op where the C library is not glibc (macOS, Windows, musl)."""
from __future__ import annotations

import ctypes
import ctypes.util

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 32 * 1024 * 1024     # glibc's largest on 64-bit: blocks below it come from the heap
TRIM_THRESHOLD = 1024 * 1024 * 1024   # give memory back only above 1 GB of free heap top


def keep_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds; True if the C library took them."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
