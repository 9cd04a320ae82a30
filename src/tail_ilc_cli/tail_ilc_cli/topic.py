"""``ros2 topic echo|hz|bw|delay|pub``: a subscription (or a publisher) of the topic's
type (found in the graph when not given), printed as ros2cli prints it."""
from __future__ import annotations

import math
import statistics
import sys
import time

import yaml
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_parameter_events,
    qos_profile_parameters,
    qos_profile_sensor_data,
    qos_profile_services_default,
    qos_profile_system_default,
)
from rclpy.serialization import deserialize_message
from rclpy.time import Time

from tail_ilc_cli.graph import spin
from tail_ilc_cli.message_yaml import (
    field,
    message_class,
    message_to_csv,
    message_to_yaml,
)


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


PRESETS = {"sensor_data": qos_profile_sensor_data, "system_default": qos_profile_system_default,
           "services_default": qos_profile_services_default,
           "parameters": qos_profile_parameters,
           "parameter_events": qos_profile_parameter_events}


def qos_from_options(args, preset: str) -> tuple[QoSProfile, bool]:
    """The --qos-profile preset with the --qos-depth/history/reliability/durability
    options applied, and whether any of those four was given."""
    base = PRESETS[getattr(args, "qos_profile", None) or preset]
    qos = QoSProfile(history=base.history, depth=base.depth or 1,
                     reliability=base.reliability, durability=base.durability)
    given = False
    if getattr(args, "qos_depth", None) is not None:
        qos.depth, given = args.qos_depth, True
    for key, policy in (("history", HistoryPolicy), ("reliability", ReliabilityPolicy),
                        ("durability", DurabilityPolicy)):
        value = getattr(args, f"qos_{key}", None)
        if value is not None:
            setattr(qos, key, policy[value.upper()])
            given = True
    return qos, given


def qos_for(node, topic: str, args=None) -> QoSProfile:
    """ros2cli's choose_qos: the --qos-profile preset (sensor_data), reliable and
    transient-local when every publisher offers it, unless a --qos-* option says."""
    qos, given = qos_from_options(args, "sensor_data")
    pubs = node.get_publishers_info_by_topic(topic)
    if given or not pubs:
        return qos
    for attr, best, fallback, names in (
            ("reliability", ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT,
             ("QoSReliabilityPolicy.RELIABLE", "QoSReliabilityPolicy.BEST_EFFORT")),
            ("durability", DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE,
             ("QoSDurabilityPolicy.TRANSIENT_LOCAL", "QoSDurabilityPolicy.VOLATILE"))):
        offering = [getattr(p.qos_profile, attr) == best for p in pubs]
        if not all(offering) and any(offering):
            print(f"Some, but not all, publishers are offering {names[0]}. Falling back to "
                  f"{names[1]} as it will connect to all publishers")
        setattr(qos, attr, best if all(offering) else fallback)
    return qos


