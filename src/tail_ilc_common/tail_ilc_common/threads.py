"""How many threads a node's numerical libraries may use.

Each node of the graph computes on small inputs (one trajectory), and the graph shares a
few cores: with the libraries' default of one thread per core in each pool (numpy's
OpenBLAS, torch's OpenMP), whose threads keep spinning after their work, the nodes take
cores from each other. ``limit_compute_threads(1)`` keeps a node to one.
"""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


def limit_compute_threads(n: int) -> None:
    """At most ``n`` threads in every BLAS/OpenMP pool of this process (0 = leave them)."""
    if n <= 0:
        return
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n)
    import torch

    torch.set_num_threads(n)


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
