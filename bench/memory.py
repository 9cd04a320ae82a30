"""Memory of the trajectory server after large answers (issue 14).

    python bench/memory.py [--samples 9166666] [--answers 3]   (after `source env.sh`)

Asks ``/trajectory_server/generate`` for ``--answers`` trajectories of about
``--samples`` samples each (a 0.1 m move held at rest; five float64 signals, so 40 bytes
a sample: 367 MB at the default) and reads the node's resident memory (VmRSS) before,
after each answer and 2 s after the last, and its peak (VmHWM); both for the server as
env.sh starts it and with rmw's own history memory, in one run. The check: 2 s after the
last answer the node is back within 50 MB of where it started.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from benchlib import node_memory_mb, report, ros_session

from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import call_service
from tail_ilc_msgs.msg import MotionProfile as MotionProfileMsg
from tail_ilc_msgs.srv import GenerateTrajectory

SAMPLE_TIME_S = 1.2e-4  # the server's default_sample_time
# the server as env.sh starts it, and with rmw's own history memory (PREALLOCATED_WITH_
# REALLOC: rmw_fastrtps ignores the profile's QoS unless the variable is "1")
CASES = {"project_profile": {}, "rmw_memory": {"RMW_FASTRTPS_USE_QOS_FROM_XML": "0"}}


def measure(node, request, answers: int, env: dict[str, str]) -> dict:
    """Start a server with ``env`` added, ask it ``answers`` times, read its memory."""
    log = Path(tempfile.mkdtemp()) / "trajectory_server.log"
    server = NodeProcess("trajectory_server", "server",
                         ["--ros-args", "-p", "publish_setpoints:=false"], log, env)
    try:
        client = node.create_client(GenerateTrajectory, "/trajectory_server/generate")
        call_service(node, client, GenerateTrajectory.Request(profile=request.profile),
                     timeout=60.0)  # started and warm
        rss = [node_memory_mb(server, "VmRSS")]
        samples, seconds = [], []
        for _ in range(answers):
            t0 = time.perf_counter()
            answer = call_service(node, client, request, timeout=600.0)
            seconds.append(time.perf_counter() - t0)
            assert answer.success, answer.message
            samples.append(len(answer.trajectory.position))
            del answer
            rss.append(node_memory_mb(server, "VmRSS"))
        time.sleep(2.0)
        settled, peak = node_memory_mb(server, "VmRSS"), node_memory_mb(server)
        node.destroy_client(client)
    finally:
        code = server.stop()
    assert code == 0, server.output()
    return {"samples": samples, "message_mb": 40 * max(samples) / 2**20,
            "answer_s": seconds, "rss_mb": rss, "rss_settled_mb": settled,
            "peak_mb": peak, "kept_mb": settled - rss[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=9_166_666)
    parser.add_argument("--answers", type=int, default=3)
    args = parser.parse_args()
    request = GenerateTrajectory.Request(
        profile=MotionProfileMsg(displacement=0.1, max_velocity=0.2, max_acceleration=5.0,
                                 max_jerk=200.0, max_snap=2e4),
        duration=args.samples * SAMPLE_TIME_S, sample_time=SAMPLE_TIME_S)
    with ros_session("bench_memory") as node:
        results = {name: measure(node, request, args.answers, env)
                   for name, env in CASES.items()}
    rows = []
    for name, r in results.items():
        rss = r["rss_mb"]
        rows += [(f"{name}: resident before / after first / 2 s after last",
                  f"{rss[0]:.0f} / {rss[1]:.0f} / {r['rss_settled_mb']:.0f} MB", "", ""),
                 (f"{name}: kept after {args.answers} x {max(r['samples'])} samples "
                  f"({r['message_mb']:.0f} MB each)", f"{r['kept_mb']:+.0f} MB",
                  "< 50 MB" if name == "project_profile" else "",
                  ("yes" if r["kept_mb"] < 50 else "NO") if name == "project_profile" else ""),
                 (f"{name}: peak (VmHWM)", f"{r['peak_mb']:.0f} MB", "", "")]
    report("memory", results, rows)


if __name__ == "__main__":
    main()
