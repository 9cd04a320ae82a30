"""A burst of geometry_msgs/PoseStamped at full speed, for the recorder's loss checks.

    python bench/burst_publisher.py TOPIC COUNT [--subscribers N] [--id K]

Waits until N subscriptions have matched (the recorder and a probe), publishes COUNT
messages as fast as rclpy can (reliable, a history of COUNT: every message stays
deliverable), waits until every subscriber has acknowledged them, prints
``published COUNT`` and exits. Message i carries K in frame_id and i in
header.stamp.nanosec, so a reader can tell each one apart."""
from __future__ import annotations

import argparse
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("topic")
    p.add_argument("count", type=int)
    p.add_argument("--subscribers", type=int, default=2)
    p.add_argument("--id", default="0")
    p.add_argument("--match-timeout", type=float, default=60.0)
    args = p.parse_args()
    rclpy.init()
    node = rclpy.create_node(f"burst_{args.id}")
    pub = node.create_publisher(PoseStamped, args.topic, QoSProfile(
        depth=args.count, reliability=ReliabilityPolicy.RELIABLE))
    start = time.perf_counter()
    deadline = time.monotonic() + args.match_timeout
    while pub.get_subscription_count() < args.subscribers:
        if time.monotonic() > deadline:
            print(f"only {pub.get_subscription_count()} subscribers matched", flush=True)
            return 1
        time.sleep(0.05)
    time.sleep(0.5)  # the matched subscriptions' readers are ready
    msg = PoseStamped()
    msg.header.frame_id = str(args.id)
    t0 = time.perf_counter()
    for i in range(args.count):
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0, i
        msg.pose.position.x = float(i)
        pub.publish(msg)
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    acked = pub.wait_for_all_acked(Duration(seconds=120))
    print(f"matched after {t0 - start:.1f} s, published {args.count} in {wall:.3f} s, "
          f"acked {acked} after {time.perf_counter() - t1:.3f} s", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if acked else 2


if __name__ == "__main__":
    raise SystemExit(main())
