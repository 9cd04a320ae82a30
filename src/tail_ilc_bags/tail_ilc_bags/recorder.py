"""``ros2 bag record`` (``ros2 run tail_ilc_bags record``) with rosbag2's options:
every message of the chosen topics, as serialized CDR (``raw=True``, no
deserialization), into a rosbag2 bag directory (MCAP). Topics that appear later are
discovered. Nothing is dropped on the way: each subscription keeps all (KEEP_ALL) and a
writer thread takes the messages off the executor (write_queue.py); what DDS itself
reports lost (a best-effort or KEEP_LAST publisher outrun) is counted. At the end each
topic's received, written and lost counts are printed, kept in metadata.yaml's
custom_data, and a loss is a WARN. SIGINT/SIGTERM end the recording once what DDS
already holds for the subscriptions is taken (--drain-time), and close the bag with its
summary and metadata.yaml; chunks reach the disk as they fill and at least every
--flush-period seconds, so a SIGKILL loses at most that much."""
from __future__ import annotations

import argparse
import collections
import functools
import json
import sys
import time
from pathlib import Path

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.utilities import remove_ros_args

from tail_ilc_bags.bag_writer import BagWriter, qos_profile
from tail_ilc_bags.qos_overrides import read_overrides
from tail_ilc_bags.ros2msg import UnknownType
from tail_ilc_bags.run_bag import default_bag_dir
from tail_ilc_bags.topic_selection import TopicSelection
from tail_ilc_bags.write_queue import WriteQueue
from tail_ilc_common.node_main import init_without_signal_handlers, spin_until_signal


