"""Memory of every node after oversized and maximal requests, in one run (issue 22).

    python bench/memory.py --model reports/<run>/model [--repeat 10]   (after `source env.sh`)

Each node is started with ``ros2 run`` as a user starts it, warmed up with one ordinary
request, and its resident memory (VmRSS) read; then it gets ``--repeat`` oversized
requests of each kind it serves (longer than its bound: each must be refused) and
``--repeat`` maximal ones (at its bound, each 100 samples shorter than the one before:
lengths a per-length cache would keep; each must be answered); 2 s after the last (the
expert: 2 s after its result_timeout, for which it keeps finished goals) its resident
memory is read again, with its peak (VmHWM). The check: each node keeps at most
50 MB more than after its warm-up. Kinds: the trajectory server's generate (10 M samples,
400 MB an answer) and get_set with signals (its max_signals_per_request); the sim's
run_trial and the feedforward server's get_feedforward (the plant's max_samples); the
expert's learn goal (the same, one trial, on a sim of its own).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from benchlib import node_memory_mb, report, ros_session
from rclpy.action import ActionClient

import ilc_expert.settings
from mmpa_model.parameters import load_parameters
from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import call_service, spin_future
from tail_ilc_core.config import config_file, load_defaults
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.msg import MotionProfile as MotionProfileMsg
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, GetTrajectorySet, RunTrial
from trajectory_server.generate import generate_trajectory

SAMPLE_TIME_S = 1.2e-4  # the plant's and the trajectory server's default sample time
TRAJECTORY_MAX_SAMPLES = 10_000_000  # trajectory_server config/server.yaml max_samples
MAX_SIGNALS = 64                     # its max_signals_per_request
KEPT_LIMIT_MB = 50.0
PROFILE = MotionProfileMsg(displacement=0.1, max_velocity=0.2, max_acceleration=5.0,
                           max_jerk=200.0, max_snap=2e4)


def reference(samples: int):
    """A 0.1 m move held at rest, ``samples`` long, as a Trajectory message."""
    return trajectory_to_msg(generate_trajectory(MotionProfile(0.1, 0.2, 5.0, 200.0, 2e4),
                                                 duration=(samples - 0.5) * SAMPLE_TIME_S))


def service(srv_type, name: str):
    """A request function for a service: ``call(node, request) -> (success, message)``."""
    clients = {}

    def call(node, request):
        if node not in clients:
            clients[node] = node.create_client(srv_type, name)
        answer = call_service(node, clients[node], request, timeout=600.0)
        return answer.success, answer.message
    return call


def learn(node, goal):
    """A learn goal: (True, message) when it succeeded, (False, why) when it was rejected
    or did not succeed."""
    client = ActionClient(node, LearnFeedforward, "/ilc_expert/learn")
    try:
        if not client.wait_for_server(timeout_sec=60):
            raise TimeoutError("the expert did not come up")
        handle = spin_future(node, client.send_goal_async(goal), 60)
        if not handle.accepted:
            return False, "rejected"
        res = spin_future(node, handle.get_result_async(), 600)
        return res.result.trials >= 1 and res.status == 4, res.result.message
    finally:
        client.destroy()


def expert_result_timeout() -> float:
    """[s] how long the expert keeps a finished goal's result (config/expert.yaml)."""
    return float(load_defaults(config_file("ilc_expert", "expert.yaml",
                                           ilc_expert.settings.__file__))["result_timeout"])


