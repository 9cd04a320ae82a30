"""Learning in service over DDS: a goal warm-started from the server's answer that joins
the server's dataset, the model refit and swapped while clients keep asking (no request
fails, each answer names its model version), and the drift warning: none over 100
served trials on the plant the model knows, a WARN within a few on a changed plant."""
from __future__ import annotations

import re
import shutil
import subprocess
import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from ros_testing import call, spin_until
from small_class import PARAMS, PLANAR, learn
from test_in_service_core import CHANGE

from expert_dataset.dataset import ExpertDatasetWriter
from expert_dataset.loader import load_expert_dataset
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import write_parameters
from tail_ilc_bringup.lab_day import changed_plant
from tail_ilc_common.conversions import trajectory_to_msg
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.msg import FeedforwardSignal
from tail_ilc_msgs.srv import GenerateSequence, GetFeedforward, RunTrial

UNSEEN = [PLANAR.members("test")[i].id for i in range(30, 42)]


def msgs(task_id: str) -> list:
    return [trajectory_to_msg(t) for t in PLANAR.task(task_id)]


def spin_future(node, future, timeout):
    assert spin_until(node, future.done, timeout), "no answer in time"
    return future.result()


@pytest.fixture
def lab(ros2_run, ros_node, small_model, small_datasets, tmp_path, request):
    """A sim (on the plant ``request.param`` names, default the model's), the server
    refitting from a copy of the training dataset, the expert appending to it."""
    datasets, model = tmp_path / "datasets", tmp_path / "model"
    shutil.copytree(small_datasets[0], datasets / "lab")
    shutil.copytree(small_model, model)
    sim_args = []
    if getattr(request, "param", None) == "changed":
        plant = write_parameters(changed_plant(PARAMS, CHANGE), tmp_path / "changed.yaml")
        sim_args = ["--ros-args", "--params-file", str(plant)]
    sim = ros2_run("mmpa_sim", "sim", *sim_args)
    server = ros2_run("tail_ilc_ff", "server", "--ros-args", "-p", f"model:={model}",
                      "-p", f"dataset:={datasets / 'lab'}", "-p", "refit_period:=0.5",
                      "-p", "record:=false", "-p", "drift_trials:=3")
    expert = ros2_run("ilc_expert", "expert", "--ros-args", "-p", f"datasets_dir:={datasets}",
                      "-p", "sim_nodes:=mmpa_sim")
    ff = ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
    trial = ros_node.create_client(RunTrial, "/mmpa_sim/run_trial")
    for client, proc in ((ff, server), (trial, sim)):
        if not client.wait_for_service(timeout_sec=90):
            pytest.fail(f"{proc.cmd} did not come up:\n{proc.output()}")
    assert spin_until(ros_node, lambda: "refit baseline: 48 tasks" in server.output(), 60), \
        server.output()
    return {"sim": sim, "server": server, "expert": expert, "ff": ff, "trial": trial,
            "datasets": datasets, "model": model}


def served_trial(node, lab, task_id: str, trial: int = 0):
    """The server's default answer for a task, run on the sim as a user would."""
    refs = msgs(task_id)
    answer = call(node, lab["ff"], GetFeedforward.Request(references=refs), 30)
    assert answer.success, answer.message
    res = call(node, lab["trial"], RunTrial.Request(
        references=refs, feedforward=answer.feedforwards, trial=trial,
        policy=answer.feedforward.policy), 30)
    assert res.success, res.message
    return answer, max(a.peak_error_constant_velocity for a in res.result.axes)


def server_status(node, timeout=10.0) -> DiagnosticStatus | None:
    seen = []
    sub = node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.extend(
        s for s in m.status if s.name == "/tail_ilc_ff"), 10)
    spin_until(node, lambda: seen, timeout)
    node.destroy_subscription(sub)
    return seen[-1] if seen else None