class Recorder(Node):
    """Subscribes (raw CDR, KEEP_ALL) to the selected topics as they appear and queues
    every message for ``writer``: a BagWriter, or any sink with add_topic, write, flush
    and flush_period (the Foxglove bridge's)."""

    def __init__(self, writer, selection: TopicSelection, discovery_period: float,
                 name: str = "rosbag2_recorder", max_cache_bytes: int = 100 * 2**20,
                 discover: bool = True, on_demand: bool = False, settle: float = 1.0,
                 qos_overrides: dict[str, QoSProfile] | None = None):
        """``on_demand``: subscribe to a topic only while ``writer.wanted()`` (a set of
        topic names: the Foxglove clients' subscriptions) names it. ``settle`` [s]: how
        long a topic's types must stay the same before it is subscribed to.
        ``qos_overrides``: topic -> the QoS to subscribe with (rosbag2's
        --qos-profile-overrides-path) instead of the one matched to its publishers."""
        super().__init__(name)
        self.qos_overrides = qos_overrides or {}
        self.on_demand = on_demand
        self.available: dict[str, tuple] = {}   # on demand: topic -> (type, QoS)
        self.writer, self.selection = writer, selection
        self.queue = WriteQueue(writer, max_cache_bytes, writer.flush_period)
        self.subs = {}
        self.skipped: set[str] = set()
        self.settle = settle
        self.seen: dict[str, dict[str, float]] = {}  # topic -> type -> listed since [s]
        self.unrecorded: dict[str, str] = {}    # topic seen, not (yet) recorded -> why
        self.recorded_types: dict[str, str] = {}
        self.warned: dict[str, set[str]] = {}
        self.received: collections.Counter[str] = collections.Counter()
        self.lost: collections.Counter[str] = collections.Counter()
        self.failure: Exception | None = None
        if discover:
            self.create_timer(discovery_period, self.discover)
        self.create_timer(0.1, self.check_writer)
        if on_demand:
            self.create_timer(0.1, self.follow_demand)
        self.discover()
        if not discover:  # the topics there now, once their types have settled
            deadline = time.monotonic() + settle + discovery_period
            while time.monotonic() < deadline:
                time.sleep(discovery_period)
                self.discover()

    def discover(self) -> None:
        """Subscribe to each selected topic once one of its types has been listed for
        ``settle`` seconds without a break (participants are discovered one by one: a type
        listed late would otherwise let the first one decide which is recorded), at once
        for this project's types (tail_ilc_msgs). A type is timed on its own: a publisher
        of another type that comes and goes cannot keep the topic from settling. A type
        that appears after is warned about once."""
        seen_before, self.seen, now = self.seen, {}, time.monotonic()
        for name, types in self.get_topic_names_and_types():
            if name in self.skipped or not self.selection.takes(name, types):
                continue
            if name in self.subs or name in self.available:
                self.warn_other_types(name, types)
                continue
            pubs = self.get_publishers_info_by_topic(name)
            if not pubs:
                continue
            since = seen_before.get(name, {})
            self.seen[name] = {t: since.get(t, now) for t in types}
            settled = [t for t, first in self.seen[name].items()
                       if now - first >= self.settle or t.startswith("tail_ilc_msgs/")]
            if not settled:
                self.unrecorded.setdefault(name, "its types did not settle")
                continue
            type_name = chosen_type(settled, [p.topic_type for p in pubs])
            self.unrecorded.pop(name, None)
            self.recorded_types[name] = type_name
            self.warn_other_types(name, types)
            pubs = [p for p in pubs if p.topic_type == type_name] or pubs
            try:
                with self.queue.lock:
                    self.writer.add_topic(name, type_name, [offered_qos(p.qos_profile)
                                                            for p in pubs])
                msg_type = message_class(type_name)
            except (UnknownType, ImportError, AttributeError) as exc:
                self.get_logger().warning(f"not recording {name} ({type_name}): {exc}")
                self.skipped.add(name)
                self.unrecorded[name] = f"{type_name}: {exc}"
                continue
            qos = self.qos_overrides.get(name) or subscription_qos(pubs)
            if self.on_demand:
                self.available[name] = (msg_type, qos)
                self.get_logger().info(f"offering {name} ({type_name})")
                continue
            self.subscribe(name, msg_type, qos)
            self.get_logger().info(f"recording {name} ({type_name})")

    def subscribe(self, name: str, msg_type, qos: QoSProfile) -> None:
        events = SubscriptionEventCallbacks(message_lost=functools.partial(self.on_lost, name))
        self.subs[name] = self.create_subscription(  # with MessageInfo: two arguments
            msg_type, name, functools.partial(self.on_message, name), qos, raw=True,
            event_callbacks=events)

    def follow_demand(self) -> None:
        """On demand: subscribe to what clients want now, unsubscribe from the rest."""
        wanted = self.writer.wanted()
        for name in sorted(set(self.available) & wanted - set(self.subs)):
            self.subscribe(name, *self.available[name])
            self.get_logger().info(f"a client subscribed: {name}")
        for name in sorted(set(self.subs) - wanted):
            self.destroy_subscription(self.subs.pop(name))
            self.get_logger().info(f"no client subscribed: {name}")

    def warn_other_types(self, name: str, types: list[str]) -> None:
        if name not in self.recorded_types:
            return
        others = sorted(set(types) - {self.recorded_types[name]} - self.warned.get(name, set()))
        if others:
            self.warned.setdefault(name, set()).update(others)
            self.get_logger().warning(
                f"{name} is published with {len(set(types))} types: recording "
                f"{self.recorded_types[name]}, not {', '.join(others)} (a publisher of "
                "another type on this name)")

    def on_message(self, topic: str, data: bytes, info: dict) -> None:
        """A serialized message and its MessageInfo (the publisher's source timestamp
        becomes the bag's publish time, the receipt its log time, as rosbag2 does)."""
        self.received[topic] += 1
        self.queue.put(topic, data, time.time_ns(), info.get("source_timestamp") or None)

    def on_lost(self, topic: str, status) -> None:
        """DDS's message-lost event: samples this subscription will never get."""
        self.lost[topic] += status.total_count_change

    def check_writer(self) -> None:
        """The writer thread's failure (disk full, device gone) stops the recording."""
        if self.queue.failure is not None and self.failure is None:
            self.failure = self.queue.failure
            raise SystemExit(f"recorder: cannot write to "
                             f"{getattr(self.writer, 'directory', 'the sink')}: {self.failure}")

    def drain(self, spinner, idle: float = 0.25, limit: float = 5.0) -> None:
        """After the stop: take what DDS already holds for the subscriptions (what a
        reliable publisher was told was received), until ``idle`` [s] pass without a
        message or ``limit`` [s] in all."""
        deadline = time.monotonic() + limit
        last, quiet_since = sum(self.received.values()), time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < idle:
            spinner.spin_once(timeout_sec=0.05)
            now = sum(self.received.values())
            if now != last:
                last, quiet_since = now, time.monotonic()

    def counts(self) -> dict[str, dict[str, int]]:
        """Per topic: messages received from DDS, written, and reported lost by DDS."""
        return {t: {"received": self.received[t], "written": self.queue.written[t],
                    "lost": self.lost[t]} for t in sorted(self.subs)}


