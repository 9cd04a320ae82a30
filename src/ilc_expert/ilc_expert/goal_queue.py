"""Goals waiting for a sim, in order, without holding a thread while they wait.

A goal is started (``start(goal, sim)``) only when a sim is free for it, so every goal
that runs holds exactly one executor thread and a sim, and the threads that deliver the
sims' answers are never all taken by goals that wait (the starvation a sleep loop per
waiting goal gives). A goal waits for a busy sim as long as it takes; it gives up after
``sim_wait`` [s] only while no sim is usable at all (none found, none answering), and a
cancelled goal leaves the queue at once (``start(goal, None)`` in both cases: the
starter ends it). ``dispatch`` is called on every release and from a timer.

Room is taken when a goal is accepted (``reserve``), not when it is queued: goal
callbacks run side by side on the executor's threads, and a check of the length alone
let each of them see the same last free place (the queue then held more than
``max_waiting``). A place whose goal never comes (rclpy drops an accepted goal whose
client left before the answer, or whose id another request took) is given back after
``RESERVATION_S``."""
from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

RESERVATION_S = 10.0  # [s] a place taken by an accepted goal that never came is freed


@dataclass
class Waiting:
    goal: object
    since: float = field(default_factory=time.monotonic)  # [s] monotonic, when queued


class GoalQueue:
    """FIFO of goals for a pool with ``try_acquire() -> name | None`` and
    ``usable() -> bool`` (some sim answers, busy or not)."""

    def __init__(self, pool, start: Callable[[object, str | None], None],
                 max_running: int, max_waiting: int,
                 is_cancelled: Callable[[object], bool] = lambda _goal: False):
        self.pool, self.start = pool, start
        self.max_running, self.max_waiting = max_running, max_waiting
        self.is_cancelled = is_cancelled
        self.waiting: deque[Waiting] = deque()
        self.running = 0
        self.reserved: deque[float] = deque()  # [s] monotonic: accepted, not submitted yet
        self.unusable_since: float | None = None  # [s] monotonic, since no sim answers
        self.lock = threading.Lock()

    def _taken(self) -> int:
        """Places waiting or reserved (expired reservations dropped); under the lock."""
        while self.reserved and time.monotonic() - self.reserved[0] > RESERVATION_S:
            self.reserved.popleft()
        return len(self.waiting) + len(self.reserved)

    def reserve(self) -> bool:
        """Take a place for a goal about to be accepted; False (nothing taken) when full.
        The place is the goal's ``submit``."""
        with self.lock:
            if self._taken() >= self.max_waiting:
                return False
            self.reserved.append(time.monotonic())
            return True

    def submit(self, goal) -> None:
        """Queue a goal (in the place ``reserve`` took for it, if it did)."""
        with self.lock:
            if self.reserved:
                self.reserved.popleft()
            self.waiting.append(Waiting(goal))
        self.dispatch(sim_wait=float("inf"))

    def finished(self) -> None:
        """A started goal ended (its sim is released by its owner before this)."""
        with self.lock:
            self.running -= 1
        self.dispatch(sim_wait=float("inf"))

    def dispatch(self, sim_wait: float) -> None:
        """Start the first waiting goals for the free sims; end those cancelled, and all
        of them when no sim has been usable for ``sim_wait`` [s] (counted from when they
        came or from when the last sim stopped answering, the later)."""
        starts: list[tuple[object, str | None]] = []
        with self.lock:
            for item in [w for w in self.waiting if self.is_cancelled(w.goal)]:
                self.waiting.remove(item)
                starts.append((item.goal, None))
            while self.waiting and self.running < self.max_running:
                sim = self.pool.try_acquire()
                if sim is None:
                    break
                starts.append((self.waiting.popleft().goal, sim))
                self.running += 1
            now = time.monotonic()
            if not self.waiting or self.pool.usable():
                self.unusable_since = None
            else:
                if self.unusable_since is None:
                    self.unusable_since = now
                while self.waiting and now - max(self.waiting[0].since,
                                                 self.unusable_since) > sim_wait:
                    starts.append((self.waiting.popleft().goal, None))
            self.running += sum(1 for _goal, sim in starts if sim is None)
        for goal, sim in starts:  # outside the lock: start may call back into the queue
            self.start(goal, sim)

    def waits(self, goal) -> bool:
        with self.lock:
            return any(w.goal is goal for w in self.waiting)

    def __len__(self) -> int:
        with self.lock:
            return len(self.waiting)
