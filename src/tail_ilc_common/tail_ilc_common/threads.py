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
