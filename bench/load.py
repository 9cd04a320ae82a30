"""The graph under load, in one run: the feedforward server's unloaded latency (1000
calls one after another, once every node serves and the machine is at rest); then,
while 12 learn goals stay in flight on the expert with 2 sims (at cpu_nice 10, sent by
a process of their own, as a learning client would be), 16 clients (in one process;
--client-processes shares them among more) calling /tail_ilc_ff/get_feedforward for
--seconds (default 120) at --rate calls per second each (default 2), and as many again
back to back (the server's throughput: their latency is 16 / throughput, Little's
law); then the feedforward server restarted while 4 clients keep calling (clear errors
while it is down, then answers again). During the load this process holds no client of
the server: every answer reaches every client (service_call.OnDemandClient). The
processes that call freeze their start-up objects from the cyclic GC first, as the nodes
do (node_main.freeze_startup_objects).

    python bench/load.py --model reports/<run>/model [--seconds 120]

Reports failed calls and false timeouts (a call that timed out while its server lived)
of both services, the goals (succeeded, aborted, and "did not answer" in the expert's
log), latency percentiles, paced p99 / unloaded p99 (target <= 5), and the nodes'
memory at the start and the end with its growth over the second half (flat = no leak)."""
from __future__ import annotations

import argparse
import multiprocessing
import os
import random
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from action_msgs.msg import GoalStatus
from benchlib import node_memory_mb, percentile, report
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from rclpy.task import Future

from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_common.cpu_priority import lower_cpu_priority
from tail_ilc_common.node_main import freeze_startup_objects, spin_until_done
from tail_ilc_common.node_process import NodeProcess, use_private_domain
from tail_ilc_common.service_call import (
    ServiceTimeout,
    call_from_thread,
    shared_service_qos,
)
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.srv import GetFeedforward
from trajectory_server.generate import generate_trajectory

REF = trajectory_to_msg(generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 375.0, 3.5e4),
                                            start_time=0.1))
UNLOADED_CALLS = 1000  # p99 = the 10th largest (of 200: the 2nd, 14-28 ms between runs)
GOAL_TIMEOUT_S = 60.0  # a goal's acceptance or result not received within this is lost
FF_TIMEOUT_S = 10.0
NODES = ("ff", "expert", "sim1", "sim2")
LEARNER_NICE = 10  # learning beside a serving server (docs/faults.md)
LEARNER = ("-p", f"cpu_nice:={LEARNER_NICE}")


def hammer(client, request, stop: threading.Event, out: dict, server_up,
           rate_hz: float = 0.0) -> None:
    """Call until ``stop``: back to back, or one call per 1/``rate_hz`` s from a random
    phase (clients started together would otherwise call in bursts); a timeout while
    ``server_up()`` is false."""
    next_call = time.monotonic()
    if rate_hz > 0:
        stop.wait(random.uniform(0.0, 1.0 / rate_hz))
        next_call = time.monotonic()
    while not stop.is_set():
        if rate_hz > 0:
            next_call += 1.0 / rate_hz
        t0, sent = time.perf_counter(), time.time()
        try:
            res = call_from_thread(client, request, FF_TIMEOUT_S)
            ok = res is not None and res.success
            if ok:  # the answer's stamp is taken when its signal is ready (same clock)
                stamp = res.feedforward.header.stamp
                ready = stamp.sec + 1e-9 * stamp.nanosec
                out["compute"].append(res.compute_time)
                out["to_ready"].append(ready - sent)
                out["back"].append(time.time() - ready)
            else:
                out["messages"].add(res.message if res is not None else "no answer")
        except ServiceTimeout:
            ok = False
            out["timeouts"] += 1
            if server_up():
                out["false_timeouts"] += 1
        (out["latency"] if ok else out["failed"]).append(time.perf_counter() - t0)
        out["last_ok" if ok else "last_error"] = time.monotonic()
        if rate_hz > 0:
            stop.wait(max(0.0, next_call - time.monotonic()))


