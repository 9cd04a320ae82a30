"""One trial at a time, the expert's first, and a bounded wait for everyone else.

The sim serves two RunTrial services: ``~/run_trial`` for any participant and
``~/run_trial_priority`` for the configured learners (the expert, build_dataset, the
demo's evaluation). A trial runs when the simulator is free; a priority request waiting
goes before every other; at most ``max_waiting`` others wait, one more is answered
``busy: ...`` at once. A flood of outside trials then costs the expert at most the one
trial running when its request comes, instead of the whole queue behind it.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager

from mmpa_sim.errors import Busy


class TrialQueue:
    def __init__(self, max_waiting: int):
        if max_waiting < 0:
            raise ValueError(f"max_waiting_trials: {max_waiting} must be >= 0")
        self.max_waiting = max_waiting
        self.changed = threading.Condition()
        self.waiting = {True: 0, False: 0}   # priority -> requests waiting
        self.running = False
        self.refused = 0                      # answered busy since start

    @contextmanager
    def turn(self, priority: bool):
        """Hold the simulator for one trial; Busy at once when it is not a priority
        request and ``max_waiting`` others wait already."""
        with self.changed:
            if not priority and self.waiting[False] >= self.max_waiting:
                self.refused += 1
                raise Busy(f"busy: {self.waiting[False]} trials wait (max_waiting_trials "
                           f"{self.max_waiting}); try again")
            self.waiting[priority] += 1
            self.changed.wait_for(lambda: not self.running
                                  and (priority or self.waiting[True] == 0))
            self.waiting[priority] -= 1
            self.running = True
        try:
            yield
        finally:
            with self.changed:
                self.running = False
                self.changed.notify_all()
