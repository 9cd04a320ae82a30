"""The project's Fast DDS profile against Fast DDS's defaults, in one run.

    python bench/dds.py [--calls 200]      (after `source env.sh`; or `make bench`)

Each case starts a feedforward server (no model: every answer is a short refusal) and a
client process, and times GetFeedforward calls that carry a 20833-sample (833 kB)
Trajectory: the cost of moving a large request. Cases: Fast DDS's defaults (no profile);
the project's profile as env.sh sets it (FASTRTPS_DEFAULT_PROFILES_FILE and
RMW_FASTRTPS_USE_QOS_FROM_XML=1: its dynamic history memory applies); the profile with
rmw's own history memory (PREALLOCATED_WITH_REALLOC, the variable unset).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import report, ros_session, summary_ms, timings

ROOT = Path(__file__).resolve().parents[1]
PROFILE = ROOT / "src/tail_ilc_bringup/config/fastdds.xml"


def probe(calls: int) -> dict:
    """In this process (its DDS settings fixed at start): the round-trip times."""
    from tail_ilc_common.conversions import trajectory_to_msg
    from tail_ilc_common.node_process import NodeProcess
    from tail_ilc_common.service_call import call_service, shared_service_qos
    from tail_ilc_core.trajectory import MotionProfile
    from tail_ilc_msgs.srv import GetFeedforward
    from trajectory_server.generate import generate_trajectory

    ref = trajectory_to_msg(generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 375.0, 3.5e4),
                                                start_time=0.1))
    with ros_session("bench_dds") as node:
        server = NodeProcess("tail_ilc_ff", "server", ["--ros-args", "-p", "record:=false"],
                             Path(tempfile.mkdtemp()) / "ff.log")
        try:
            client = node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward",
                                        qos_profile=shared_service_qos())
            if not client.wait_for_service(timeout_sec=60):
                raise RuntimeError("server did not come up:\n" + server.output())
            req = GetFeedforward.Request(reference=ref)
            rtt = timings(lambda: call_service(node, client, req, timeout=20), repeat=calls,
                          warmup=10)
        finally:
            server.stop()
    return summary_ms(rtt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--probe", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.probe:
        print(json.dumps(probe(args.calls)))
        return
    results = {}
    cases = {"default": {}, "project_profile": {"FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE),
                                                "RMW_FASTRTPS_USE_QOS_FROM_XML": "1"},
             "profile_rmw_memory": {"FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE)}}
    for name, settings in cases.items():
        env = {k: v for k, v in os.environ.items()
               if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "RMW_FASTRTPS_USE_QOS_FROM_XML")}
        env.update(settings)
        out = subprocess.run([sys.executable, __file__, "--probe", "--calls", str(args.calls)],
                             env=env, capture_output=True, text=True, check=True)
        results[name] = json.loads(out.stdout.strip().splitlines()[-1])
        time.sleep(1.0)
    ratio = results["default"]["median_ms"] / results["project_profile"]["median_ms"]
    results["median_ratio_default_to_profile"] = ratio
    rows = [(f"833 kB request round trip, {name} (median / p99 of {args.calls})",
             f"{r['median_ms']:.1f} / {r['p99_ms']:.1f} ms", "", "")
            for name, r in ((n, results[n]) for n in cases)]
    rows.append(("median, default / project profile", f"{ratio:.1f}x", "", ""))
    report("dds", results, rows)


if __name__ == "__main__":
    main()