def ff_clients(node, n: int) -> list:
    """``n`` get_feedforward clients of ``node``, once the server is there, with the
    project's QoS for a service many clients share (every answer reaches every client of
    the service, in every process: service_call.shared_service_qos)."""
    clients = [node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward",
                                  qos_profile=shared_service_qos()) for _ in range(n)]
    for c in clients:
        if not c.wait_for_service(timeout_sec=60):
            raise RuntimeError("the feedforward server did not come up")
    return clients


def client_process(domain_id: int, n: int, phases: list, ff_pid: int, ready, results
                   ) -> None:
    """``n`` clients in a process of their own (users of the server are processes of
    their own, each with its own interpreter and executor): for each (rate, start,
    stop) of ``phases`` they call from ``start`` until ``stop`` is set, and put their
    stats on ``results``."""
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node(f"bench_load_clients_{os.getpid()}", context=context)

    def server_up() -> bool:
        try:
            os.kill(ff_pid, 0)
            return True
        except OSError:
            return False

    def work() -> None:
        clients = ff_clients(node, n)
        request = GetFeedforward.Request(reference=REF)
        freeze_startup_objects()  # as the nodes do: a full collection over this process's
        ready.put(os.getpid())    # objects stopped all 16 clients for up to 140 ms
        for rate, start, stop in phases:
            start.wait()
            out, done = new_stats(), threading.Event()
            workers = [threading.Thread(target=hammer, args=(c, request, done, out,
                                                             server_up, rate))
                       for c in clients]
            for w in workers:
                w.start()
            stop.wait()
            done.set()
            for w in workers:
                w.join(60)
            results.put({**out, "messages": sorted(out["messages"])})

    try:
        spin_until_done(node, work, num_threads=8)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def merged(parts: list[dict]) -> dict:
    """The stats of every client process as one."""
    out = new_stats()
    for part in parts:
        for key in ("latency", "compute", "to_ready", "back", "failed"):
            out[key] += part[key]
        out["timeouts"] += part["timeouts"]
        out["false_timeouts"] += part["false_timeouts"]
        out["messages"] |= set(part["messages"])
    return out


def new_stats() -> dict:
    return {"latency": [], "compute": [], "to_ready": [], "back": [], "failed": [],
            "timeouts": 0, "false_timeouts": 0, "messages": set()}


def goals(node, stop: threading.Event, out: dict, in_flight: int) -> None:
    """Keep ``in_flight`` learn goals in flight (a new one for each that ends) until
    ``stop``. On a node of its own spun in this thread: rclpy's ActionClient registers a
    sent goal after sending it, so an executor in another thread can take the answer
    first and drop it ("Ignoring unexpected goal response")."""
    own = rclpy.create_node("bench_load_goals", context=node.context)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(own)
    deep = QoSProfile(depth=10 * in_flight + 10, reliability=QoSReliabilityPolicy.RELIABLE)
    client = ActionClient(own, LearnFeedforward, "/ilc_expert/learn",  # answers kept: see
                          goal_service_qos_profile=deep, result_service_qos_profile=deep,
                          cancel_service_qos_profile=deep)  # the clients' comment below
    try:
        if not client.wait_for_server(timeout_sec=60):
            raise RuntimeError("the expert did not come up")
        keep_in_flight(executor, client, stop, out, in_flight)
    finally:
        executor.shutdown()
        own.destroy_node()


