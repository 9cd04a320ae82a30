"""Benchmark of trajectory generation and of the /trajectory_server/generate round trip.

    python bench/trajectories.py      (after `source env.sh`; or `make bench`)

Targets: one 20833-sample trajectory < 5 ms, the 660 tasks of the planar class (a
trajectory of x and of y each) < 10 s, service round trip p99 < 20 ms over 200 calls.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from benchlib import report, ros_session, summary_ms, timings

from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import call_service
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.msg import MotionProfile as MotionProfileMsg
from tail_ilc_msgs.srv import GenerateTrajectory
from trajectory_server.generate import generate_trajectory
from trajectory_server.trajectory_class import class_file, load_class

PROFILE = MotionProfile(0.2, 0.3, 7.5, 250.0, 2e4)


def bench_core() -> dict:
    one = timings(lambda: generate_trajectory(PROFILE, start_time=0.1), repeat=100)
    t0 = time.perf_counter()
    tasks = load_class(class_file("planar_class.yaml"))
    drawn = time.perf_counter() - t0
    members = tasks.members("all")
    t0 = time.perf_counter()
    for member in members:
        tasks.task(member)
    whole = time.perf_counter() - t0
    return {"one_trajectory": summary_ms(one), "class_s": whole, "class_size": len(members),
            "class_drawn_s": drawn}


def bench_service(calls: int = 200) -> dict:
    with ros_session("bench_trajectories") as node:
        log = Path(tempfile.mkdtemp()) / "trajectory_server.log"
        server = NodeProcess("trajectory_server", "server",
                             ["--ros-args", "-p", "publish_setpoints:=false"], log)
        try:
            rtt = _round_trips(node, calls)
        finally:
            code = server.stop()
    assert code == 0, server.output()
    return {"generate_round_trip": summary_ms(rtt)}


def _round_trips(node, calls: int) -> list[float]:
    client = node.create_client(GenerateTrajectory, "/trajectory_server/generate")
    request = GenerateTrajectory.Request(profile=MotionProfileMsg(
        displacement=PROFILE.displacement, max_velocity=PROFILE.max_velocity,
        max_acceleration=PROFILE.max_acceleration, max_jerk=PROFILE.max_jerk,
        max_snap=PROFILE.max_snap), start_time=0.1, duration=2.5)

    def once():
        response = call_service(node, client, request, timeout=20.0)
        assert response.success and len(response.trajectory.position) == 20833

    return timings(once, repeat=calls, warmup=5)


def main() -> None:
    results = {**bench_core(), **bench_service()}
    one, rtt = results["one_trajectory"], results["generate_round_trip"]
    rows = [
        ("one 20833-sample trajectory (median)", f"{one['median_ms']:.2f} ms", "< 5 ms",
         "yes" if one["median_ms"] < 5 else "NO"),
        (f"the planar class's {results['class_size']} tasks (x and y each)",
         f"{results['class_s']:.2f} s", "< 10 s", "yes" if results["class_s"] < 10 else "NO"),
        ("drawing the planar class (every set, each task checked to fit)",
         f"{results['class_drawn_s']:.2f} s", "", ""),
        ("generate round trip median", f"{rtt['median_ms']:.2f} ms", "", ""),
        ("generate round trip p99 (200 calls)", f"{rtt['p99_ms']:.2f} ms", "< 20 ms",
         "yes" if rtt["p99_ms"] < 20 else "NO"),
    ]
    report("trajectories", results, rows)


if __name__ == "__main__":
    main()
