"""A node's heap gives back what a large request took (glibc malloc, set per process).

glibc serves an allocation above its mmap threshold (128 KiB) from its own mapping,
returned to the system when freed, but it raises that threshold to the size of each such
block freed (up to 32 MiB): after one answer, the megabyte signals of the next requests
(1.6 MB per signal at the plant's 200 000 samples) come from the heap arenas, one per
thread that allocates, and stay resident there (bench/memory.py measures what each
node keeps). ``bound_heap()`` fixes the threshold at 128 KiB and the arenas at two (as
MALLOC_MMAP_THRESHOLD_ and
MALLOC_ARENA_MAX would, without depending on the environment); elsewhere than glibc it
does nothing."""
from __future__ import annotations

import ctypes
import ctypes.util

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, M_ARENA_MAX = -1, -3, -8  # glibc malloc.h
MMAP_THRESHOLD_BYTES = 128 << 10
TRIM_THRESHOLD_BYTES = 128 << 10
ARENAS = 2


def bound_heap() -> bool:
    """Fix glibc's mmap threshold (1 MiB), trim threshold (1 MiB) and arena count (2);
    False when this is not glibc."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return all(mallopt(option, value) == 1 for option, value in (
        (M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES), (M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES),
        (M_ARENA_MAX, ARENAS)))
