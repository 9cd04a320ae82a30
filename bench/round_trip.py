"""Where a get_feedforward round trip goes, in one run (issue 22, item 7).

    python bench/round_trip.py --model reports/<run>/model [--calls 200]

For a planar task (x and y, 20833 samples each) and the default policy, median and p99
of: the server's own steps in this process (the request's signals read and checked,
novelty, prediction of each axis and of both, against 3 ms for both, the answer's
messages built), the CDR
(de)serialization of request and answer, the round trip to a null server of the same
interface that answers a ready answer of the same size (DDS transfer and rclpy, no
compute), and the round trip to the real server, split by the compute time the server
reports in each answer. The target: the real round trip's p99 within 2x of (the
server's compute + the null round trip), medians. The in-process ``compute`` (the sum of
the server's steps of one call, measured as a whole, back to back on warm caches) is
shorter than the server's between calls, and its ratio is reported beside."""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import report, ros_session, summary_ms, timings
from rclpy.serialization import deserialize_message, serialize_message

from tail_ilc_common.conversions import to_float64_array, trajectory_to_msg
from tail_ilc_common.heap import bound_heap
from tail_ilc_common.node_main import freeze_startup_objects
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import call_service, shared_service_qos
from tail_ilc_common.threads import limit_compute_threads
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_ff.serving.server_node import field_names, task_references, task_signals
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GetFeedforward
from trajectory_server.planar_class import PlanarClass
from trajectory_server.trajectory_class import class_file