def goal_process(domain_id: int, in_flight: int, stop, results) -> None:
    """``goals`` in a process of its own (the learning client is not one of the
    feedforward clients: in their process it would hold their GIL), at the learners'
    nice value (it is batch work as they are); its counts go to ``results`` when
    ``stop`` is set."""
    lower_cpu_priority(LEARNER_NICE)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("bench_load_learner", context=context)
    out = {"succeeded": 0, "aborted": 0, "other": 0, "rejected": 0, "lost_sent": 0,
           "lost_running": 0, "messages": set()}
    try:
        goals(node, stop, out, in_flight)
    finally:
        results.put({**out, "messages": sorted(out["messages"])})
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def keep_in_flight(executor, client, stop: threading.Event, out: dict, in_flight: int) -> None:
    flying: list = []
    k = 0
    while not stop.is_set() or flying:
        while not stop.is_set() and len(flying) < in_flight:
            ref = trajectory_to_msg(generate_trajectory(MotionProfile(
                0.05 + 0.01 * (k % 10), 0.3, 7.5, 375.0, 3.5e4), start_time=0.1))
            ref.id = f"load-{k:04d}"
            flying.append(["sent", client.send_goal_async(LearnFeedforward.Goal(
                references=[ref], max_trials=3, tolerance=0.0)), time.monotonic()])
            k += 1
        for item in list(flying):
            state, future, sent = item
            if not future.done():
                if time.monotonic() - sent > GOAL_TIMEOUT_S:  # its answer never came
                    out[f"lost_{state}"] += 1
                    flying.remove(item)
                continue
            if state == "sent":
                handle = future.result()
                if not handle.accepted:
                    out["rejected"] += 1
                    flying.remove(item)
                else:
                    item[:] = ["running", handle.get_result_async(), time.monotonic()]
                continue
            flying.remove(item)
            res = future.result()
            key = {GoalStatus.STATUS_SUCCEEDED: "succeeded",
                   GoalStatus.STATUS_ABORTED: "aborted"}.get(res.status, "other")
            out[key] += 1
            if key != "succeeded":
                out["messages"].add(res.result.message)
        executor.spin_until_future_complete(Future(), timeout_sec=0.05)  # all callbacks due


def cpu_times() -> list[int]:
    """The machine's CPU time counters (/proc/stat: user nice system idle iowait irq
    softirq steal) [clock ticks]."""
    with open("/proc/stat") as stat:
        return [int(v) for v in stat.readline().split()[1:9]]


def cpu_shares(before: list[int], after: list[int]) -> list[float]:
    """Each cpu_times() counter's share of the CPU time between two readings."""
    delta = [b - a for a, b in zip(before, after, strict=True)]
    return [d / max(sum(delta), 1) for d in delta]


def steal_share(before: list[int], after: list[int]) -> float:
    """Share of the CPU time the host took for other guests between two cpu_times()."""
    return cpu_shares(before, after)[7]


