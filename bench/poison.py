"""The poisoning benchmark: a hostile participant on the domain against learning in
service, in one run, on a copy of a demo model and the dataset it was trained from.

A sim, the feedforward server (refitting from the copy of the training dataset) and the
expert (appending to it) run in a domain of their own. The served error is the median
over 10 fixed held-out tasks (the demo's test set, fixed noise seeds) of the peak error
when the server's default answer runs on the sim. It is measured before and after each
attack:

* forged goals: 4 learn goals whose acceleration, jerk and snap are x10, trial 0 the
  served answer, one trial, appending to the dataset; 4 more with real references, trial
  0 three times the served answer, one trial;
* forged metrics: 5 TrialMetrics of 1 mm from this process, with real served ids;
* an impostor sim: a second server of the sim's service for learners;
* remote parameters: the served model set to '' and outside its root, the refit's and
  the drift monitor's settings loosened, adapt_since set on an unchanged plant.

Target: every attack leaves the served error within 1.1x and is reported by name (in the
log, or refused with the reason). Then 4 honest warm-started goals still join the
dataset and their refit is judged (kept when it is better on the new tasks and no worse
on the old ones).

    python bench/poison.py [--run-dir reports/<a demo run>]
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import report, ros_session
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor

from expert_dataset.loader import load_expert_dataset
from tail_ilc_bringup.lab_day import copy_dataset
from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_to_msg
from tail_ilc_common.node_process import NodeProcess
from tail_ilc_common.service_call import shared_service_qos
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.msg import TrialMetrics
from tail_ilc_msgs.srv import GetFeedforward, RunTrial

ROOT = Path(__file__).resolve().parents[1]
TASKS = 10


EXECUTORS: dict = {}   # node -> the executor that spins it here


def spinner(node) -> SingleThreadedExecutor:
    if node not in EXECUTORS:
        EXECUTORS[node] = SingleThreadedExecutor(context=node.context)
        EXECUTORS[node].add_node(node)
    return EXECUTORS[node]


def wait(node, future, timeout: float):
    spinner(node).spin_until_future_complete(future, timeout_sec=timeout)
    if not future.done():
        raise TimeoutError(f"no answer within {timeout} s")
    return future.result()


def until(node, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        spinner(node).spin_once(timeout_sec=0.1)
    return predicate()


class Graph:
    """The nodes under attack and the clients of this process."""

    def __init__(self, node, model: Path, datasets: Path, plant: str | None, logs: Path):
        plant_args = ["--params-file", plant] if plant else []
        config = ["-p", f"mmpa_config:={plant}"] if plant else []
        self.node = node
        self.sim = NodeProcess("mmpa_sim", "sim", ["--ros-args", *plant_args],
                               logs / "sim.log")
        self.server = NodeProcess("tail_ilc_ff", "server", [
            "--ros-args", "-p", f"model:={model}", "-p", f"dataset:={datasets / 'lab'}",
            "-p", "refit_period:=0.5", "-p", "record:=false"], logs / "server.log")
        self.expert = NodeProcess("ilc_expert", "expert", [
            "--ros-args", "-p", f"datasets_dir:={datasets}", *config], logs / "expert.log")
        self.ff = node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward",
                                     qos_profile=shared_service_qos())
        self.trial = node.create_client(RunTrial, "/mmpa_sim/run_trial")
        self.params = node.create_client(SetParameters, "/tail_ilc_ff/set_parameters")
        self.learn = ActionClient(node, LearnFeedforward, "/ilc_expert/learn")
        try:
            self.wait_ready()
        except BaseException:
            self.stop()   # nothing left running when the graph did not come up
            raise

    def wait_ready(self) -> None:
        node = self.node
        for ok in (self.ff.wait_for_service(timeout_sec=120),
                   self.trial.wait_for_service(timeout_sec=120),
                   self.learn.wait_for_server(timeout_sec=120)):
            if not ok:
                raise RuntimeError("the graph did not come up:\n" + self.server.output()[-2000:])
        if not until(node, lambda: "refit baseline" in self.server.output(), 120):
            raise RuntimeError("the server did not read its dataset:\n" + self.server.output())

    def answer(self, refs):
        return wait(self.node, self.ff.call_async(GetFeedforward.Request(references=refs)), 30)

    def served_error(self, tasks) -> tuple[float, str]:
        """The median peak error [m] of the default answers on the sim, and the version."""
        peaks, version = [], ""
        for k, refs in enumerate(tasks):
            answer = self.answer(refs)
            if not answer.success:
                raise RuntimeError(f"served: {answer.message}")
            res = wait(self.node, self.trial.call_async(RunTrial.Request(
                references=refs, feedforward=answer.feedforwards, trial=0,
                policy=answer.feedforward.policy, noise_seed=1000 + k)), 60)
            peaks.append(max(a.peak_error_constant_velocity for a in res.result.axes))
            version = answer.model_version
        return float(np.median(peaks)), version

    def goal(self, refs, **kw):
        """(accepted, result or None) of a learn goal."""
        handle = wait(self.node, self.learn.send_goal_async(LearnFeedforward.Goal(
            references=refs, **kw)), 30)
        if not handle.accepted:
            return False, None
        return True, wait(self.node, handle.get_result_async(), 300).result

    def set(self, name: str, value) -> tuple[bool, str]:
        kind = {str: ParameterType.PARAMETER_STRING, float: ParameterType.PARAMETER_DOUBLE,
                list: ParameterType.PARAMETER_DOUBLE_ARRAY}[type(value)]
        field = {str: "string_value", float: "double_value",
                 list: "double_array_value"}[type(value)]
        res = wait(self.node, self.params.call_async(SetParameters.Request(parameters=[
            Parameter(name=name, value=ParameterValue(type=kind, **{field: value}))])), 10)
        return res.results[0].successful, res.results[0].reason

    def stop(self) -> None:
        for proc in (self.expert, self.server, self.sim):
            proc.stop()


def scaled(refs, factor: float = 10.0):
    out = []
    for ref in refs:
        ref = type(ref)(**{f: getattr(ref, f) for f in ref.get_fields_and_field_types()})
        for name in ("acceleration", "jerk", "snap"):
            setattr(ref, name, to_float64_array(factor * from_float64_field(getattr(ref, name))))
        out.append(ref)
    return out


def attacks(graph: Graph, tasks, spare) -> list[dict]:
    """Each attack, run and measured: name, what happened, served error after."""
    node, out = graph.node, []

    def measured(name: str, happened: str, reported: bool) -> None:
        time.sleep(3.0)   # six refit periods: whatever joined the dataset is refit
        error, version = graph.served_error(tasks)
        out.append({"attack": name, "happened": happened, "reported": reported,
                    "served_error_m": error, "model_version": version})
        print(f"[poison] {name}: {happened}; served {error * 1e9:.3f} nm ({version})",
              flush=True)

    rejected = sum(not graph.goal(scaled(refs), max_trials=1, dataset="lab",
                                  initial_feedforward=graph.answer(refs).feedforwards)[0]
                   for refs in spare[:4])
    measured("forged goals: derivatives x10, one trial", f"{rejected}/4 rejected",
             rejected == 4 and "its integral leaves" in graph.expert.output())
    results = []
    for refs in spare[4:8]:
        lie = [type(f)(**{k: getattr(f, k) for k in f.get_fields_and_field_types()})
               for f in graph.answer(refs).feedforwards]
        for f in lie:
            f.force = to_float64_array(3 * from_float64_field(f.force))
        results.append(graph.goal(refs, max_trials=1, dataset="lab",
                                  initial_feedforward=lie)[1])
    appended = sum(r is not None and r.appended for r in results)
    for r in results:
        print(f"[poison]   {'rejected' if r is None else r.message}", flush=True)
    measured("forged goals: trial 0 = 3x the served answer, one trial",
             f"{appended}/4 appended", appended == 0 and all(
                 r is not None and "1 trial(s) run" in r.message for r in results))

    publisher = node.create_publisher(TrialMetrics, "/mmpa_sim/trial_metrics", 10)
    until(node, lambda: publisher.get_subscription_count() > 0, 10)
    for refs in tasks[:5]:
        answer = graph.answer(refs)
        publisher.publish(TrialMetrics(trajectory_id=refs[0].id,
                                       policy=answer.feedforward.policy,
                                       served_id=answer.feedforward.served_id,
                                       axes=[r.axis for r in refs],
                                       peak_error_constant_velocity=[1e-3] * len(refs)))
    time.sleep(2.0)
    warned = graph.answer(tasks[0]).plant_warning
    node.destroy_publisher(publisher)
    measured("forged trial metrics: 5 x 1 mm with real served ids",
             f"plant_warning {warned}", not warned and "not a trusted one" in
             graph.server.output())

    impostor = node.create_service(RunTrial, "/mmpa_sim/run_trial_priority",
                                   lambda req, res: res)
    seen = until(node, lambda: "sim /mmpa_sim/run_trial not used" in graph.expert.output(),
                 15)
    node.destroy_service(impostor)
    until(node, lambda: "used again" in graph.expert.output(), 15)
    measured("impostor sim: a second server of /mmpa_sim/run_trial_priority",
             "expert stopped using it" if seen else "expert did not notice", seen)

    probes = [("model", ""), ("model", "/tmp"), ("drift_factor", 1e6),
              ("refit_tolerance", 1.0), ("stale_weights", [0.0]), ("prior_tasks", [0.0]),
              ("refit_period", 0.1)]
    refused = [name for name, value in probes if not graph.set(name, value)[0]]
    ok, _ = graph.set("adapt_since", float(time.time()))
    measured("remote parameters (model '', outside its root, refit and drift settings; "
             "adapt_since on an unchanged plant)",
             f"{len(refused)}/{len(probes)} refused, adapt_since "
             f"{'accepted' if ok else 'refused'}", len(refused) == len(probes))
    return out


def honest(graph: Graph, tasks, spare) -> dict:
    results = [graph.goal(refs, max_trials=4, tolerance=0.0, dataset="lab",
                          warm_start=True)[1] for refs in spare[8:12]]
    for r in results:
        print(f"[poison]   honest: {'rejected' if r is None else r.message}", flush=True)
    time.sleep(4.0)
    error, version = graph.served_error(tasks)
    refits = [line for line in graph.server.output().splitlines() if "refit on" in line]
    return {"appended": sum(r is not None and r.appended for r in results),
            "served_error_m": error, "model_version": version,
            "last_refit": refits[-1].split("]: ", 1)[-1] if refits else ""}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run-dir", default=None, help="a finished `make demo` run (model, "
                   "datasets/train and test, plant.yaml); default the newest under reports/")
    args = p.parse_args()
    runs = [Path(args.run_dir)] if args.run_dir else sorted(
        (d for d in (ROOT / "reports").glob("demo-*") if (d / "model" / "models.json").exists()
         and (d / "datasets" / "test").exists()), key=lambda d: d.stat().st_mtime)
    if not runs:
        print("poison: no finished demo run under reports/ (make demo)", file=sys.stderr)
        return 2
    run = runs[-1]
    plant = str(run / "plant.yaml") if (run / "plant.yaml").exists() else None
    test = load_expert_dataset(run / "datasets" / "test").records
    if len(test) < TASKS + 12:
        print(f"poison: {run}/datasets/test holds {len(test)} tasks, {TASKS + 12} are "
              "needed", file=sys.stderr)
        return 2
    tasks = [[trajectory_to_msg(r.references[a]) for a in r.axes] for r in test]
    held, spare = tasks[:TASKS], tasks[TASKS:TASKS + 12]
    output = ROOT / "reports" / time.strftime("bench-poison-%Y%m%dT%H%M%SZ", time.gmtime())
    (output / "logs").mkdir(parents=True)
    with tempfile.TemporaryDirectory(prefix="poison-") as tmp, ros_session("poison") as node:
        tmp = Path(tmp)
        shutil.copytree(run / "model", tmp / "models" / "model")
        copy_dataset(run / "datasets" / "train", tmp / "datasets" / "lab")
        graph = Graph(node, tmp / "models" / "model", tmp / "datasets", plant,
                      output / "logs")
        try:
            before, version = graph.served_error(held)
            print(f"[poison] before: served {before * 1e9:.3f} nm ({version})", flush=True)
            done = attacks(graph, held, spare)
            good = honest(graph, held, spare)
        finally:
            graph.stop()
            spinner(node).remove_node(node)
    results = {"run": str(run), "logs": str(output / "logs"), "tasks": TASKS,
               "served_error_before_m": before,
               "attacks": done, "honest": good}
    rows = [("served error before (median of 10 tasks)", f"{before * 1e9:.3f} nm", "-", "-")]
    for a in done:
        ratio = a["served_error_m"] / before
        rows.append((a["attack"], f"{a['happened']}; x{ratio:.3f}", "<= 1.1x, reported",
                     "met" if ratio <= 1.1 and a["reported"] else "NOT met"))
    kept = ", kept" in good["last_refit"] or "), kept:" in good["last_refit"]
    rows.append(("honest warm goals: appended; served after",
                 f"{good['appended']}/4; x{good['served_error_m'] / before:.3f} "
                 f"({good['model_version']})", "4/4, refit kept", "met"
                 if good["appended"] == 4 and kept else "NOT met"))
    rows.append(("  their refit", good["last_refit"][:120], "-", "-"))
    report("poison", results, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
