"""A node's heap gives back what a large request took (glibc malloc, set per process).

glibc serves an allocation above its mmap threshold (128 KiB) from its own mapping,
returned to the system when freed, but it raises that threshold to the size of each such
block freed (up to 32 MiB): after one answer, the megabyte signals of the next requests
(1.6 MB per signal at the plant's 200 000 samples) come from the heap arenas, one per
thread that allocates, and stay resident there (bench/memory.py measures what each node
keeps). Two ways out, one per kind of node:

- ``bound_heap()`` fixes the threshold at 128 KiB: every large block is unmapped when
  freed, at once. Right for nodes whose requests are seconds of work (a trial, an ILC
  goal, a trajectory set): the page faults of mapping each array anew cost little there,
  and the arenas stay free of the large blocks that small live objects would pin.
- ``bound_heap(reuse_pages=True)`` keeps glibc's adaptive threshold and starts a daemon
  thread that hands the arenas' free pages back (``malloc_trim``) once the heap has been
  at rest for half a second with more than ``TRIM_ABOVE_BYTES`` free: a request reuses
  the pages of the one before it, and a node at rest keeps none. Right for the
  feedforward server, which answers tens of requests a second in milliseconds: with the
  fixed threshold a one-axis answer computed in about twice the time, mapping, faulting
  in and unmapping its arrays.

Both limit the arenas to two (as MALLOC_ARENA_MAX would, without depending on the
environment). Elsewhere than glibc they do nothing."""
from __future__ import annotations

import ctypes
import ctypes.util
import threading
import time

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, M_ARENA_MAX = -1, -3, -8  # glibc malloc.h
MMAP_THRESHOLD_BYTES = 128 << 10
TRIM_THRESHOLD_BYTES = 128 << 10
ARENAS = 2
TRIM_PERIOD_S = 0.5
TRIM_ABOVE_BYTES = 8 << 20


class _MallInfo2(ctypes.Structure):  # glibc >= 2.33, struct mallinfo2
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def _libc():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt, libc.malloc_trim  # noqa: B018 - glibc's, or AttributeError
    except (OSError, AttributeError):
        return None
    if hasattr(libc, "mallinfo2"):
        libc.mallinfo2.restype = _MallInfo2
    return libc


def heap_bytes(libc) -> tuple[int, int] | None:
    """(bytes in use, bytes free) inside the arenas (mallinfo2's uordblks, fordblks);
    None without mallinfo2."""
    if not hasattr(libc, "mallinfo2"):
        return None
    info = libc.mallinfo2()
    return int(info.uordblks), int(info.fordblks)


def _trim_loop(libc) -> None:
    """Trim when the heap has been at rest for a period (the bytes in use unchanged)
    with more than TRIM_ABOVE_BYTES free: under load, trimming would only hand back the
    pages the next request faults in again. Without mallinfo2: every period."""
    last_in_use = None
    while True:
        time.sleep(TRIM_PERIOD_S)
        now = heap_bytes(libc)
        if now is None:
            libc.malloc_trim(0)
            continue
        in_use, free = now
        if in_use == last_in_use and free > TRIM_ABOVE_BYTES:
            libc.malloc_trim(0)
        last_in_use = in_use


_TRIMMING = threading.Event()  # set once the trim thread runs


def bound_heap(reuse_pages: bool = False) -> bool:
    """Two arenas, and large blocks unmapped when freed, or (``reuse_pages``) the free
    heap given back when at rest (module docstring); False when this is not glibc."""
    libc = _libc()
    if libc is None:
        return False
    options = [(M_ARENA_MAX, ARENAS)]
    if not reuse_pages:
        options += [(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES),
                    (M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)]
    if not all(libc.mallopt(option, value) == 1 for option, value in options):
        return False
    if reuse_pages and not _TRIMMING.is_set():
        _TRIMMING.set()
        threading.Thread(target=_trim_loop, args=(libc,), name="heap-trim",
                         daemon=True).start()
    return True
