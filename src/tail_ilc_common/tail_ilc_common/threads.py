"""How many threads a node's numerical libraries may use.

Each node of the graph computes on small inputs (one trajectory), and the graph shares a
few cores: with the libraries' default of one thread per core in each pool (numpy's
OpenBLAS, torch's OpenMP, numba's OpenMP layer), whose threads keep spinning after their
work, the nodes take cores from each other (a sim trial costs about twice its CPU
time with numba's two threads: bench/sim.py). ``limit_compute_threads(1)`` keeps a node
to one.
"""
from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager


def limit_compute_threads(n: int) -> None:
    """At most ``n`` threads in every BLAS/OpenMP pool of this process (0 = leave them):
    the BLAS libraries loaded (threadpoolctl), and torch's and numba's pools if this
    process has imported them (neither is imported here)."""
    if n <= 0:
        return
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)
    if "numba" in sys.modules:
        numba = sys.modules["numba"]
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


@contextmanager
def compute_threads(n: int) -> Iterator[None]:
    """``limit_compute_threads(n)`` for a block, restoring the previous limits after."""
    import torch
    from threadpoolctl import threadpool_limits

    before = torch.get_num_threads()
    with threadpool_limits(limits=n):
        torch.set_num_threads(n)
        try:
            yield
        finally:
            torch.set_num_threads(before)


def free_cores(samples: int = 5, period_s: float = 0.05) -> tuple[int, int]:
    """(cores this process may use that no other process keeps busy, its cores): the
    running tasks of /proc/loadavg, the median of ``samples`` readings ``period_s``
    apart, less this process's own one; at least 1. A training with one thread per core
    on cores that other work holds runs several times slower than with one thread (the
    pools' threads wait on each other: bench/train_threads.py)."""
    import os
    import statistics
    import time

    cores = len(os.sched_getaffinity(0))
    readings = []
    for k in range(samples):
        try:
            with open("/proc/loadavg", encoding="ascii") as stream:
                readings.append(int(stream.read().split()[3].split("/")[0]) - 1)
        except (OSError, ValueError, IndexError):
            return cores, cores
        if k + 1 < samples:
            time.sleep(period_s)
    busy = int(statistics.median(readings))
    return max(1, min(cores, cores - busy)), cores