def test_a_warm_goal_starts_at_the_served_answer_and_joins_the_dataset(lab, ros_node):
    client = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn")
    assert client.wait_for_server(timeout_sec=60), lab["expert"].output()
    task = UNSEEN[0]
    first = {}

    def goal(**kw):
        feedback = []
        handle = spin_future(ros_node, client.send_goal_async(
            LearnFeedforward.Goal(references=msgs(task), max_trials=4, tolerance=0.0, **kw),
            feedback_callback=lambda m: feedback.append(m.feedback)), 30)
        assert handle.accepted
        result = spin_future(ros_node, handle.get_result_async(), 120).result
        first[kw.get("warm_start", False)] = max(feedback[0].peak_error_constant_velocity)
        return result

    def expert_calls_the_server() -> bool:  # its warm-start client, while one waits
        names = ros_node.get_client_names_and_types_by_node("ilc_expert", "/")
        return any(name == "/tail_ilc_ff/get_feedforward" for name, _ in names)

    cold = goal()
    assert not expert_calls_the_server()
    warm = goal(warm_start=True, dataset="lab")
    # ... and none after: every answer of the server would reach it (ros2/rclcpp#2397)
    assert spin_until(ros_node, lambda: not expert_calls_the_server(), 10)
    default = call(ros_node, lab["ff"], GetFeedforward.Request(references=msgs(task))).feedforward
    assert warm.initial_policy == default.policy and cold.initial_policy == "mass"
    assert first[True] < first[False] / 10, first   # the served answer: a 48-task model
    assert warm.appended and not cold.appended, warm.message
    record = load_expert_dataset(lab["datasets"] / "lab").subset([task]).records[0]
    assert record.provenance["source"] == "learn"
    assert record.provenance["initial_policy"] == default.policy
    assert record.provenance["plant_id"] == PARAMS.fingerprint
    again = goal(warm_start=True, dataset="lab")
    assert not again.appended and "already holds task" in again.message
    bad = LearnFeedforward.Goal(references=msgs(task), max_trials=2, initial_feedforward=[
        FeedforwardSignal(axis="x", force=[0.0] * 10)])
    assert not spin_future(ros_node, client.send_goal_async(bad), 30).accepted
    assert "initial_feedforward[0].force: 10 samples" in lab["expert"].output()


def test_the_model_is_swapped_under_load_and_no_request_fails(lab, ros_node):
    clients = [ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")
               for _ in range(4)]
    for c in clients:
        assert c.wait_for_service(timeout_sec=30)
    refs = msgs(UNSEEN[1])

    def append_tasks():      # the expert's work, done here: three tasks join the dataset
        sim = ClosedLoopSimulator(PARAMS)
        writer = ExpertDatasetWriter(lab["datasets"] / "lab", {}, compare=())
        for i, task_id in enumerate(UNSEEN[2:5]):
            record = learn(sim, PLANAR.task(task_id), 40 + i)
            record.provenance = {"source": "test", "time": time.time()}
            writer.append(record)
    writer = threading.Thread(target=append_tasks)
    writer.start()
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    # (version, whether the request was sent after a model@1 answer had come back)
    versions, after_swap, failed = [], [], []
    pending = {i: (c.call_async(GetFeedforward.Request(references=refs)), False)
               for i, c in enumerate(clients)}
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and (
                len(set(versions)) < 2 or versions[-40:].count(versions[-1]) < 40):
            executor.spin_once(timeout_sec=0.5)
            for i, (fut, late) in list(pending.items()):
                if fut.done():
                    res = fut.result()
                    if res is None or not res.success:
                        failed.append(res)
                    else:
                        versions.append(res.model_version)
                        after_swap += [res.model_version] if late else []
                    pending[i] = (clients[i].call_async(GetFeedforward.Request(
                        references=refs)), "model@1" in versions)
    finally:
        executor.remove_node(ros_node)
        executor.shutdown()
        writer.join()
    assert not failed
    assert versions[0] == "model@0" and versions[-1] == "model@1", lab["server"].output()
    # atomic: nothing between the two, and a request that starts after the swap (sent once
    # a model@1 answer came back) never gets the old model; answers to requests already
    # computing when it swapped may still arrive after that first model@1 answer
    assert set(versions) == {"model@0", "model@1"}
    assert after_swap and set(after_swap) == {"model@1"}
    assert (lab["model"].parent / "model.refits" / "v1" / "models.json").exists()
    status = server_status(ros_node)
    values = {kv.key: kv.value for kv in status.values}
    assert values["model_version"] == "model@1" and values["last_refit_accepted"] == "True"