def cases(model: str, max_samples: int) -> dict:
    """Per node: how to start it, its warm-up, and per kind (call, oversized, maximal)."""
    over = reference(10 * max_samples)

    def top(k: int):  # the k-th maximal reference: each a few samples shorter (new lengths)
        return reference(max_samples - 100 * k)
    generate = service(GenerateTrajectory, "/trajectory_server/generate")
    get_set = service(GetTrajectorySet, "/trajectory_server/get_set")
    trial = service(RunTrial, "/mmpa_sim/run_trial")
    feedforward = service(GetFeedforward, "/tail_ilc_ff/get_feedforward")

    def generate_request(samples):
        return GenerateTrajectory.Request(profile=PROFILE, duration=samples * SAMPLE_TIME_S,
                                          sample_time=SAMPLE_TIME_S)
    return {
        "trajectory_server": {
            "start": [("trajectory_server", "server", ["-p", "publish_setpoints:=false"])],
            "warm": (generate, generate_request(20_000)),
            "kinds": {
                "generate": (generate, generate_request(2 * TRAJECTORY_MAX_SAMPLES),
                             lambda k: generate_request(TRAJECTORY_MAX_SAMPLES - 10 - 100 * k)),
                "get_set with signals": (
                    get_set, GetTrajectorySet.Request(name="all", count=MAX_SIGNALS + 1,
                                                      with_signals=True),
                    lambda k: GetTrajectorySet.Request(name="all", count=MAX_SIGNALS,
                                                       with_signals=True)),
            }},
        "mmpa_sim": {
            "start": [("mmpa_sim", "sim", ["-p", "publish_pose_wrench:=false"])],
            "warm": (trial, RunTrial.Request(references=[reference(20_000)])),
            "kinds": {"run_trial": (trial, RunTrial.Request(references=[over]),
                                    lambda k: RunTrial.Request(references=[top(k)]))}},
        "tail_ilc_ff": {
            "start": [("tail_ilc_ff", "server", ["-p", f"model:={model}", "-p", "record:=false",
                                                 "-p", "publish_feedforward:=false"])],
            "warm": (feedforward, GetFeedforward.Request(reference=reference(20_000))),
            "kinds": {"get_feedforward": (feedforward, GetFeedforward.Request(reference=over),
                                          lambda k: GetFeedforward.Request(reference=top(k)))}},
        "ilc_expert": {
            "settle_s": expert_result_timeout() + 2.0,  # finished goals are kept that long
            "start": [("ilc_expert", "expert", ["-p", "sim_nodes:=mmpa_sim"]),
                      ("mmpa_sim", "sim", ["-p", "publish_pose_wrench:=false"])],
            "warm": (learn, LearnFeedforward.Goal(references=[reference(20_000)], max_trials=1)),
            "kinds": {"learn": (learn, LearnFeedforward.Goal(references=[over], max_trials=1),
                                lambda k: LearnFeedforward.Goal(references=[top(k)],
                                                                max_trials=1))}},
    }


def measure(node, case: dict, repeat: int, logs: Path) -> dict:
    """Start the node(s), warm up, read memory; the requests; memory 2 s after."""
    procs = [NodeProcess(pkg, exe, ["--ros-args", *args], logs / f"{exe}_{i}.log")
             for i, (pkg, exe, args) in enumerate(case["start"])]
    measured = procs[0]
    try:
        call, request = case["warm"]
        deadline = time.monotonic() + 120
        while True:  # the first request also waits for the node (and its sim) to serve
            try:
                ok, message = call(node, request)
                if ok:
                    break
            except TimeoutError as exc:
                message = str(exc)
            if time.monotonic() > deadline:
                raise RuntimeError(f"warm-up failed: {message}\n{measured.output()[-2000:]}")
            time.sleep(1.0)
        before = node_memory_mb(measured, "VmRSS")
        kinds = {}
        for kind, (call, oversized, maximal) in case["kinds"].items():
            refused = [call(node, oversized) for _ in range(repeat)]
            answered = [call(node, maximal(k)) for k in range(repeat)]
            kinds[kind] = {"oversized_refused": sum(not ok for ok, _ in refused),
                           "refusal": refused[0][1],
                           "maximal_answered": sum(ok for ok, _ in answered),
                           "rss_mb_after": node_memory_mb(measured, "VmRSS")}
        time.sleep(case.get("settle_s", 2.0))
        after, peak = node_memory_mb(measured, "VmRSS"), node_memory_mb(measured)
    finally:
        codes = [p.stop() for p in procs]
    assert codes == [0] * len(procs), measured.output()[-2000:]
    return {"rss_mb_before": before, "rss_mb_after": after, "kept_mb": after - before,
            "peak_mb": peak, "kinds": kinds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", required=True, help="model directory (from train)")
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--nodes", default="", help="comma-separated subset of the nodes")
    args = parser.parse_args()
    logs = Path(tempfile.mkdtemp())
    max_samples = load_parameters().max_samples
    chosen = [n for n in args.nodes.split(",") if n]
    results = {}
    with ros_session("bench_memory") as node:
        for name, case in cases(args.model, max_samples).items():
            if not chosen or name in chosen:
                print(f"[memory] {name} ...", flush=True)
                results[name] = measure(node, case, args.repeat, logs)
    rows = []
    for name, r in results.items():
        for kind, k in r["kinds"].items():
            rows.append((f"{name} {kind}: {args.repeat} oversized refused / {args.repeat} "
                         "maximal answered", f"{k['oversized_refused']} / "
                         f"{k['maximal_answered']}", f"{args.repeat} / {args.repeat}",
                         "yes" if k["oversized_refused"] == k["maximal_answered"] == args.repeat
                         else "NO"))
        rows.append((f"{name}: resident after warm-up / 2 s after the last; peak",
                     f"{r['rss_mb_before']:.0f} / {r['rss_mb_after']:.0f} MB; "
                     f"{r['peak_mb']:.0f} MB", "", ""))
        rows.append((f"{name}: kept", f"{r['kept_mb']:+.0f} MB", f"<= {KEPT_LIMIT_MB:.0f} MB",
                     "yes" if r["kept_mb"] <= KEPT_LIMIT_MB else "NO"))
    report("memory", {"repeat": args.repeat, "max_samples": max_samples, "nodes": results},
           rows)


if __name__ == "__main__":
    main()