def subscription_qos(pubs) -> QoSProfile:
    """KEEP_ALL (nothing dropped between DDS and the callback), reliable when every
    publisher is, transient-local when every publisher is (so a latched value comes)."""
    reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
    latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def count_lines(counts: dict[str, dict[str, int]]) -> list[str]:
    """One line per topic: received, written, lost in transport."""
    return [f"  {topic}: received {c['received']}, written {c['written']}, lost in "
            f"transport {c['lost']}" for topic, c in counts.items()]


def losses(counts: dict[str, dict[str, int]]) -> int:
    return sum(c["lost"] + c["received"] - c["written"] for c in counts.values())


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
    """The Python class of 'pkg/msg/Type' or 'pkg/srv/Type' (ImportError when not
    installed)."""
    import importlib
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def parser() -> argparse.ArgumentParser:
    """rosbag2 jazzy's record options (ros2bag/verb/record.py) that apply to one MCAP
    writer, with rosbag2's names, defaults and help; three of this recorder's own."""
    p = argparse.ArgumentParser(prog="ros2 bag record", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", default=None, help="Destination of the bag to create "
                   "(default: a timestamped folder under $TAIL_ILC_BAGS or bags/).")
    p.add_argument("-s", "--storage", default="mcap", choices=["mcap"],
                   help="Storage identifier to be used, defaults to '%(default)s'.")
    topics = p.add_mutually_exclusive_group()
    topics.add_argument("topics_positional", default=[], metavar="[Topic ...]", nargs="*",
                        help="Space-delimited list of topics to record. (deprecated)")
    topics.add_argument("--topics", default=[], metavar="Topic", nargs="+",
                        help="Space-delimited list of topics to record.")
    p.add_argument("--services", default=[], metavar="ServiceName", nargs="+",
                   help="Space-delimited list of services to record.")
    p.add_argument("--topic-types", default=[], metavar="TopicType", nargs="+",
                   help="Space-delimited list of topic types to record.")
    p.add_argument("-a", "--all", action="store_true",
                   help="Record all topics and services (Exclude hidden topic).")
    p.add_argument("--all-topics", action="store_true",
                   help="Record all topics (Exclude hidden topic).")
    p.add_argument("--all-services", action="store_true",
                   help="Record all services via service event topics.")
    p.add_argument("-e", "--regex", default="", help="Record only topics and services "
                   "containing provided regular expression. Note:  --all, --all-topics or "
                   "--all-services will override --regex.")
    p.add_argument("--exclude-regex", default="", help="Exclude topics and services "
                   "containing provided regular expression. Works on top of --all, "
                   "--all-topics, --all-services, --topics, --services or --regex.")
    p.add_argument("--exclude-topic-types", default=[], metavar="ExcludeTopicTypes",
                   nargs="+", help="Space-delimited list of topic types not being recorded. "
                   "Works on top of --all, --all-topics, --topics or --regex.")
    p.add_argument("--exclude-topics", default=[], metavar="Topic", nargs="+",
                   help="Space-delimited list of topics not being recorded. Works on top of "
                   "--all, --all-topics, --topics or --regex.")
    p.add_argument("--exclude-services", default=[], metavar="ServiceName", nargs="+",
                   help="Space-delimited list of services not being recorded. Works on top "
                   "of --all, --all-services, --services or --regex.")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Discover and record hidden topics as well.")
    p.add_argument("--qos-profile-overrides-path", default=None, help="Path to a yaml file "
                   "defining overrides of the QoS profile for specific topics.")
    p.add_argument("--no-discovery", action="store_true", help="Disables topic auto "
                   "discovery during recording: only topics present at startup will be "
                   "recorded.")
    p.add_argument("-p", "--polling-interval", type=int, default=100, help="Time in ms to "
                   "wait between querying available topics for recording.")
    p.add_argument("-b", "--max-bag-size", type=int, default=0, help="Maximum size in bytes "
                   "before the bagfile will be split. Default: %(default)d (no splitting).")
    p.add_argument("-d", "--max-bag-duration", type=int, default=0, help="Maximum duration "
                   "in seconds before the bagfile will be split. Default: %(default)d.")
    p.add_argument("--max-cache-size", type=int, default=100 * 1024 * 1024, help="Maximum "
                   "size (in bytes) of messages waiting for the writer thread, double "
                   "buffered. Default: %(default)d.")
    p.add_argument("--node-name", default="rosbag2_recorder",
                   help="Specify the recorder node name. Default is %(default)s.")
    p.add_argument("--custom-data", metavar="KEY=VALUE", nargs="*", default=[],
                   help="key=value pairs stored in metadata's custom_data.")
    p.add_argument("--chunk-kb", type=int, default=1024, help="MCAP chunk size [KiB] "
                   "(this recorder's)")
    p.add_argument("--flush-period", type=float, default=1.0, help="a partial chunk reaches "
                   "the disk at least this often [s] (this recorder's)")
    p.add_argument("--label", default="run", help="label of the default bag name "
                   "(this recorder's)")
    p.add_argument("--settle-time", type=float, default=1.0, help="a topic is subscribed "
                   "to once its publishers' types have stayed the same this long [s] (this "
                   "recorder's)")
    p.add_argument("--drain-time", type=float, default=5.0, help="after a stop, take what "
                   "DDS already holds for at most this long [s] (this recorder's)")
    return p


