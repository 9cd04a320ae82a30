"""``ros2 run tail_ilc_bringup replay BAG [--rate R] [--topics T ...] [--loop]``: publish
the recorded serialized messages at their recorded timing (scaled by 1/R), with the
recorded QoS, on the recorded topics (remap with --ros-args -r old:=new). Works on bag
directories and bare .mcap files from any writer; unknown types are skipped with a
warning."""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from tail_ilc_bringup.recorder import message_class
from tail_ilc_common.bag_reader import CorruptBag, read_messages, read_topics


def recorded_qos(profiles: list[dict]) -> QoSProfile:
    """The QoS to replay with: reliable / transient-local only if every recorded
    publisher offered it (as ros2 bag play does)."""
    reliable = bool(profiles) and all(p.get("reliability") in (1, "reliable")
                                      for p in profiles)
    latched = bool(profiles) and all(p.get("durability") in (1, "transient_local")
                                     for p in profiles)
    depth = max([int(p.get("depth", 10) or 10) for p in profiles] or [10])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, 10),
                      reliability=ReliabilityPolicy.RELIABLE if reliable or not profiles
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bringup replay", description=__doc__)
    p.add_argument("bag", help="bag directory or .mcap file")
    p.add_argument("--rate", type=float, default=1.0, help="playback rate (> 0)")
    p.add_argument("--topics", nargs="*", default=None, help="only these topics")
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument("--wait-subscribers", type=float, default=1.0,
                   help="seconds to let subscribers match before the first message")
    args = p.parse_args(argv)
    if not args.rate > 0:
        p.error(f"--rate {args.rate} must be > 0")
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    try:
        topics = read_topics(args.bag)
    except (OSError, ValueError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    wanted = set(args.topics) if args.topics else set(topics)
    rclpy.init(args=argv)
    node = rclpy.create_node("tail_ilc_replayer")
    publishers = {}
    for name, topic in topics.items():
        if name not in wanted:
            continue
        try:
            publishers[name] = node.create_publisher(message_class(topic.type), name,
                                                     recorded_qos(topic.qos))
        except (ImportError, AttributeError, ValueError) as exc:
            node.get_logger().warning(f"skipping {name}: unknown type {topic.type} ({exc})")
    count, code = 0, 0
    try:
        time.sleep(args.wait_subscribers)
        while True:
            start_wall, first = time.monotonic(), None
            for msg in read_messages(args.bag, set(publishers)):
                first = msg.log_time_ns if first is None else first
                due = start_wall + (msg.log_time_ns - first) * 1e-9 / args.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                publishers[msg.topic].publish(msg.data)
                count += 1
            if not args.loop:
                break
        time.sleep(0.2)  # let reliable deliveries finish
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except CorruptBag as exc:  # what came before the bad chunk was played; not the rest
        print(f"replay: stopped: {exc}", file=sys.stderr, flush=True)
        code = 3
    finally:
        print(f"replayed {count} messages from {args.bag}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