def wait_for_rest(node, services: list[str], timeout_s: float = 120.0,
                  busy_below: float = 0.25) -> None:
    """Until every one of ``services`` is in the graph and the machine is at rest (its
    busy share over one second below ``busy_below``): the unloaded calls come after the
    other nodes' start-up (a sim computes its design's margins for seconds)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        names = {name for name, _ in node.get_service_names_and_types()}
        if set(services) <= names:
            before = cpu_times()
            time.sleep(1.0)
            shares = cpu_shares(before, cpu_times())
            if 1 - shares[3] - shares[4] < busy_below:  # not idle, not waiting for I/O
                return
        else:
            time.sleep(0.2)
    raise RuntimeError(f"the graph did not come to rest within {timeout_s:.0f} s "
                       f"(services {services})")


def growth(memory: list[dict], name: str) -> float:
    """Least-squares slope of a node's RSS over the second half of the load [MB/min]
    (the first half includes warm-up: allocator pools, DDS buffers)."""
    half = [m for m in memory if m["t_s"] >= memory[-1]["t_s"] / 2]
    if len(half) < 3:
        return float("nan")
    return float(np.polyfit([m["t_s"] for m in half], [m[name] for m in half], 1)[0] * 60.0)


def memory_now(proc: dict) -> dict:
    return {k: node_memory_mb(proc[k], "VmRSS") for k in NODES}


def run_load(node, proc: dict, ff_args: list[str], logs: Path, args, stop: threading.Event,
             stats: dict) -> dict:
    """Unloaded latency, the load, then the restart of the feedforward server under it;
    runs in a work thread while the main thread spins ``node``."""
    ff_req = GetFeedforward.Request(reference=REF)  # the default policy
    try:
        (client,) = ff_clients(node, 1)  # the unloaded calls
    except RuntimeError as exc:
        raise RuntimeError(f"{exc}:\n{proc['ff'].output()}") from None
    wait_for_rest(node, ["/mmpa_sim/run_trial", "/mmpa_sim_2/run_trial",
                         "/ilc_expert/learn/_action/send_goal"])
    freeze_startup_objects()  # the same for the unloaded calls as for the clients
    unloaded = []
    for _ in range(UNLOADED_CALLS + 5):
        t0 = time.perf_counter()
        assert call_from_thread(client, ff_req, FF_TIMEOUT_S).success
        unloaded.append(time.perf_counter() - t0)
    unloaded = unloaded[5:]
    node.destroy_client(client)  # it would take every answer of the load (OnDemandClient)
    mem0 = memory_now(proc)
    spawn = multiprocessing.get_context("spawn")
    goals_stop, goals_out = spawn.Event(), spawn.Queue()
    learner = spawn.Process(target=goal_process, args=(args.domain, args.goals, goals_stop,
                                                       goals_out))
    rates = {"paced": args.rate, "back_to_back": 0.0}
    signals = {phase: (spawn.Event(), spawn.Event()) for phase in rates}
    ready, results = spawn.Queue(), spawn.Queue()
    sizes = [len(part) for part in np.array_split(np.arange(args.clients),
                                                  args.client_processes)]
    users = [spawn.Process(target=client_process, args=(
        args.domain, size, [(rates[p], *signals[p]) for p in rates], proc["ff"].pid,
        ready, results)) for size in sizes]
    memory, phases, steal = [], {}, {}
    t_start = time.monotonic()
    try:
        learner.start()
        for user in users:
            user.start()
        for _ in users:
            ready.get(timeout=120)
        for phase in rates:
            start, end = signals[phase]
            start.set()
            t_phase, cpu0 = time.monotonic(), cpu_times()
            while time.monotonic() - t_phase < args.seconds and not stop.is_set():
                memory.append({"t_s": time.monotonic() - t_start, **memory_now(proc)})
                time.sleep(1.0)
            end.set()
            steal[phase] = steal_share(cpu0, cpu_times())
            stats[phase] = merged([results.get(timeout=120) for _ in users])
            phases[phase] = time.monotonic() - t_phase
        mem1 = memory_now(proc)
        goals_stop.set()
        stats["goals"] = goals_out.get(timeout=GOAL_TIMEOUT_S + 60)
        goals_in_load = {k: v for k, v in stats["goals"].items() if k != "messages"}
        # Fault: the feedforward server restarted under load.
        clients = ff_clients(node, 4)
        stats["restart"] = new_stats()
        done = threading.Event()
        workers = [threading.Thread(target=hammer, args=(
            c, ff_req, done, stats["restart"],
            lambda: proc["ff"].alive() and not proc.get("restarting"))) for c in clients]
        for w in workers:
            w.start()
        time.sleep(2.0)
        proc["restarting"] = True
        down_at = time.monotonic()
        proc["ff"].stop()
        time.sleep(3.0)
        proc["ff"] = NodeProcess("tail_ilc_ff", "server", ff_args, logs / "ff2.log")
        deadline = time.monotonic() + 60
        while (time.monotonic() < deadline and not stop.is_set()
               and stats["restart"].get("last_ok", 0) < down_at + 3.0):
            time.sleep(0.1)
        back_after = stats["restart"].get("last_ok", 0) - down_at
        done.set()
        for w in workers:
            w.join(60)
    finally:
        stop.set()
        goals_stop.set()
        for start, end in signals.values():
            start.set()
            end.set()
        for child in (*users, learner):
            if child.pid is not None:  # started
                child.join(GOAL_TIMEOUT_S + 60)
                if child.is_alive():
                    child.kill()
    return {"memory": memory, "mem0": mem0, "mem1": mem1, "back_after": back_after,
            "unloaded": unloaded, "goals": goals_in_load, "phase_s": phases, "steal": steal}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", required=True, help="model directory (from train)")
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--clients", type=int, default=16, help="get_feedforward clients")
    parser.add_argument("--goals", type=int, default=12, help="learn goals in flight")
    parser.add_argument("--rate", type=float, default=2.0,
                        help="calls per second of each client in the paced phase")
    parser.add_argument("--client-processes", type=int, default=1,
                        help="processes the clients are shared among")
    parser.add_argument("--ff-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="a parameter of the feedforward server (repeatable), e.g. "
                             "switch_interval:=0.005 (Python's default)")
    args = parser.parse_args()
    domain, lock = use_private_domain()
    args.domain = domain
    logs = Path(tempfile.mkdtemp())
    ff_args = ["--ros-args", "-p", f"model:={args.model}", "-p", "publish_feedforward:=false",
               "-p", "record:=false",
               *(arg for param in args.ff_param for arg in ("-p", param))]
    proc = {"ff": NodeProcess("tail_ilc_ff", "server", ff_args, logs / "ff.log"),
            "sim1": NodeProcess("mmpa_sim", "sim", ["--ros-args", "-p",
                                                    "publish_pose_wrench:=false", *LEARNER],
                                logs / "sim1.log"),
            "sim2": NodeProcess("mmpa_sim", "sim", ["--ros-args", "-r", "__node:=mmpa_sim_2",
                                                    "-p", "publish_pose_wrench:=false",
                                                    *LEARNER], logs / "sim2.log"),
            "expert": NodeProcess("ilc_expert", "expert", ["--ros-args", "-p",
                                                           "sim_nodes:=mmpa_sim,mmpa_sim_2",
                                                           *LEARNER],
                                  logs / "expert.log")}
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bench_load", context=context)
    stats = {"goals": {"succeeded": 0, "aborted": 0, "other": 0, "rejected": 0,
                       "lost_sent": 0, "lost_running": 0, "messages": set()}}
    stop = threading.Event()
    try:
        run = spin_until_done(node, lambda: run_load(node, proc, ff_args, logs, args, stop,
                                                     stats),
                              num_threads=8, on_interrupt=stop.set, grace=120.0)
    except KeyboardInterrupt:
        raise SystemExit("bench/load.py: interrupted; nothing reported") from None
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        expert_log = proc["expert"].output()
        ff_log = (logs / "ff.log").read_text()
        for p in proc.values():
            if isinstance(p, NodeProcess):
                p.stop()
        lock.close()
    p99_unloaded = 1e3 * percentile(run["unloaded"], 99)
    results = {
        "seconds_per_phase": args.seconds, "model": args.model, "ff_clients": args.clients,
        "rate_hz_per_client_paced": args.rate, "goals": args.goals,
        "client_processes": args.client_processes, "ff_params": args.ff_param,
        "unloaded": {"calls": len(run["unloaded"]),
                     "median_ms": 1e3 * percentile(run["unloaded"], 50),
                     "p99_ms": p99_unloaded},
        "server_says": [ln for ln in ff_log.splitlines() if "answered" in ln],
        "learn": {**run["goals"], "did_not_answer_in_expert_log":
                  expert_log.count("did not answer"),
                  "failure_messages": sorted(stats["goals"]["messages"])},
        "memory_mb": {"start": run["mem0"], "end": run["mem1"],
                      "growth_mb_per_min_second_half": {k: growth(run["memory"], k)
                                                        for k in NODES}},
        "memory_series_mb": run["memory"],
        "restart": {"errors_while_down": len(stats["restart"]["failed"]),
                    "answers_again_after_s": run["back_after"]}}
    for phase in ("paced", "back_to_back"):
        st, lat = stats[phase], stats[phase]["latency"]
        results[phase] = {"calls_ok": len(lat), "failed": len(st["failed"]),
                          "false_timeouts": st["false_timeouts"],
                          "answers_per_s": len(lat) / run["phase_s"][phase],
                          "cpu_steal_share": run["steal"][phase],
                          "median_ms": 1e3 * percentile(lat, 50),
                          "p95_ms": 1e3 * percentile(lat, 95),
                          "p99_ms": 1e3 * percentile(lat, 99),
                          "p99_over_unloaded": 1e3 * percentile(lat, 99) / p99_unloaded,
                          "server_compute_p50_ms": 1e3 * percentile(st["compute"], 50),
                          "server_compute_p99_ms": 1e3 * percentile(st["compute"], 99),
                          "sent_to_signal_ready_p99_ms": 1e3 * percentile(st["to_ready"], 99),
                          "signal_ready_to_received_p99_ms": 1e3 * percentile(st["back"], 99),
                          "failure_messages": sorted(st["messages"])}
    g = results["learn"]
    rows = [("get_feedforward unloaded, p50/p99",
             f"{results['unloaded']['median_ms']:.1f}/{p99_unloaded:.1f} ms", "", "")]
    procs = (f" in {args.client_processes} processes" if args.client_processes > 1
             else " in one process")
    for phase, label in (("paced", f"{args.clients} clients{procs} at {args.rate:g} Hz each"),
                         ("back_to_back", f"{args.clients} clients{procs} back to back")):
        r = results[phase]
        rows.append((f"get_feedforward, {label}",
                     f"{r['calls_ok']} ok ({r['answers_per_s']:.0f}/s), {r['failed']} failed, "
                     f"{r['false_timeouts']} false timeouts; host steal "
                     f"{100 * r['cpu_steal_share']:.1f} %", "0 failed, 0 false timeouts",
                     "yes" if r["failed"] == 0 and r["false_timeouts"] == 0 else "NO"))
        rows.append(("  p50/p95/p99; p99 / unloaded p99",
                     f"{r['median_ms']:.0f}/{r['p95_ms']:.0f}/{r['p99_ms']:.0f} ms; "
                     f"{r['p99_over_unloaded']:.1f}x", "<= 5x" if phase == "paced" else "",
                     ("yes" if r["p99_over_unloaded"] <= 5 else "NO") if phase == "paced"
                     else ""))
        rows.append(("  server's compute p50/p99 (compute_time)",
                     f"{r['server_compute_p50_ms']:.0f}/{r['server_compute_p99_ms']:.0f} ms",
                     "", ""))
        rows.append(("  p99 sent -> signal ready; ready -> received",
                     f"{r['sent_to_signal_ready_p99_ms']:.0f}; "
                     f"{r['signal_ready_to_received_p99_ms']:.0f} ms", "", ""))
    rows.append((f"learn goals, {args.goals} in flight on 2 sims",
                 f"{g['succeeded']} succeeded, {g['aborted']} aborted, {g['rejected']} "
                 f"rejected, {g['lost_sent'] + g['lost_running']} answers lost; "
                 f"'did not answer' x{g['did_not_answer_in_expert_log']}",
                 "0 aborted, 0 lost, 0 false timeouts",
                 "yes" if g["aborted"] == g["lost_sent"] == g["lost_running"] ==
                 g["did_not_answer_in_expert_log"] == 0 else "NO"))
    for name in NODES:
        slope = results["memory_mb"]["growth_mb_per_min_second_half"][name]
        rows.append((f"  {name} memory start / end; growth in the 2nd half",
                     f"{run['mem0'][name]:.0f} / {run['mem1'][name]:.0f} MB; "
                     f"{slope:+.1f} MB/min", "flat (< 5 MB/min)",
                     "yes" if abs(slope) < 5 else "NO"))
    rs = results["restart"]
    rows.append(("feedforward server restarted under 4 clients",
                 f"{rs['errors_while_down']} clear errors while down, answers again after "
                 f"{rs['answers_again_after_s']:.1f} s", "", ""))
    report("load", results, rows)


if __name__ == "__main__":
    main()
