"""Keep freed memory in the process (glibc's malloc), so that the per-step
arrays (pair quantities, the PPE matrix: 0.1-4 MB each) reuse pages instead of
taking fresh ones from the kernel every step.

By default glibc serves allocations above a threshold (128 kB, raised as big
blocks are freed) with ``mmap`` and hands freed memory at the top of the heap
back to the kernel above 2x that. Each step then touches new zero pages: a
damBreakHu run to 0.4 s (d0 = 4 mm, 1753 steps) took 2.2 million page faults
and 37.8 s; with these settings 32 thousand and 34.4 s, the same peak memory
(222 MB) and bit-identical results (``benchmarks/README.md``).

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
