"""At most ``workers`` requests computed at once, at most ``max_pending`` admitted in all
(computing or waiting their turn); one more is answered "busy" at once.

The feedforward server runs its service on a thread pool of ``max_pending + 2``
threads: a waiting request holds a thread, a "busy" answer, the parameter services, the
diagnostics and the sims' trial metrics always find one free, and a long request
(up to ``max_samples``) occupies one worker while the others keep answering."""
from __future__ import annotations

import threading
from contextlib import contextmanager

from tail_ilc_ff.errors import Busy


class RequestGate:
    def __init__(self, workers: int, max_pending: int):
        if not 1 <= workers <= max_pending:
            raise ValueError(f"compute_workers {workers} must be >= 1 and <= "
                             f"max_pending_requests {max_pending}")
        self.workers, self.max_pending = workers, max_pending
        self.lock = threading.Lock()
        self.changed = threading.Condition(self.lock)
        self.pending = 0      # admitted: computing or waiting their turn
        self.computing = 0
        self.closed = False
        self.refused = 0  # answered busy since start

    @contextmanager
    def turn(self):
        """Admit a request and hold a worker for its computation; Busy when full, or
        when the server is stopping (``close``: waiting requests are answered at once)."""
        with self.lock:
            if self.closed or self.pending >= self.max_pending:
                self.refused += 1
                raise Busy("busy: the server is stopping" if self.closed else
                           f"busy: {self.pending} requests in the server "
                           f"(max_pending_requests {self.max_pending}); try again")
            self.pending += 1
            try:
                self.changed.wait_for(lambda: self.closed or self.computing < self.workers)
                if self.closed:
                    self.refused += 1
                    raise Busy("busy: the server is stopping")
                self.computing += 1
            except BaseException:
                self.pending -= 1
                self.changed.notify_all()
                raise
        try:
            yield
        finally:
            with self.lock:
                self.pending -= 1
                self.computing -= 1
                self.changed.notify_all()

    def close(self, timeout: float = 5.0) -> bool:
        """Admit nothing more, answer the waiting requests busy, and wait up to
        ``timeout`` [s] for those computing; True when none is left."""
        with self.lock:
            self.closed = True
            self.changed.notify_all()
            return self.changed.wait_for(lambda: self.pending == 0, timeout)
