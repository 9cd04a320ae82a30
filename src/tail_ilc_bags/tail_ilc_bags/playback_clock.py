"""The player's time: bag time t_bag advancing with wall time at ``rate``, from
``start_ns`` (the first played message, after --start-offset), and standing still while
paused:  t_bag = start_ns + rate * (wall time played, pauses excluded)."""
from __future__ import annotations

import threading
import time


class PlaybackClock:
    def __init__(self, start_ns: int, rate: float = 1.0, paused: bool = False,
                 wall=time.monotonic):
        if not rate > 0:
            raise ValueError(f"rate {rate} must be > 0")
        self.start_ns, self.rate, self._wall = int(start_ns), float(rate), wall
        self._lock = threading.Lock()
        self._played = 0.0                      # [s] wall time played before _since
        self._since: float | None = None if paused else wall()

    @property
    def paused(self) -> bool:
        return self._since is None

    def now_ns(self) -> int:
        """The bag time the player is at now [ns]."""
        with self._lock:
            played = self._played + (0.0 if self._since is None else
                                     self._wall() - self._since)
        return self.start_ns + int(played * self.rate * 1e9)

    def wait_s(self, bag_ns: int) -> float:
        """Wall seconds until the player reaches ``bag_ns`` (inf while paused)."""
        if self.paused:
            return float("inf")
        return max(bag_ns - self.now_ns(), 0) * 1e-9 / self.rate

    def pause(self) -> None:
        with self._lock:
            if self._since is not None:
                self._played += self._wall() - self._since
                self._since = None

    def resume(self) -> None:
        with self._lock:
            if self._since is None:
                self._since = self._wall()

    def toggle(self) -> bool:
        """Pause or resume; True when now paused."""
        if self.paused:
            self.resume()
        else:
            self.pause()
        return self.paused
