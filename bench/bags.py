"""Benchmark of recording and replay with 20833-sample TrialResult messages.

    python bench/bags.py      (after `source env.sh`; or `make bench`)

Target (issue 5): recording at >= 50 MB/s with no message dropped. Measured: the bag
writer alone; a live recorder (`ros2 run tail_ilc_bringup record`) fed by a reliable
publisher, every message checked in the bag; reading a bag back; bag size per trial.
"""
from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import report, ros_session
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from tail_ilc_common.bag_reader import read_messages
from tail_ilc_common.bag_writer import BagWriter
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_msgs.msg import AxisResult, TrialResult

N_SAMPLES = 20833


def trial_message(i: int, rng) -> TrialResult:
    """A realistic trial: noisy error, smooth feedforward and feedback signals."""
    t = np.arange(N_SAMPLES) * 120e-6
    error = rng.normal(scale=1e-9, size=N_SAMPLES) + 1e-7 * np.sin(2 * np.pi * 3 * t)
    ff = 60 * np.sin(2 * np.pi * t)
    return TrialResult(trajectory_id=f"train-{i:04d}", trial=i, policy="ilc", axes=[AxisResult(
        axis="x", error=to_float64_array(error), feedforward=to_float64_array(ff),
        feedback=to_float64_array(-error * 1e6), measured_position=to_float64_array(t),
        total_force=to_float64_array(ff - error * 1e6))])


def bench_writer(tmp: Path, n: int = 200) -> dict:
    rng = np.random.default_rng(0)
    raw = [serialize_message(trial_message(i, rng)) for i in range(20)]
    writer = BagWriter(tmp / "writer")
    writer.add_topic("/mmpa_sim/trials", "tail_ilc_msgs/msg/TrialResult")
    t0 = time.perf_counter()
    for i in range(n):
        writer.write("/mmpa_sim/trials", raw[i % 20], time.time_ns())
    writer.close()
    wall = time.perf_counter() - t0
    size = sum(f.stat().st_size for f in (tmp / "writer").glob("*.mcap"))
    t0 = time.perf_counter()
    count = sum(1 for _ in read_messages(tmp / "writer"))
    read = time.perf_counter() - t0
    mb = n * len(raw[0]) / 1e6
    return {"message_bytes": len(raw[0]), "writer_mb_per_s": mb / wall,
            "writer_msgs_per_s": n / wall, "bag_bytes_per_trial": size / n,
            "compression_ratio": n * len(raw[0]) / size, "read_mb_per_s": mb / read,
            "read_count_ok": count == n}


def bench_live(tmp: Path, n: int = 300) -> dict:
    with ros_session("bench_bags") as node:
        bag = tmp / "live"
        rec = NodeProcess("tail_ilc_bringup", "record", ["-o", str(bag), "/bench/trials"],
                          tmp / "rec.log")
        rng = np.random.default_rng(1)
        msgs = [trial_message(i, rng) for i in range(20)]
        try:
            pub = node.create_publisher(TrialResult, "/bench/trials",
                                        QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE))
            deadline = time.monotonic() + 30
            while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)
            t0 = time.perf_counter()
            for i in range(n):
                msgs[i % 20].trial = i
                pub.publish(msgs[i % 20])
            publish_wall = time.perf_counter() - t0
            time.sleep(3.0)
        finally:
            code = rec.stop()
    assert code == 0, rec.output()
    got = [m for m in read_messages(bag)]
    size = len(serialize_message(msgs[0]))
    times = [m.log_time_ns for m in got]
    span = (max(times) - min(times)) / 1e9 if len(times) > 1 else float("nan")
    return {"live_published": n, "live_recorded": len(got), "live_dropped": n - len(got),
            "live_publish_mb_per_s": n * size / 1e6 / publish_wall,
            "live_record_mb_per_s": len(got) * size / 1e6 / span,
            "live_record_msgs_per_s": len(got) / span}


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    try:
        results = {**bench_writer(tmp), **bench_live(tmp)}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = [
        ("TrialResult message", f"{results['message_bytes'] / 1e6:.2f} MB", "", ""),
        ("bag writer", f"{results['writer_mb_per_s']:.0f} MB/s "
         f"({results['writer_msgs_per_s']:.0f} msg/s)", ">= 50 MB/s",
         "yes" if results["writer_mb_per_s"] >= 50 else "NO"),
        ("live recorder (reliable publisher)", f"{results['live_record_mb_per_s']:.0f} MB/s "
         f"({results['live_record_msgs_per_s']:.0f} msg/s)", ">= 50 MB/s",
         "yes" if results["live_record_mb_per_s"] >= 50 else "NO"),
        ("messages dropped", f"{results['live_dropped']} of {results['live_published']}", "0",
         "yes" if results["live_dropped"] == 0 else "NO"),
        ("reading a bag back", f"{results['read_mb_per_s']:.0f} MB/s", "", ""),
        ("bag size per trial (zstd)", f"{results['bag_bytes_per_trial'] / 1e3:.0f} kB "
         f"({results['compression_ratio']:.2f}x)", "", ""),
    ]
    report("bags", results, rows)


if __name__ == "__main__":
    main()