def test_no_warning_over_100_served_trials_on_the_plant_the_model_knows(lab, ros_node):
    for k in range(100):
        answer, _ = served_trial(ros_node, lab, UNSEEN[k % len(UNSEEN)], k)
        assert not answer.plant_warning, k
    status = server_status(ros_node)
    values = {kv.key: kv.value for kv in status.values}
    assert int(values["drift_trials_seen"]) == 3 and values["plant_warning"] == "False"


@pytest.mark.parametrize("lab", ["changed"], indirect=True)
def test_a_changed_plant_raises_the_warning_within_a_few_trials(lab, ros_node):
    peaks = []
    for k in range(3):
        answer, peak = served_trial(ros_node, lab, UNSEEN[k], k)
        peaks.append(peak)
    assert spin_until(ros_node, lambda: call(ros_node, lab["ff"], GetFeedforward.Request(
        references=msgs(UNSEEN[3]))).plant_warning, 10), (peaks, lab["server"].output())
    status = server_status(ros_node)
    assert status.level == DiagnosticStatus.WARN and "plant changed?" in status.message
    assert "plant changed?" in lab["server"].output()
    assert np.median(peaks) > 1e-8


def test_a_served_task_the_user_refines_joins_the_dataset(lab, ros2_run, ros_node):
    server = ros2_run("trajectory_server", "server")
    generate = ros_node.create_client(GenerateSequence, "/trajectory_server/generate_sequence")
    assert generate.wait_for_service(timeout_sec=60), server.output()
    res = subprocess.run(["ros2", "run", "tail_ilc_ff", "request", "--axis", "x,y",
                          "--displacement", "0.12,-0.08", "--max-velocity", "0.25,0.3",
                          "--start", "-0.05,0.1", "--refine", "lab", "--timeout", "60"],
                         capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out
    assert "refine: 3 trials from mass+basis_ff" in out and "appended to" in out, out
    data = load_expert_dataset(lab["datasets"] / "lab")
    refined = [r for r in data.records if r.provenance.get("source") == "learn"]
    assert len(refined) == 1 and refined[0].axes == ["x", "y"]
    assert refined[0].provenance["initial_policy"] == "mass+basis_ff"


@pytest.mark.parametrize("lab", ["changed"], indirect=True)
def test_adapt_relearns_a_few_tasks_and_the_served_error_comes_back(lab, ros_node):
    before = [served_trial(ros_node, lab, UNSEEN[k], k)[1] for k in range(3)]
    res = subprocess.run(["ros2", "run", "tail_ilc_ff", "adapt", "--tasks", "5", "--pool",
                          "15", "--timeout", "120"], capture_output=True, text=True,
                         timeout=600)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out + lab["server"].output()[-3000:]
    # the tasks refit the model as they arrive too (a grown dataset): model@1 or later
    version = re.search(r"\[adapt\] (model@[1-9]\d*): refit on .* kept", out)
    assert "[adapt] 5/5" in out and version, out
    data = load_expert_dataset(lab["datasets"] / "lab")
    relearned = [r for r in data.records if ".a" in r.id]
    assert len(relearned) == 5 and all(r.trials == 3 for r in relearned)
    assert all(r.provenance["plant_id"] != PARAMS.fingerprint for r in relearned)
    after = []
    for k in range(3, 6):
        answer, peak = served_trial(ros_node, lab, UNSEEN[k], k)
        assert answer.model_version == version.group(1) and not answer.plant_warning
        after.append(peak)
    assert np.median(after) < np.median(before) / 20, (before, after)


def test_a_participant_on_the_domain_cannot_poison_what_is_served(lab, ros_node):
    """The attacks of a hostile participant, one graph: a goal whose derivatives are not
    its positions, a one-trial goal whose "learned" signal is the client's, forged trial
    metrics from a node that is not the sim, the settings that guard learning set over
    the domain, a second server of the sim's service."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from tail_ilc_common.conversions import from_float64_field, to_float64_array
    from tail_ilc_msgs.msg import TrialMetrics
    client = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn")
    assert client.wait_for_server(timeout_sec=60), lab["expert"].output()
    task = UNSEEN[5]
    forged = msgs(task)
    for ref in forged:
        for name in ("acceleration", "jerk", "snap"):
            setattr(ref, name, to_float64_array(10 * from_float64_field(getattr(ref, name))))
    handle = spin_future(ros_node, client.send_goal_async(LearnFeedforward.Goal(
        references=forged, max_trials=1, dataset="lab")), 30)
    assert not handle.accepted
    assert "references[0].acceleration: its integral leaves velocity" in lab["expert"].output()

    answer = call(ros_node, lab["ff"], GetFeedforward.Request(references=msgs(task)))
    one = spin_future(ros_node, client.send_goal_async(LearnFeedforward.Goal(
        references=msgs(task), max_trials=1, dataset="lab",
        initial_feedforward=answer.feedforwards)), 30)
    assert one.accepted
    result = spin_future(ros_node, one.get_result_async(), 120).result
    assert not result.appended and "1 trial(s) run" in result.message, result.message

    metrics = ros_node.create_publisher(TrialMetrics, "/mmpa_sim/trial_metrics", 10)
    assert spin_until(ros_node, lambda: metrics.get_subscription_count() > 0, 10)
    for k in range(5):   # 1 mm, with the served answers' ids (published on ~/feedforward)
        served = call(ros_node, lab["ff"], GetFeedforward.Request(references=msgs(UNSEEN[k])))
        metrics.publish(TrialMetrics(trajectory_id=UNSEEN[k], policy=served.feedforward.policy,
                                     served_id=served.feedforward.served_id, axes=["x", "y"],
                                     peak_error_constant_velocity=[1e-3, 1e-3]))
    time.sleep(2.0)
    after = call(ros_node, lab["ff"], GetFeedforward.Request(references=msgs(task)))
    assert after.success and not after.plant_warning
    assert "not a trusted one" in lab["server"].output()
    status = server_status(ros_node)
    assert status.level == DiagnosticStatus.WARN and "do not count" in status.message
    ros_node.destroy_publisher(metrics)

    setter = ros_node.create_client(SetParameters, "/tail_ilc_ff/set_parameters")
    for name, value in (("drift_factor", 1e6), ("refit_tolerance", 1.0)):
        res = call(ros_node, setter, SetParameters.Request(parameters=[Parameter(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                            double_value=value))]))
        assert not res.results[0].successful, name
    res = call(ros_node, setter, SetParameters.Request(parameters=[Parameter(
        name="model", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                           string_value=""))]))
    assert not res.results[0].successful and "would unload" in res.results[0].reason

    impostor = ros_node.create_service(RunTrial, "/mmpa_sim/run_trial_priority",
                                       lambda req, res: res)
    assert spin_until(ros_node, lambda: "sim /mmpa_sim/run_trial not used: 2 nodes serve it"
                      in lab["expert"].output(), 15), lab["expert"].output()
    ros_node.destroy_service(impostor)
    assert spin_until(ros_node, lambda: "used again" in lab["expert"].output(), 15)
    final = call(ros_node, lab["ff"], GetFeedforward.Request(references=msgs(task)))
    assert final.model_version == answer.model_version   # nothing refit from any of it
    np.testing.assert_array_equal(final.feedforward.force, answer.feedforward.force)
