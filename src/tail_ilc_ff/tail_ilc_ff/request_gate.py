"""At most ``workers`` requests computed at once, at most ``max_pending`` admitted in all
(computing or waiting their turn); one more is answered "busy" at once.

The feedforward server runs its service on a thread pool of ``max_pending + 2``
threads: a waiting request holds a thread, a "busy" answer, the parameter services, the
diagnostics and the sims' trial metrics always find one free, and a long request
(up to ``max_samples``) occupies one worker while the others keep answering."""
from __future__ import annotations

import threading
from contextlib import contextmanager


class Busy(RuntimeError):
    """More requests than ``max_pending`` are in the server."""


class RequestGate:
    def __init__(self, workers: int, max_pending: int):
        if not 1 <= workers <= max_pending:
            raise ValueError(f"compute_workers {workers} must be >= 1 and <= "
                             f"max_pending_requests {max_pending}")
        self.workers, self.max_pending = workers, max_pending
        self.turns = threading.Semaphore(workers)
        self.lock = threading.Lock()
        self.pending = 0
        self.refused = 0  # answered busy since start

    @contextmanager
    def turn(self):
        """Admit a request and hold a worker for its computation; Busy when full."""
        with self.lock:
            if self.pending >= self.max_pending:
                self.refused += 1
                raise Busy(f"busy: {self.pending} requests in the server (max_pending_requests "
                           f"{self.max_pending}); try again")
            self.pending += 1
        try:
            with self.turns:
                yield
        finally:
            with self.lock:
                self.pending -= 1
