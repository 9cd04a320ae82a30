"""A run's own bag: a process records the messages it produces into a rosbag2 MCAP bag.

build_dataset and the feedforward server record what they publish this way (no recorder
process to start, nothing missed to discovery): each message is serialized with rclpy
(CDR, exactly what goes on the wire) and written by BagWriter, so the bag is the same as
``ros2 bag record`` of those topics would make. Thread-safe; a writer killed with SIGKILL
loses at most the last ``flush_period`` seconds.

Bags go under ``$TAIL_ILC_BAGS`` (default ``bags/``) as ``<UTC time>_<label>``.
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

from rclpy.serialization import serialize_message

from tail_ilc_bags.bag_writer import BagWriter, qos_profile

BAGS_VAR = "TAIL_ILC_BAGS"


def default_name(label: str) -> str:
    """``20261213T091500Z_<label>``: a UTC timestamp plus the run's label."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + (f"_{label}" if label else "")


def default_bag_dir(label: str) -> Path:
    """Where a run's bag goes when none is named: ``$TAIL_ILC_BAGS/<UTC time>_<label>``,
    with ``_2``, ``_3``, ... when runs started in the same second."""
    path = Path(os.environ.get(BAGS_VAR) or "bags") / default_name(label)
    candidate, n = path, 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.name}_{n}")
    return candidate


def type_name(msg) -> str:
    """'pkg/msg/Type' of a generated message instance."""
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class RunBag:
    """``write(topic, msg)`` appends a message; ``close()`` writes summary and metadata."""

    def __init__(self, directory: str | Path, flush_period: float = 1.0,
                 max_file_mb: float = 0.0):
        self.writer = BagWriter(Path(directory), flush_period=flush_period,
                                max_file_bytes=int(max_file_mb * 1e6))
        self.directory = self.writer.directory
        self.lock = threading.Lock()
        self.closed = False

    def write(self, topic: str, msg, reliable: bool = True, depth: int = 10) -> None:
        data = serialize_message(msg)
        with self.lock:
            if self.closed:
                return
            if topic not in self.writer.topics:
                self.writer.add_topic(topic, type_name(msg),
                                      [qos_profile("reliable" if reliable else "best_effort",
                                                   depth=depth)])
            self.writer.write(topic, data, time.time_ns())

    def flush(self) -> None:
        with self.lock:
            if not self.closed:
                self.writer.flush()

    def message_count(self) -> int:
        return sum(t.count for t in self.writer.topics.values())

    def close(self) -> Path:
        with self.lock:
            if not self.closed:
                self.closed = True
                self.writer.close()
        return self.directory
