"""The recorder's writer thread: messages leave the subscription callback at once and
reach the bag on a thread of their own, so compression and disk never hold up the
executor that takes messages off DDS.

The queue is a double buffer bounded in bytes, as rosbag2's ``--max-cache-size``: up to
``max_bytes`` wait while the thread writes the batch before them. When it is full the
callback waits, the
subscription's KEEP_ALL history fills, and a reliable publisher is held back by DDS flow
control instead of a message being dropped. Every write and flush of the sink happens on
this thread, under ``lock`` (which add_topic on the executor's thread takes too)."""
from __future__ import annotations

import collections
import threading
import time


class WriteQueue:
    """Bounded FIFO of (topic, data, log_time_ns, publish_time_ns) drained into ``sink``
    (add_topic/write/flush: a BagWriter or the Foxglove sink) by one thread; a sink
    error (OSError: disk full, file-size limit) stops it and is kept in ``failure``."""

    def __init__(self, sink, max_bytes: int = 100 * 2**20, flush_period: float = 1.0):
        self.sink, self.max_bytes, self.flush_period = sink, max(int(max_bytes), 1), flush_period
        self.lock = threading.Lock()                      # around every call of the sink
        self.written: collections.Counter[str] = collections.Counter()
        self.failure: OSError | None = None
        self._items: collections.deque = collections.deque()
        self._bytes = 0
        self._closing = False
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()

    def put(self, topic: str, data: bytes, log_time_ns: int,
            publish_time_ns: int | None) -> bool:
        """Queue one message; waits while the queue holds ``max_bytes`` (one message
        larger than that still passes alone). False once the writer has failed."""
        with self._cond:
            while (self._bytes and self._bytes + len(data) > self.max_bytes
                   and self.failure is None):
                self._cond.wait(0.5)
            if self.failure is not None:
                return False
            self._items.append((topic, data, log_time_ns, publish_time_ns))
            self._bytes += len(data)
            self._cond.notify_all()
        return True

    def close(self) -> None:
        """Write what is queued, flush, and stop the thread (the sink stays open)."""
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        self._thread.join()

    @property
    def pending(self) -> int:
        with self._cond:
            return len(self._items)

    def _run(self) -> None:
        last_flush, dirty = time.monotonic(), False
        while True:
            with self._cond:
                while not self._items and not self._closing:
                    if not self._cond.wait(timeout=self.flush_period):
                        break  # idle for a flush period: flush what was written
                batch = list(self._items)
                self._items.clear()
                self._bytes = 0
                self._cond.notify_all()
                done = self._closing and not batch
            try:
                with self.lock:
                    for topic, data, log_ns, pub_ns in batch:
                        self.sink.write(topic, data, log_ns, pub_ns)
                        self.written[topic] += 1
                    dirty = dirty or bool(batch)
                    if dirty and (done or time.monotonic() - last_flush >= self.flush_period):
                        self.sink.flush()
                        last_flush, dirty = time.monotonic(), False
            except OSError as exc:
                with self._cond:
                    self.failure = exc
                    self._items.clear()
                    self._bytes = 0
                    self._cond.notify_all()
                return
            if done:
                return