def echo(node, executor, args) -> int:
    """ros2cli's echo: YAML (or --csv, --raw) of each message or of --field, '---' after
    each; --once, --timeout, --filter, -i; lost messages reported."""
    type_name = topic_type(node, executor, args.topic_name, args.message_type, 10.0)
    cls = message_class(type_name)
    truncate = None if args.full_length else args.truncate_length
    keep = eval(f"lambda m: ({args.filter_expr})") if args.filter_expr else None  # noqa: S307
    done = [False]

    def on_message(raw: bytes, info: dict) -> None:
        if done[0]:
            return
        msg = raw if args.raw else deserialize_message(raw, cls)
        value = msg if args.raw or not args.field else field(msg, args.field)
        if keep is not None and not keep(value):
            return
        done[0] = bool(args.once)
        if args.include_message_info:
            sys.stdout.write(yaml.dump(info) + "---\n" if not args.csv and
                             hasattr(value, "get_fields_and_field_types") else
                             f"---Got new message, message info:---\n{info}\n"
                             "---Message data:---\n")
        if not hasattr(value, "get_fields_and_field_types"):
            sys.stdout.write(f"{value}\n---\n")
        elif args.csv:
            text = message_to_csv(value, truncate, args.no_arr, args.no_str)
            if args.include_message_info:
                text = ",".join(str(x) for x in info.values()) + "," + text
            sys.stdout.write(text + "\n")
        else:
            sys.stdout.write(message_to_yaml(value, truncate, args.no_arr, args.no_str,
                                             args.flow_style) + "---\n")
        sys.stdout.flush()

    def on_lost(status) -> None:
        print(f"A message was lost!!!\n\ttotal count change:{status.total_count_change}"
              f"\n\ttotal count: {status.total_count}", end="---\n", flush=True)

    events = None if args.no_lost_messages else SubscriptionEventCallbacks(message_lost=on_lost)
    node.create_subscription(cls, args.topic_name, on_message,
                             qos_for(node, args.topic_name, args), raw=True,
                             event_callbacks=events)
    deadline = time.monotonic() + args.timeout if args.timeout else None
    while not done[0] and (deadline is None or time.monotonic() < deadline):
        executor.spin_once(timeout_sec=0.1)
    return 0


def hz(node, executor, args) -> int:
    """ros2cli's hz: every second with new messages, the average rate and the min, max,
    std dev of the gaps over the last ``--window`` messages (nothing when none came)."""
    cls = message_class(topic_type(node, executor, args.topic_name, None, 10.0))
    keep = eval(f"lambda m: ({args.filter_expr})") if args.filter_expr else None  # noqa: S307
    stamps: list[float] = []

    def on_message(raw: bytes) -> None:
        if keep is None or keep(deserialize_message(raw, cls)):
            stamps.append(time.monotonic())

    node.create_subscription(cls, args.topic_name, on_message, qos_for(node, args.topic_name),
                             raw=True)
    printed = [0]

    def report() -> None:
        recent = stamps[-(args.window_size + 1):]
        if len(stamps) == printed[0] or len(recent) < 2:
            return  # no new message since the last line
        printed[0] = len(stamps)
        gaps = [b - a for a, b in zip(recent[:-1], recent[1:], strict=True)]
        mean = sum(gaps) / len(gaps)
        print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: "
              f"{max(gaps):.3f}s std dev: {statistics.pstdev(gaps):.5f}s window: "
              f"{len(gaps) + 1}", flush=True)

    _every_second(executor, args.duration, report)
    return 0


def _every_second(executor, duration: float, report) -> None:
    """Spin; call ``report()`` once a second (until --duration, when given)."""
    end = time.monotonic() + duration if duration else None
    next_print = time.monotonic() + 1.0
    while end is None or time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_print:
            next_print += 1.0
            report()


def _size(num_bytes: float, unit: int) -> str:
    return {1: f"{num_bytes:.0f} B", 1000: f"{num_bytes / 1000:.2f} KB",
            1000_000: f"{num_bytes / 1e6:.2f} MB"}[unit]


def bw(node, executor, args) -> int:
    """ros2cli's bw: every second, bytes per second of the serialized messages over the
    last ``--window`` ones (since the first of them), and their mean, min and max size."""
    cls = message_class(topic_type(node, executor, args.topic_name, None, 10.0))
    clock = node.get_clock()
    window: list[tuple[int, int]] = []  # (receive time [ns], bytes)

    def on_message(raw: bytes) -> None:
        window.append((clock.now().nanoseconds, len(raw)))
        del window[:-args.window]

    node.create_subscription(cls, args.topic_name, on_message, qos_profile_sensor_data,
                             raw=True)
    print(f"Subscribed to [{args.topic_name}]", flush=True)

    def report() -> None:
        if len(window) < 2:
            return
        elapsed = (clock.now().nanoseconds - window[0][0]) * 1e-9
        sizes = [n for _, n in window]
        rate = sum(sizes) / elapsed
        unit = 1 if rate < 1000 else 1000 if rate < 1e6 else 1000_000
        mean, low, high = (_size(v, unit) for v in (sum(sizes) / len(sizes), min(sizes),
                                                    max(sizes)))
        print(f"{_size(rate, unit)}/s from {len(sizes)} messages\n\tMessage size mean: "
              f"{mean} min: {low} max: {high}", flush=True)

    _every_second(executor, args.duration, report)
    return 0