NULL_SERVER = """
import sys, numpy as np, rclpy
from tail_ilc_common.conversions import to_float64_array
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GetFeedforward
rclpy.init()
node = rclpy.create_node("null_feedforward")
n, axes = int(sys.argv[1]), sys.argv[2].split(",")
signals = [FeedforwardSignal(axis=a, force=to_float64_array(np.zeros(n))) for a in axes]
def answer(_request, response):
    response.success, response.feedforward, response.feedforwards = True, signals[0], signals
    return response
node.create_service(GetFeedforward, "/null_feedforward/get_feedforward", answer)
print("serving", flush=True)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def planar_task() -> list:
    """The first planar task of the test set (both axes move), as Trajectory messages."""
    tasks = PlanarClass.from_yaml(class_file("planar_class.yaml"))
    member = next(m for m in tasks.members("test") if m.kind == "planar")
    return [trajectory_to_msg(t) for t in tasks.task(member)]


def steps(model_dir: str, request, calls: int) -> dict:
    """The server's steps on ``request``, in this process [s each call], one compute
    thread and the heap bounded as in the server; each call reads the request afresh
    (new arrays: the features the x model computed are reused by the y model of the same
    request only, planar_features.py)."""
    bound_heap(reuse_pages=True)  # the server's (server_node.main)
    limit_compute_threads(1)
    models = load_models(model_dir)
    for model in models.models.values():
        model.warm_up()
    freeze_startup_objects()  # as the server does; this process calls the servers too
    refs_msgs, names = task_references(request), field_names(request)
    first = models.for_axis(refs_msgs[0].axis)
    policy = first.resolve("")
    axes = [r.axis for r in refs_msgs]
    out = {k: [] for k in ("read_and_check", "novelty", "predict", "build_answer", "compute",
                           *(f"predict_{a}" for a in axes))}
    for _ in range(calls + 2):
        t0 = time.perf_counter()
        refs = task_signals(refs_msgs, models, names, 200_000)
        t1 = time.perf_counter()
        first.novelty_score(refs), first.novelty.range_score(refs)
        t2 = time.perf_counter()
        forces = []
        for axis in axes:    # (the first axis also filters the signals both use)
            ta = time.perf_counter()
            forces.append(models.for_axis(axis).predict(policy, refs)[0])
            out[f"predict_{axis}"].append(time.perf_counter() - ta)
        t3 = time.perf_counter()
        signals = [FeedforwardSignal(trajectory_id=r.id, axis=r.axis,
                                     sample_time=r.sample_time, force=to_float64_array(f),
                                     policy=policy)
                   for r, f in zip(refs_msgs, forces, strict=True)]
        t4 = time.perf_counter()
        for key, value in zip(("read_and_check", "novelty", "predict", "build_answer",
                               "compute"), (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0),
                              strict=True):
            out[key].append(value)
    out = {k: v[2:] for k, v in out.items()}  # the first two warm up
    response = GetFeedforward.Response(success=True, feedforward=signals[0],
                                       feedforwards=signals)
    request_cdr, response_cdr = serialize_message(request), serialize_message(response)
    out["cdr_request"] = timings(lambda: (serialize_message(request), deserialize_message(
        request_cdr, GetFeedforward.Request)), calls)
    out["cdr_answer"] = timings(lambda: (serialize_message(response), deserialize_message(
        response_cdr, GetFeedforward.Response)), calls)
    return {**out, "policy": policy, "request_bytes": len(request_cdr),
            "answer_bytes": len(response_cdr)}


def round_trips(node, name: str, request, calls: int) -> tuple[list[float], list[float]]:
    """Round trips [s] of ``calls`` calls after 5 warm-up calls, and the compute time
    the server reports in each answer [s] (0 from the null server)."""
    client = node.create_client(GetFeedforward, name, qos_profile=shared_service_qos())
    for _ in range(5):
        assert call_service(node, client, request, timeout=60.0).success
    out, compute = [], []
    for _ in range(calls):
        t0 = time.perf_counter()
        response = call_service(node, client, request, timeout=60.0)
        out.append(time.perf_counter() - t0)
        compute.append(response.compute_time)
    return out, compute


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", required=True, help="model directory (from train)")
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("-p", dest="params", action="append", default=[],
                        metavar="NAME:=VALUE", help="a parameter of the server (repeat it)")
    args = parser.parse_args()
    request = GetFeedforward.Request(references=planar_task())
    n, axes = len(request.references[0].position), [r.axis for r in request.references]
    # predict_<axis>: that axis' model alone (the first also filters the signals both use)
    parts = steps(args.model, request, args.calls)
    with ros_session("bench_round_trip") as node:
        null = subprocess.Popen([sys.executable, "-c", NULL_SERVER, str(n), ",".join(axes)],
                                stdout=subprocess.PIPE, text=True)
        try:
            assert null.stdout.readline().strip() == "serving"
            null_rtt, _ = round_trips(node, "/null_feedforward/get_feedforward", request,
                                      args.calls)
        finally:
            null.terminate()
            null.wait(10)
        server = NodeProcess("tail_ilc_ff", "server", [
            "--ros-args", "-p", f"model:={args.model}", "-p", "record:=false",
            *(a for p in args.params for a in ("-p", p))],
            Path(tempfile.mkdtemp()) / "ff.log")
        try:
            real_rtt, served = round_trips(node, "/tail_ilc_ff/get_feedforward", request,
                                           args.calls)
        finally:
            server.stop()
    compute_keys = ("read_and_check", "novelty", "predict", "build_answer")
    results = {k: summary_ms(v) for k, v in parts.items() if isinstance(v, list)}
    results.update(policy=parts["policy"], request_bytes=parts["request_bytes"],
                   answer_bytes=parts["answer_bytes"], null_round_trip=summary_ms(null_rtt),
                   round_trip=summary_ms(real_rtt), server_compute=summary_ms(served),
                   round_trip_less_compute=summary_ms(
                       [r - c for r, c in zip(real_rtt, served, strict=True)]))
    # the bound: the server's own compute time (what its answers report) and the null
    # round trip; the same request computed back to back in this process runs on warm
    # caches and is faster than a server's compute between calls (reported beside it)
    null = results["null_round_trip"]["median_ms"]
    compute = results["server_compute"]["median_ms"]
    bound, in_process_bound = compute + null, results["compute"]["median_ms"] + null
    results["compute_median_ms"], results["bound_ms"] = compute, bound
    results["p99_over_bound"] = results["round_trip"]["p99_ms"] / bound
    results["p99_over_in_process_bound"] = results["round_trip"]["p99_ms"] / in_process_bound
    rows = [(f"{k}, median / p99", f"{results[k]['median_ms']:.2f} / "
             f"{results[k]['p99_ms']:.2f} ms", "", "")
            for k in (*compute_keys[:2], *(f"predict_{a}" for a in axes), *compute_keys[2:],
                      "compute", "cdr_request", "cdr_answer")]
    rows[2 + len(axes)] = (*rows[2 + len(axes)][:2], "<= 3 ms",
                           "yes" if results["predict"]["median_ms"] <= 3 else "NO")
    rows += [("null server round trip (transfer, rclpy), median / p99",
              f"{results['null_round_trip']['median_ms']:.2f} / "
              f"{results['null_round_trip']['p99_ms']:.2f} ms", "", ""),
             (f"server round trip ({parts['policy']}, x and y), median / p99",
              f"{results['round_trip']['median_ms']:.2f} / "
              f"{results['round_trip']['p99_ms']:.2f} ms", "", ""),
             ("  of it the server's compute (its answers' compute_time), median / p99",
              f"{results['server_compute']['median_ms']:.2f} / "
              f"{results['server_compute']['p99_ms']:.2f} ms", "", ""),
             ("  the rest (transfer, rclpy, queueing), median / p99",
              f"{results['round_trip_less_compute']['median_ms']:.2f} / "
              f"{results['round_trip_less_compute']['p99_ms']:.2f} ms", "", ""),
             ("p99 / (in-process compute + null round trip), medians",
              f"{results['p99_over_in_process_bound']:.2f}x ({in_process_bound:.2f} ms)",
              "", ""),
             ("p99 / (server's compute + null round trip), medians",
              f"{results['p99_over_bound']:.2f}x ({bound:.2f} ms)", "<= 2x",
              "yes" if results["p99_over_bound"] <= 2 else "NO")]
    report("round_trip", results, rows)


if __name__ == "__main__":
    main()
