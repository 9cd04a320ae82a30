"""Load and a fault under load: 8 concurrent clients against /tail_ilc_ff/get_feedforward
and 4 against /mmpa_sim/run_trial for --seconds (default 60); then the feedforward server
is restarted while its clients keep calling: they get clear errors (timeouts) while it
is down, then answers again.

    python bench/load.py --model models/paper [--seconds 60]

Reports failed calls, latency percentiles per service, and the servers' memory at the
start and the end of the load with its growth over the second half (flat = no leak)."""
from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from benchlib import node_memory_mb, percentile, report

from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_common.node_main import spin_until_done
from tail_ilc_common.node_process import NodeProcess, use_private_domain
from tail_ilc_common.service_call import ServiceTimeout, call_from_thread
from tail_ilc_common.trajectory import MotionProfile
from tail_ilc_msgs.srv import GetFeedforward, RunTrial
from trajectory_server.generate import generate_trajectory

REF = trajectory_to_msg(generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 375.0, 3.5e4),
                                            start_time=0.1))


def hammer(client, request, stop: threading.Event, out: dict, timeout: float) -> None:
    while not stop.is_set():
        t0 = time.perf_counter()
        try:
            res = call_from_thread(client, request, timeout)
            ok = res is not None and res.success
        except ServiceTimeout:
            ok = False
            out["timeouts"] += 1
        (out["latency"] if ok else out["failed"]).append(time.perf_counter() - t0)
        out["last_ok" if ok else "last_error"] = time.monotonic()


def growth(memory: list[tuple], name: str) -> float:
    """Least-squares slope of a server's RSS over the second half of the load [MB/min]
    (the first half includes warm-up: allocator pools, DDS buffers)."""
    column = 1 if name == "ff" else 2
    half = [m for m in memory if m[0] >= memory[-1][0] / 2]
    t = np.array([m[0] for m in half])
    rss = np.array([m[column] for m in half])
    return float(np.polyfit(t, rss, 1)[0] * 60.0) if len(half) > 2 else float("nan")


