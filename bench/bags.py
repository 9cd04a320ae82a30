"""Benchmark of recording and replay with 20833-sample TrialResult messages.

    python bench/bags.py      (after `source env.sh`; or `make bench`)

Targets: recording at >= 50 MB/s with no message dropped; bursts of 5 000 PoseStamped
at full speed from 3 publishers (other processes) on a loaded machine (one busy process
per core), 0 lost: the bag holds every message a KEEP_ALL probe subscription in the
same run received, and the recorder's own count says so. Measured: the bag writer
alone; a live recorder (`ros2 bag record`) fed by a reliable publisher, every message
checked in the bag; the bursts; reading a bag back; bag size per trial.
"""
from __future__ import annotations

import collections
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from benchlib import report, ros_session
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from tail_ilc_bags.bag_reader import read_messages
from tail_ilc_bags.bag_writer import BagWriter
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_msgs.msg import AxisResult, TrialResult

N_SAMPLES = 20833
BURST, PUBLISHERS = 5000, 3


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
        rec = NodeProcess("tail_ilc_bags", "record", ["-o", str(bag), "/bench/trials"],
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


def busy(stop) -> None:
    while not stop.is_set():
        pass


def bench_bursts(tmp: Path) -> dict:
    """3 publishers x 5 000 PoseStamped at full speed, one busy process per core; the
    bag against a KEEP_ALL probe in this process (both count per publisher)."""
    topic = "/bench/burst"
    with ros_session("bench_bursts") as node:
        probe = collections.Counter()
        node.create_subscription(
            PoseStamped, topic, lambda m: probe.update([m.header.frame_id]),
            QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE))
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        done = threading.Event()

        def spin() -> None:
            while not done.is_set():
                executor.spin_once(timeout_sec=0.05)

        spinner = threading.Thread(target=spin, daemon=True)
        bag = tmp / "bursts"
        rec = NodeProcess("tail_ilc_bags", "record", ["-o", str(bag), "--topics", topic],
                          tmp / "bursts.log")
        stop = multiprocessing.Event()
        load = [multiprocessing.Process(target=busy, args=(stop,))
                for _ in range(os.cpu_count() or 1)]
        pubs = []
        try:
            spinner.start()
            for p in load:
                p.start()
            pubs = [subprocess.Popen([sys.executable, str(Path(__file__).with_name(
                "burst_publisher.py")), topic, str(BURST), "--id", str(k)],
                stdout=subprocess.PIPE, text=True) for k in range(PUBLISHERS)]
            said = [p.communicate(timeout=300)[0].strip() for p in pubs]
            # every message is acknowledged: let the probe take what DDS holds for it
            last, quiet = -1, time.monotonic()
            while time.monotonic() - quiet < 1.0:
                time.sleep(0.1)
                if sum(probe.values()) != last:
                    last, quiet = sum(probe.values()), time.monotonic()
        finally:
            stop.set()
            for p in load:
                p.join()
            for p in pubs:
                p.poll() is None and p.kill()
            code = rec.stop()
            done.set()
            spinner.join()
    assert code == 0, rec.output()
    in_bag = collections.Counter(
        deserialize_message(m.data, PoseStamped).header.frame_id for m in read_messages(bag))
    published = BURST * PUBLISHERS
    lines = [line.strip() for line in rec.output().splitlines() if line.strip().startswith(
        f"{topic}:")]
    return {"burst_published": published, "burst_publishers": said,
            "burst_probe_received": sum(probe.values()),
            "burst_in_bag": sum(in_bag.values()),
            "burst_lost_vs_probe": sum(max(probe[k] - in_bag[k], 0) for k in probe),
            "burst_recorder_counts": lines, "burst_load_processes": len(load)}


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    try:
        results = {**bench_writer(tmp), **bench_live(tmp), **bench_bursts(tmp)}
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
        (f"bursts {PUBLISHERS}x{BURST} PoseStamped, loaded: in bag / probe / published",
         f"{results['burst_in_bag']} / {results['burst_probe_received']} / "
         f"{results['burst_published']}", "0 lost",
         "yes" if results["burst_lost_vs_probe"] == 0
         and results["burst_in_bag"] == results["burst_published"] else "NO"),
        ("reading a bag back", f"{results['read_mb_per_s']:.0f} MB/s", "", ""),
        ("bag size per trial (zstd)", f"{results['bag_bytes_per_trial'] / 1e3:.0f} kB "
         f"({results['compression_ratio']:.2f}x)", "", ""),
    ]
    report("bags", results, rows)


if __name__ == "__main__":
    main()