def delay(node, executor, args) -> int:
    """ros2cli's delay: every second, the mean, min, max and std dev of now - header.stamp
    over the last ``--window`` messages (the first message only starts the count), or
    'no new messages'."""
    type_name = topic_type(node, executor, args.topic_name, None, 10.0)
    cls = message_class(type_name)
    if "header" not in cls.get_fields_and_field_types():
        raise ValueError(f"{args.topic_name} ({type_name}): msg does not have header")
    clock = node.get_clock()
    delays: list[int] = []  # [ns]
    state = {"started": False, "seen": 0, "reported": 0}

    def on_message(msg) -> None:
        now = clock.now()
        if not state["started"]:
            state["started"] = True
            return
        delays.append((now - Time.from_msg(msg.header.stamp)).nanoseconds)
        del delays[:-args.window]
        state["seen"] += 1

    node.create_subscription(cls, args.topic_name, on_message, qos_profile_sensor_data)

    def report() -> None:
        if not delays:
            return
        if state["seen"] == state["reported"]:
            print("no new messages", flush=True)
            return
        state["reported"] = state["seen"]
        mean = sum(delays) / len(delays)
        std = math.sqrt(sum((d - mean) ** 2 for d in delays) / len(delays))
        print(f"average delay: {mean * 1e-9:.3f}\n\tmin: {min(delays) * 1e-9:.3f}s max: "
              f"{max(delays) * 1e-9:.3f}s std dev: {std * 1e-9:.5f}s window: {len(delays)}",
              flush=True)

    _every_second(executor, args.duration, report)
    return 0


def pub(node, executor, args) -> int:
    """ros2cli's pub: 'publisher: beginning loop', then 'publishing #N: <repr>' for every
    --print-th message, at --rate, --once or --times, after -w matching subscriptions; a
    Header given as ``auto`` and a Time as ``now`` stamped at each publish."""
    from tail_ilc_cli.message_yaml import parse_values, set_message_fields
    cls = message_class(args.message_type)
    msg = cls()
    stamps = set_message_fields(msg, parse_values(sys.stdin.read() if args.stdin else
                                                  args.values), stamps=True)
    publisher = node.create_publisher(cls, args.topic_name,
                                      qos_from_options(args, "system_default")[0])
    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    wait_for = (1 if times else 0) if wait_for is None else wait_for
    if wait_for:
        print(f"Waiting for at least {wait_for} matching subscription(s)...", flush=True)
        limit = args.max_wait_time_secs
        if not spin(executor, float("inf") if limit is None else limit,
                    lambda: publisher.get_subscription_count() >= wait_for):
            raise TimeoutError(f"Timed out waiting for subscribers: Expected {wait_for} "
                               f"subcribers but only got {publisher.get_subscription_count()} "
                               "subscribers")
    print("publisher: beginning loop", flush=True)
    count, period = 0, 1.0 / args.rate
    while not times or count < times:
        started = time.monotonic()
        count += 1
        now = node.get_clock().now().to_msg()  # header: auto, stamp: now
        for set_stamp in stamps:
            set_stamp(now)
        if args.print and count % args.print == 0:
            print(f"publishing #{count}: {msg!r}\n", flush=True)
        publisher.publish(msg)
        if times and count >= times:
            break
        spin(executor, max(started + period - time.monotonic(), 0.0))
    spin(executor, args.keep_alive)
    return 0