def run_load(node, servers: dict, ff_args: list[str], logs: Path, seconds: float,
             stop: threading.Event, stats: dict) -> dict:
    """The load, then the restart of the feedforward server under it; runs in a work
    thread while the main thread spins ``node``. Returns the memory series and the
    restart's numbers."""
    ff_req = GetFeedforward.Request(reference=REF, policy="mass+nn_ilc")
    ff_clients = [node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
                  for _ in range(8)]
    sim_clients = [node.create_client(RunTrial, "/mmpa_sim/run_trial") for _ in range(4)]
    for c in ff_clients + sim_clients:
        if not c.wait_for_service(timeout_sec=60):
            raise RuntimeError("servers did not come up:\n"
                               + "".join(p.output() for p in servers.values()))
    ff_answer = call_from_thread(ff_clients[0], ff_req, 20)
    sim_req = RunTrial.Request(references=[REF], feedforward=[ff_answer.feedforward])
    mem0 = {k: node_memory_mb(p, "VmRSS") for k, p in servers.items()}
    workers = [threading.Thread(target=hammer, args=(c, ff_req, stop, stats["ff"], 5.0))
               for c in ff_clients]
    workers += [threading.Thread(target=hammer, args=(c, sim_req, stop, stats["sim"], 10.0))
                for c in sim_clients]
    for w in workers:
        w.start()
    try:
        memory = []  # (t [s], ff RSS, sim RSS [MB]) once a second
        t_start = time.monotonic()
        while (t := time.monotonic() - t_start) < seconds and not stop.is_set():
            memory.append((t, node_memory_mb(servers["ff"], "VmRSS"),
                           node_memory_mb(servers["sim"], "VmRSS")))
            time.sleep(1.0)
        mem1 = {k: node_memory_mb(p, "VmRSS") for k, p in servers.items()}
        ok_before = len(stats["ff"]["latency"])
        failed_before = {k: len(v["failed"]) for k, v in stats.items()}
        # Fault: the feedforward server restarted under load.
        down_at = time.monotonic()
        servers["ff"].stop()
        time.sleep(3.0)
        servers["ff"] = NodeProcess("tail_ilc_ff", "server", ff_args, logs / "ff2.log")
        deadline = time.monotonic() + 60
        while (time.monotonic() < deadline and not stop.is_set()
               and stats["ff"].get("last_ok", 0) < down_at + 3.0):
            time.sleep(0.1)
        back_after = stats["ff"].get("last_ok", 0) - down_at
        time.sleep(2.0)
    finally:
        stop.set()
        for w in workers:
            w.join(30)
    return {"memory": memory, "mem0": mem0, "mem1": mem1, "ok_before": ok_before,
            "failed_before": failed_before, "back_after": back_after}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", default="models/paper")
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    domain, lock = use_private_domain()
    logs = Path(tempfile.mkdtemp())
    ff_args = ["--ros-args", "-p", f"model:={args.model}", "-p", "publish_feedforward:=false"]
    servers = {"ff": NodeProcess("tail_ilc_ff", "server", ff_args, logs / "ff.log"),
               "sim": NodeProcess("mmpa_sim", "sim", [], logs / "sim.log")}
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_load", context=context)
    stats = {name: {"latency": [], "failed": [], "timeouts": 0} for name in ("ff", "sim")}
    stop = threading.Event()
    try:
        run = spin_until_done(node, lambda: run_load(node, servers, ff_args, logs,
                                                     args.seconds, stop, stats),
                              num_threads=6, on_interrupt=stop.set, grace=40.0)
    except KeyboardInterrupt:
        raise SystemExit("bench/load.py: interrupted; nothing reported") from None
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for proc in servers.values():
            proc.stop()
        lock.close()
    memory, failed_before = run["memory"], run["failed_before"]
    results = {"seconds": args.seconds}
    for name in ("ff", "sim"):
        lat = stats[name]["latency"]
        results[name] = {"calls_ok": len(lat), "failed_during_load": failed_before[name],
                         "rss_growth_mb_per_min_second_half": growth(memory, name),
                         "median_ms": 1e3 * percentile(lat, 50),
                         "p95_ms": 1e3 * percentile(lat, 95),
                         "p99_ms": 1e3 * percentile(lat, 99), "rss_mb_start": run["mem0"][name],
                         "rss_mb_end": run["mem1"][name]}
    results["memory_mb"] = [{"t_s": t, "ff": a, "sim": b} for t, a, b in memory]
    results["restart"] = {"errors_while_down": len(stats["ff"]["failed"]) - failed_before["ff"],
                          "answers_again_after_s": run["back_after"],
                          "ok_calls_before": run["ok_before"]}
    rows = []
    for name, label in (("ff", "get_feedforward, 8 clients"), ("sim", "run_trial, 4 clients")):
        r = results[name]
        rows.append((label, f"{r['calls_ok']} ok, {r['failed_during_load']} failed; "
                     f"p50/p95/p99 {r['median_ms']:.0f}/{r['p95_ms']:.0f}/{r['p99_ms']:.0f} ms",
                     "0 failed", "yes" if r["failed_during_load"] == 0 else "NO"))
        slope = r["rss_growth_mb_per_min_second_half"]
        rows.append((f"  {name} server memory start / end; growth in the 2nd half",
                     f"{r['rss_mb_start']:.0f} / {r['rss_mb_end']:.0f} MB; {slope:+.1f} MB/min",
                     "flat (< 5 MB/min)", "yes" if abs(slope) < 5 else "NO"))
    rs = results["restart"]
    rows.append(("feedforward server restarted under load",
                 f"{rs['errors_while_down']} clear errors while down, answers again after "
                 f"{rs['answers_again_after_s']:.1f} s", "", ""))
    report("load", results, rows)


if __name__ == "__main__":
    main()
