"""``ros2 topic echo`` and ``ros2 topic hz``: a subscription of the topic's type (found in
the graph when not given), printed as ros2cli prints it."""
from __future__ import annotations

import statistics
import sys
import time

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from tail_ilc_bringup.ros2cli.graph import spin
from tail_ilc_bringup.ros2cli.message_yaml import field, message_class, message_to_yaml


def topic_type(node, executor, topic: str, given: str | None, wait: float) -> str:
    """The type named on the command line, or the one the graph reports (waited for)."""
    if given:
        return given
    found: list[str] = []

    def known() -> bool:
        found[:] = dict(node.get_topic_names_and_types()).get(topic, [])
        return bool(found)

    if not spin(executor, wait, known):
        raise LookupError(f"Could not determine the type for the passed topic {topic!r} "
                          f"(no publisher within {wait} s); name the type after the topic")
    return found[0]


def qos_for(node, topic: str, reliability: str | None, durability: str | None) -> QoSProfile:
    """As ros2cli: reliable / transient-local when every publisher offers it."""
    pubs = node.get_publishers_info_by_topic(topic)
    rel = reliability or ("reliable" if pubs and all(
        p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
        else "best_effort")
    dur = durability or ("transient_local" if pubs and all(
        p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
        else "volatile")
    return QoSProfile(depth=100,
                      reliability=ReliabilityPolicy.RELIABLE if rel == "reliable"
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if dur == "transient_local"
                      else DurabilityPolicy.VOLATILE)


def echo(node, executor, args) -> int:
    type_name = topic_type(node, executor, args.topic, args.type, args.timeout)
    cls = message_class(type_name)
    limit = 1 if args.once else args.times
    count = [0]

    def on_message(raw: bytes) -> None:
        if limit and count[0] >= limit:
            return
        msg = deserialize_message(raw, cls)
        value = field(msg, args.field) if args.field else msg
        text = message_to_yaml(value, args.no_arr, args.truncate_length)
        sys.stdout.write(text + "---\n")
        sys.stdout.flush()
        count[0] += 1

    node.create_subscription(cls, args.topic, on_message,
                             qos_for(node, args.topic, args.qos_reliability,
                                     args.qos_durability), raw=True)
    deadline = time.monotonic() + args.duration if args.duration else None
    while not (limit and count[0] >= limit):
        if deadline is not None and time.monotonic() > deadline:
            break
        executor.spin_once(timeout_sec=0.1)
    return 0


def hz(node, executor, args) -> int:
    """Every second: the average rate and the min, max, std dev of the gaps over the
    last ``window`` messages."""
    type_name = topic_type(node, executor, args.topic, args.type, args.timeout)
    stamps: list[float] = []
    node.create_subscription(message_class(type_name), args.topic,
                             lambda _raw: stamps.append(time.monotonic()),
                             qos_for(node, args.topic, None, None), raw=True)
    end = time.monotonic() + args.duration if args.duration else None
    next_print = time.monotonic() + 1.0
    while end is None or time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_print:
            next_print += 1.0
            recent = stamps[-(args.window + 1):]
            if len(recent) < 2:
                print("no new messages", flush=True)
                continue
            gaps = [b - a for a, b in zip(recent[:-1], recent[1:], strict=True)]
            mean = sum(gaps) / len(gaps)
            print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: "
                  f"{max(gaps):.3f}s std dev: {statistics.pstdev(gaps):.5f}s window: "
                  f"{len(gaps) + 1}", flush=True)
    return 0