def parse_args(argv):
    """Parsed and checked as rosbag2 checks them (validate_parsed_arguments)."""
    p = parser()
    args = p.parse_args(argv)
    args.topics = args.topics or args.topics_positional
    # (ros2bag's validate_parsed_arguments, its messages)
    if not (args.all or args.all_topics or args.all_services or args.services or args.topics
            or args.topic_types or args.regex):
        p.error("Need to specify at least one option out of --all, --all-topics, "
                "--all-services, --services, --topics, --topic-types or --regex")
    if args.exclude_regex and not (args.all or args.all_topics or args.topic_types
                                   or args.all_services or args.regex):
        p.error("--exclude-regex argument requires either --all, --all-topics, "
                "--topic-types, --all-services or --regex")
    if args.exclude_topics and not (args.all or args.all_topics or args.topic_types
                                    or args.regex):
        p.error("--exclude-topics argument requires either --all, --all-topics, "
                "--topic-types or --regex")
    if args.exclude_topic_types and not (args.all or args.all_topics or args.topic_types
                                         or args.regex):
        p.error("--exclude-topic-types argument requires either --all, --all-topics or "
                "--regex")
    if args.exclude_services and not (args.all or args.all_services or args.regex):
        p.error("--exclude-services argument requires either --all, --all-services or "
                "--regex")
    for flag in ("polling_interval", "max_bag_size", "max_bag_duration", "max_cache_size",
                 "chunk_kb"):
        if getattr(args, flag) < (1 if flag in ("polling_interval", "chunk_kb") else 0):
            p.error(f"--{flag.replace('_', '-')} must be "
                    f"{'>= 1' if flag in ('polling_interval', 'chunk_kb') else '>= 0'}")
    for pair in args.custom_data:
        if "=" not in pair:
            p.error(f"--custom-data {pair!r} is not KEY=VALUE")
    try:
        args.qos_overrides = read_overrides(args.qos_profile_overrides_path)
    except ValueError as exc:
        p.error(str(exc))
    try:
        args.selection = TopicSelection(
            frozenset(args.topics), args.all or args.all_topics, args.regex,
            frozenset(args.exclude_topics), args.exclude_regex, args.include_hidden_topics,
            frozenset(args.topic_types), frozenset(args.exclude_topic_types),
            frozenset(args.services), args.all or args.all_services,
            frozenset(args.exclude_services))
    except ValueError as exc:
        p.error(str(exc))
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    out = Path(args.output) if args.output else default_bag_dir(args.label)
    try:
        writer = BagWriter(out, chunk_size=args.chunk_kb * 1024,
                           max_file_bytes=args.max_bag_size,
                           max_file_ns=args.max_bag_duration * 10**9,
                           flush_period=args.flush_period,
                           custom_data=dict(p.split("=", 1) for p in args.custom_data))
    except OSError as exc:
        print(f"recorder: cannot record into {out}: {exc}", file=sys.stderr, flush=True)
        return 2
    init_without_signal_handlers(argv)  # a signal never cuts a message in half
    node = None
    code = 0
    try:
        node = Recorder(writer, args.selection, args.polling_interval / 1000,
                        name=args.node_name, max_cache_bytes=args.max_cache_size,
                        discover=not args.no_discovery, settle=args.settle_time,
                        qos_overrides=args.qos_overrides)
        print(f"recording into {out}", flush=True)
        spinner = SingleThreadedExecutor()
        spinner.add_node(node)
        spin_until_signal(spinner)
        node.drain(spinner, limit=args.drain_time)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        print(exc, file=sys.stderr, flush=True)
        code = 3
    finally:
        code = max(code, close(node, writer, out))
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def close(node: Recorder | None, writer: BagWriter, out: Path) -> int:
    """Drain the writer thread, keep the counts in custom_data, close the bag; print
    what was received, written and lost (a WARN when anything is missing)."""
    counts, unrecorded = {}, {}
    if node is not None:
        node.queue.close()
        counts, unrecorded = node.counts(), dict(node.unrecorded)
        writer.custom_data["tail_ilc.recorder.counts"] = json.dumps(counts, sort_keys=True)
        writer.custom_data["tail_ilc.recorder.unrecorded"] = json.dumps(unrecorded,
                                                                       sort_keys=True)
    try:
        writer.close()
    except OSError as exc:
        print(f"recorder: could not close {out} cleanly: {exc}", file=sys.stderr)
        return 3
    print(f"closed {out}: {sum(t.count for t in writer.topics.values())} messages",
          flush=True)
    print("\n".join(count_lines(counts)), flush=True)
    if unrecorded:
        print(f"[WARN] [recorder]: {len(unrecorded)} topic(s) seen and not recorded: "
              + "; ".join(f"{t} ({why})" for t, why in sorted(unrecorded.items())),
              file=sys.stderr, flush=True)
    missing = losses(counts)
    if missing:
        print(f"[WARN] [recorder]: {missing} messages of the recorded topics are not in the "
              "bag (lost in transport: a best-effort or KEEP_LAST publisher outran the "
              "recorder; or received but not written)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
