"""Time from ``ros2 run`` to serving, per node, and where a node's start-up goes.

    python bench/startup.py --model reports/<run>/model [--repeat 3]   (after `source env.sh`)

Each node is started ``--repeat`` times; a client in this process waits for the node's
service, so the time includes the interpreter, the imports, the node's own start-up
work and DDS discovery. Beside it, the seconds each node's module takes to import alone
(``python -c 'import ...'`` in a fresh interpreter). The first start finds an empty
cache (``TAIL_ILC_CACHE``: the trajectory server draws its class and keeps it there;
numba's kernels are cached beside the sim's code). Target: every node serves within
5 s on an idle machine."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import report, ros_session

from tail_ilc_common.node_process import NodeProcess
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, RunTrial

TARGET_S = 5.0


def nodes(model: str) -> dict:
    """name: (package, executable, arguments, its module, how to wait for it)."""
    return {
        "trajectory_server": ("trajectory_server", "server", [],
                              "trajectory_server.server_node",
                              (GenerateTrajectory, "/trajectory_server/generate")),
        "mmpa_sim": ("mmpa_sim", "sim", [], "mmpa_sim.sim_node",
                     (RunTrial, "/mmpa_sim/run_trial")),
        "ilc_expert": ("ilc_expert", "expert", [], "ilc_expert.expert_node",
                       (LearnFeedforward, "/ilc_expert/learn")),
        "tail_ilc_ff": ("tail_ilc_ff", "server", ["-p", f"model:={model}", "-p",
                                                  "record:=false"],
                        "tail_ilc_ff.serving.server_node", (GetFeedforward,
                                                    "/tail_ilc_ff/get_feedforward")),
    }


def import_seconds(module: str) -> float:
    """Wall time of importing ``module`` in a fresh interpreter, less the interpreter's."""
    def run(code: str) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        return time.perf_counter() - t0
    return run(f"import {module}") - run("pass")


def time_to_serving(node, package: str, executable: str, args: list[str], waiter,
                    logs: Path, k: int) -> float:
    from rclpy.action import ActionClient
    kind, name = waiter
    client = (ActionClient(node, kind, name) if kind is LearnFeedforward
              else node.create_client(kind, name))
    ready = (client.server_is_ready if kind is LearnFeedforward else client.service_is_ready)
    gone = time.monotonic()
    while ready():  # the last start's server, not yet gone from the graph, would time 0 s
        if time.monotonic() - gone > 10:
            raise RuntimeError(f"{name} is served by another node: no start can be timed")
        time.sleep(0.02)
    t0 = time.monotonic()
    proc = NodeProcess(package, executable, ["--ros-args", *args],
                       logs / f"{package}_{k}.log")
    try:
        while not ready():
            if time.monotonic() - t0 > 120 or not proc.alive():
                raise RuntimeError(f"{package} did not serve:\n{proc.output()[-2000:]}")
            time.sleep(0.02)
        return time.monotonic() - t0
    finally:
        proc.stop()
        client.destroy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", required=True, help="model directory (from train)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    logs = Path(tempfile.mkdtemp())
    os.environ["TAIL_ILC_CACHE"] = str(logs / "cache")  # the first start finds no cache
    results = {}
    with ros_session("bench_startup") as node:
        for name, (package, executable, extra, module, waiter) in nodes(args.model).items():
            print(f"[startup] {name} ...", flush=True)
            times = [time_to_serving(node, package, executable, extra, waiter, logs, k)
                     for k in range(args.repeat)]
            results[name] = {"serving_s": times, "import_s": import_seconds(module)}
    rows = []
    for name, r in results.items():
        first, worst = r["serving_s"][0], max(r["serving_s"][1:] or r["serving_s"])
        rows.append((f"{name}: ros2 run to serving, first / worst of the next "
                     f"{args.repeat - 1}; import", f"{first:.1f} / {worst:.1f} s; "
                     f"{r['import_s']:.1f} s", f"<= {TARGET_S:.0f} s",
                     "yes" if max(first, worst) <= TARGET_S else "NO"))
    report("startup", results, rows)


if __name__ == "__main__":
    main()
