"""``ros2 run tail_ilc_bringup record [-o bags/NAME] [TOPIC ... | --all]``: every message of
the chosen topics, as serialized CDR (``raw=True``, no deserialization), into a rosbag2
bag directory. Topics that appear later are discovered; SIGINT/SIGTERM close the bag
with its summary and metadata.yaml; chunks reach the disk as they fill and at least
every --flush-period seconds, so a SIGKILL loses at most that much."""
from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.utilities import remove_ros_args

from tail_ilc_common.bag_writer import BagWriter, qos_profile
from tail_ilc_common.node_main import init_without_signal_handlers, spin_until_signal
from tail_ilc_common.ros2msg import UnknownType
from tail_ilc_common.run_bag import default_bag_dir


class Recorder(Node):
    """Subscribes (raw CDR) to the wanted topics as they appear and hands every message
    to ``writer``: a BagWriter, or any sink with add_topic, write, flush and
    flush_period (the Foxglove bridge's)."""

    def __init__(self, writer: BagWriter, topics: list[str], record_all: bool,
                 discovery_period: float, name: str = "tail_ilc_recorder"):
        super().__init__(name)
        self.writer, self.wanted, self.record_all = writer, set(topics), record_all
        self.subs = {}
        self.skipped: set[str] = set()
        self.failure: Exception | None = None
        self.create_timer(discovery_period, self.discover)
        self.create_timer(max(writer.flush_period, 0.05), self.flush)
        self.discover()

    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or name in self.skipped:
                continue
            if not self.record_all and name not in self.wanted:
                continue
            pubs = self.get_publishers_info_by_topic(name)
            if not pubs:
                continue
            type_name = chosen_type(types, [p.topic_type for p in pubs])
            others = sorted(set(types) - {type_name})
            if others:
                self.get_logger().warning(
                    f"{name} is published with {len(types)} types: recording {type_name}, "
                    f"not {', '.join(others)} (a publisher of another type on this name)")
            pubs = [p for p in pubs if p.topic_type == type_name] or pubs
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for p in pubs)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in pubs)
            try:
                self.writer.add_topic(name, type_name, [offered_qos(p.qos_profile)
                                                        for p in pubs])
                msg_type = message_class(type_name)
            except (UnknownType, ImportError, AttributeError) as exc:
                self.get_logger().warning(f"not recording {name} ({type_name}): {exc}")
                self.skipped.add(name)
                continue
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                             else DurabilityPolicy.VOLATILE)
            self.subs[name] = self.create_subscription(  # with MessageInfo: two arguments
                msg_type, name, functools.partial(self.on_message, name), qos, raw=True)
            self.get_logger().info(f"recording {name} ({type_name})")

    def on_message(self, topic: str, data: bytes, info: dict) -> None:
        """A serialized message and its MessageInfo (the publisher's source timestamp
        becomes the bag's publish time, the receipt its log time, as rosbag2 does)."""
        if self.failure is not None:
            return
        try:
            self.writer.write(topic, data, time.time_ns(), info.get("source_timestamp") or None)
        except OSError as exc:  # disk full, device gone: stop cleanly, say why
            self.failure = exc
            raise SystemExit(f"recorder: cannot write to {self.writer.directory}: {exc}") \
                from exc

    def flush(self) -> None:
        if self.failure is not None:
            return
        try:
            self.writer.flush()
        except OSError as exc:  # a file-size limit, a full disk: stop cleanly, say why
            self.failure = exc
            raise SystemExit(f"recorder: cannot write to {self.writer.directory}: {exc}") \
                from exc


def chosen_type(types: list[str], publisher_types: list[str]) -> str:
    """The type to record of a topic name published with several: this project's
    (tail_ilc_msgs), else the one most publishers use, else the first listed."""
    ours = [t for t in types if t.startswith("tail_ilc_msgs/")]
    if ours:
        return ours[0]
    counts = {t: publisher_types.count(t) for t in types}
    return max(types, key=lambda t: counts[t])


def offered_qos(profile) -> dict:
    """A discovered publisher's QoS (rclpy QoSProfile) as it offered it, in rosbag2's
    YAML form: history, depth, reliability, durability, deadline, lifespan,
    liveliness and its lease duration, all kept."""
    def name(policy) -> str:
        return policy.name.lower()

    return qos_profile(
        name(profile.reliability), name(profile.durability), profile.depth,
        history=name(profile.history), liveliness=name(profile.liveliness),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        lease_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' (ImportError when not installed)."""
    import importlib
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bringup record", description=__doc__)
    p.add_argument("topics", nargs="*", help="topics to record (or --all)")
    p.add_argument("-a", "--all", action="store_true", help="every topic, also later ones")
    p.add_argument("-o", "--output", default=None, help="bag directory "
                   "(default $TAIL_ILC_BAGS or bags/, then <UTC time>_<label>)")
    p.add_argument("--label", default="run", help="label of the default name")
    p.add_argument("--max-file-mb", type=float, default=0.0, help="split files at this size")
    p.add_argument("--chunk-kb", type=int, default=1024, help="MCAP chunk size [KiB]")
    p.add_argument("--flush-period", type=float, default=1.0, help="[s]")
    p.add_argument("--discovery-period", type=float, default=0.5, help="[s]")
    args = p.parse_args(argv)
    if not args.topics and not args.all:
        p.error("name topics to record, or --all")
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    out = Path(args.output) if args.output else default_bag_dir(args.label)
    try:
        writer = BagWriter(out, chunk_size=args.chunk_kb * 1024,
                           max_file_bytes=int(args.max_file_mb * 1e6),
                           flush_period=args.flush_period)
    except OSError as exc:
        print(f"recorder: cannot record into {out}: {exc}", file=sys.stderr, flush=True)
        return 2
    init_without_signal_handlers(argv)  # a signal never cuts a message in half
    node = None
    code = 0
    try:
        node = Recorder(writer, args.topics, args.all, args.discovery_period)
        print(f"recording into {out}", flush=True)
        spinner = SingleThreadedExecutor()
        spinner.add_node(node)
        spin_until_signal(spinner)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        print(exc, file=sys.stderr, flush=True)
        code = 3
    finally:
        try:
            writer.close()
            print(f"closed {out}: {sum(t.count for t in writer.topics.values())} messages",
                  flush=True)
        except OSError as exc:
            print(f"recorder: could not close {out} cleanly: {exc}", file=sys.stderr)
            code = 3
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
