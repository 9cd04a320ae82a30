"""``ros2 run tail_ilc_ff adapt [--tasks 10] [--trials 3]``: relearn the served model
after the plant changed (the server's plant_warning), through the running graph.

1. reads the feedforward server's ``model`` and ``dataset`` and the expert's
   ``datasets_dir`` (they must name the same dataset directory);
2. chooses the ``--tasks`` tasks of that dataset (of a seeded pool of ``--pool``) whose
   references excite the most coefficients of the served model (refit.informative_tasks);
3. sends each to ``/ilc_expert/learn`` warm-started from the server's answer, with
   ``--trials`` trials, to be appended to the dataset under a new id (``<id>.a<time>``);
4. sets the server's ``adapt_since`` to the time it started: the server refits at once
   with the tasks learned before down-weighted, and swaps the model in when the refit
   holds on the new tasks; waits for that on /diagnostics and prints it.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.utilities import remove_ros_args

from expert_dataset.dataset import ExpertDataset, dataset_ids, read_record
from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_common.service_call import ServiceTimeout, wait_for_service
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_ff.serving.refit import excitation, informative_tasks
from tail_ilc_msgs.action import LearnFeedforward


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_ff adapt", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", type=int, default=10, help="tasks to relearn (default 10)")
    p.add_argument("--trials", type=int, default=3,
                   help="trials per task, the first with the served answer (default 3)")
    p.add_argument("--pool", type=int, default=60,
                   help="dataset tasks the choice is made from (default 60)")
    p.add_argument("--seed", type=int, default=0, help="which pool (default 0)")
    p.add_argument("--server", default="/tail_ilc_ff", help="feedforward server node")
    p.add_argument("--expert", default="/ilc_expert", help="expert node")
    p.add_argument("--timeout", type=float, default=120.0,
                   help="seconds for one task's learning, and for the refit (default 120)")
    args = p.parse_args(argv)
    for name in ("tasks", "trials", "pool"):
        if getattr(args, name) < 1:
            p.error(f"--{name} {getattr(args, name)} must be >= 1")
    return args


def call(node, executor, srv_type, name: str, request, timeout: float):
    """A service call spun on ``executor``; ServiceTimeout when unanswered."""
    client = node.create_client(srv_type, name)
    if not wait_for_service(client, timeout, lambda text: print(f"adapt: {text}", flush=True)):
        raise ServiceTimeout(f"service {name} not available within {timeout} s")
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    if not future.done():
        raise ServiceTimeout(f"service {name} did not answer within {timeout} s")
    return future.result()


def get_params(node, executor, target: str, names: list[str], timeout: float) -> dict:
    res = call(node, executor, GetParameters, f"{target}/get_parameters",
               GetParameters.Request(names=names), timeout)
    if len(res.values) != len(names):
        raise ValueError(f"{target}: parameters {names} not all declared")
    return {n: rclpy.parameter.parameter_value_to_python(v)
            for n, v in zip(names, res.values, strict=True)}


def set_since(node, executor, target: str, since: float, timeout: float) -> None:
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=since)
    res = call(node, executor, SetParameters, f"{target}/set_parameters",
               SetParameters.Request(parameters=[Parameter(name="adapt_since", value=value)]),
               timeout)
    if not res.results or not res.results[0].successful:
        raise ValueError(f"{target}: adapt_since refused: "
                         f"{res.results[0].reason if res.results else 'no answer'}")


def choose(dataset: Path, model: str, args) -> list:
    """The tasks to relearn (records of the dataset), most informative first."""
    ids = dataset_ids(dataset)
    if not ids:
        raise ValueError(f"{dataset}: no tasks")
    rng = np.random.default_rng(args.seed)
    pool = [ids[i] for i in sorted(rng.permutation(len(ids))[:args.pool])]
    records = {i: read_record(dataset / "trajectories" / f"{i}.npz") for i in pool}
    models = load_models(model).models
    grams = {i: excitation(models, ExpertDataset({}, [r]).task_signals())
             for i, r in records.items()}
    return [records[i] for i in informative_tasks(grams, args.tasks)]


def learn(node, executor, client, record, name: str, stamp: int, args) -> tuple[bool, str]:
    """One task relearned warm-started and appended to dataset ``name``."""
    refs = [trajectory_to_msg(record.references[a]) for a in record.axes]
    for ref in refs:
        ref.id = f"{record.id}.a{stamp}"
    goal = LearnFeedforward.Goal(references=refs, max_trials=args.trials, tolerance=0.0,
                                 warm_start=True, dataset=name)
    future = client.send_goal_async(goal)
    executor.spin_until_future_complete(future, timeout_sec=args.timeout)
    handle = future.result() if future.done() else None
    if handle is None or not handle.accepted:
        return False, "goal not accepted"
    done = handle.get_result_async()
    executor.spin_until_future_complete(done, timeout_sec=args.timeout)
    if not done.done():
        handle.cancel_goal_async()
        return False, f"no result within {args.timeout} s (goal cancelled)"
    result = done.result().result
    return result.appended, result.message


def wait_for_refit(node, executor, server: str, since: float, timeout: float) -> dict | None:
    """The server's diagnostics once its last refit is the one made with ``adapt_since``
    = ``since`` (not one the arriving tasks made meanwhile)."""
    seen: dict = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == server:
                values = {kv.key: kv.value for kv in status.values}
                if abs(float(values.get("last_refit_since", 0) or 0) - round(since, 3)) < 2e-3:
                    seen.update(values, level=status.level, status=status.message)

    sub = node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    deadline = time.monotonic() + timeout
    while not seen and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.2)
    node.destroy_subscription(sub)
    return seen or None


def adapt(node, executor, args) -> int:
    server = get_params(node, executor, args.server, ["model", "dataset"], 10.0)
    expert = get_params(node, executor, args.expert, ["datasets_dir"], 10.0)
    dataset = Path(server["dataset"])
    if not server["dataset"] or not server["model"]:
        print(f"adapt: {args.server} has no {'dataset' if server['model'] else 'model'}: "
              "start it with model:=DIR dataset:=DIR", file=sys.stderr)
        return 2
    if dataset.resolve().parent != Path(expert["datasets_dir"]).resolve():
        print(f"adapt: the server refits from {dataset}, the expert appends to "
              f"{expert['datasets_dir']}/NAME: start the expert with "
              f"datasets_dir:={dataset.parent}", file=sys.stderr)
        return 2
    chosen = choose(dataset, server["model"], args)
    since, stamp = time.time(), int(time.time())
    print(f"[adapt] relearning {len(chosen)} of {dataset}'s tasks, {args.trials} trials "
          "each, warm-started from the served answer", flush=True)
    client = ActionClient(node, LearnFeedforward, f"{args.expert}/learn")
    if not client.wait_for_server(timeout_sec=10.0):
        print(f"adapt: action {args.expert}/learn not available", file=sys.stderr)
        return 3
    failed = 0
    for k, record in enumerate(chosen):
        ok, message = learn(node, executor, client, record, dataset.name, stamp, args)
        failed += not ok
        print(f"[adapt] {k + 1}/{len(chosen)} {record.id}: {message}", flush=True)
    set_since(node, executor, args.server, since, 10.0)
    print(f"[adapt] {args.server} adapt_since = {since:.0f}: refitting", flush=True)
    seen = wait_for_refit(node, executor, args.server, since, args.timeout)
    if seen is None:
        print(f"adapt: no refit reported within {args.timeout} s", file=sys.stderr)
        return 1
    print(f"[adapt] {seen.get('last_refit_version')}: {seen.get('last_refit_message')}")
    return 0 if not failed and seen.get("last_refit_accepted") == "True" else 1


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = rclpy.create_node("tail_ilc_ff_adapt")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        return adapt(node, executor, args)
    except (ServiceTimeout, ValueError, OSError) as exc:
        print(f"adapt: {exc}", file=sys.stderr)
        return 3
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
