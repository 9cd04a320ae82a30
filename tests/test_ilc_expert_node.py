"""ilc_expert over DDS: the learn action on two sims, feedback, cancel, bad goals, a sim
that dies mid-goal; build_dataset with a sim killed mid-build, then a resumed rerun, whose
dataset equals an uninterrupted one-sim build."""
import json
import math
import subprocess
import time

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from conftest import ROOT
from rclpy.action import ActionClient
from ros_testing import spin_until

from expert_dataset.loader import load_expert_dataset
from tail_ilc_common.conversions import to_float64_array, trajectory_to_msg
from tail_ilc_common.service_call import ServiceTimeout
from tail_ilc_common.service_call import spin_future as wait_future
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs.action import LearnFeedforward
from trajectory_server.generate import generate_trajectory
from trajectory_server.trajectory_class import TrajectoryClass

CLASS = TrajectoryClass.from_yaml(ROOT / "src/trajectory_server/config/trajectory_class.yaml")


def spin_future(node, future, timeout):
    """The future's result; the test fails when it does not come in ``timeout`` [s]."""
    try:
        return wait_future(node, future, timeout)
    except ServiceTimeout as exc:
        raise AssertionError(str(exc)) from exc


def send(node, client, goal, feedback=None, timeout=60.0):
    handle = spin_future(node, client.send_goal_async(goal, feedback_callback=feedback), 20)
    assert handle.accepted
    return handle


def goal_for(traj_id, max_trials=12, tolerance=1e-10):
    return LearnFeedforward.Goal(references=[trajectory_to_msg(CLASS.trajectory(traj_id))],
                                 max_trials=max_trials, tolerance=tolerance)


@pytest.fixture
def graph(ros2_run, ros_node):
    sims = [ros2_run("mmpa_sim", "sim"),
            ros2_run("mmpa_sim", "sim", "--ros-args", "-r", "__node:=mmpa_sim_2")]
    expert = ros2_run("ilc_expert", "expert", "--ros-args", "-p", "trial_timeout:=3.0",
                      "-p", "sim_nodes:=mmpa_sim,mmpa_sim_2")
    client = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn")
    if not client.wait_for_server(timeout_sec=60):
        pytest.fail("expert did not come up:\n" + expert.output())
    from ros_testing import spin_until
    assert spin_until(ros_node, lambda: sum(
        "tail_ilc_msgs/srv/RunTrial" in t for _, t in ros_node.get_service_names_and_types())
        >= 2, 60), "sims did not come up"
    # The expert's clients see both sims: discovery is not symmetric, and under load a
    # client can see its server a while after the server sees the client.
    assert spin_until(ros_node, lambda: all(
        f"sim /{s}/run_trial: ready" in expert.output() for s in ("mmpa_sim", "mmpa_sim_2")),
        30), "the expert does not see both sims:\n" + expert.output()
    return sims, expert, client


def test_two_goals_learn_in_parallel_on_two_sims_with_feedback(graph, ros_node):
    sims, expert, client = graph
    feedback = {0: [], 1: []}
    # Both goals go out before either is accepted, so they overlap in the expert and
    # need a sim each (sent one after the other, a loaded machine can let the first
    # goal finish before the second arrives, and both then use the same sim).
    pending = [client.send_goal_async(goal_for(tid), feedback_callback=lambda m, i=i:
                                      feedback[i].append(m))
               for i, tid in enumerate(["train-0003", "test-0005"])]
    handles = [spin_future(ros_node, f, 20) for f in pending]
    assert all(h.accepted for h in handles)
    results = [spin_future(ros_node, h.get_result_async(), 120) for h in handles]
    sims_used = set()
    for i, res in enumerate(results):
        assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.message
        r = res.result
        assert r.converged and 2 <= r.trials <= 12
        # Feedback and result travel on different channels: the last feedback message
        # may arrive after the result.
        from ros_testing import spin_until
        assert spin_until(ros_node, lambda i=i, n=r.trials: len(feedback[i]) >= n, 10)
        assert len(feedback[i]) == r.trials
        peaks = [f.feedback.peak_error_constant_velocity[0] for f in feedback[i]]
        assert peaks[1] < peaks[0] / 10
        assert r.final.axes[0].peak_error_constant_velocity == pytest.approx(min(peaks))
        assert r.final.axes[0].peak_error_constant_velocity < 5e-9
        assert len(r.feedforward) == 1 and len(r.feedforward[0].force) == 20833
        assert r.feedforward[0].policy == "mass+ilc"
        sims_used.add(r.message.split("(sim ")[1])
    assert len(sims_used) == 2, (sims_used, expert.output())


def test_cancel_bad_goals_and_a_sim_that_dies(graph, ros_node):
    sims, expert, client = graph
    seen = []
    handle = send(ros_node, client, goal_for("train-0010", max_trials=200, tolerance=0.0),
                  lambda m: seen.append(m))
    assert spin_until(ros_node, lambda: len(seen) >= 2, 30)
    spin_future(ros_node, handle.cancel_goal_async(), 20)
    res = spin_future(ros_node, handle.get_result_async(), 60)
    assert res.status == GoalStatus.STATUS_CANCELED
    assert 2 <= res.result.trials < 200

    # malformed goals are rejected when sent, the reason in the expert's log
    too_long = LearnFeedforward.Goal(max_trials=2, references=[trajectory_to_msg(
        generate_trajectory(MotionProfile(0.1, 0.3, 7.5, 250.0, 2e4), duration=24.01))])
    for goal, needle in [(LearnFeedforward.Goal(max_trials=3), "references: at least one"),
                         (too_long, "references[0].position: 200083 samples, more than "
                                    "max_samples = 200000"),
                         (goal_for("train-0011", max_trials=0), "max_trials"),
                         (goal_for("train-0011", tolerance=math.nan), "tolerance")]:
        handle = spin_future(ros_node, client.send_goal_async(goal), 20)
        assert not handle.accepted
        assert spin_until(ros_node, lambda needle=needle: f"goal rejected: {needle}"
                          in expert.output(), 10), expert.output()[-2000:]
    # one of another sample time, or whose derivatives are not its position's
    bad_ts = goal_for("train-0011")
    bad_ts.references[0].sample_time = 1e-4
    forged = goal_for("train-0011")
    forged.references[0].jerk = to_float64_array(3 * np.asarray(forged.references[0].jerk))
    for goal, needle in [(bad_ts, "references[0].sample_time: 0.0001 s, the plant samples"),
                         (forged, "references[0].jerk: its integral leaves acceleration")]:
        assert not spin_future(ros_node, client.send_goal_async(goal), 20).accepted
        assert spin_until(ros_node, lambda needle=needle: needle in expert.output(), 10), \
            expert.output()[-2000:]

    # Both sims die while a goal runs: the goal aborts with a message, the expert lives.
    seen.clear()
    handle = send(ros_node, client, goal_for("train-0012", max_trials=500, tolerance=0.0),
                  lambda m: seen.append(m))
    assert spin_until(ros_node, lambda: len(seen) >= 1, 30)
    for sim in sims:
        sim.kill_node()
    res = spin_future(ros_node, handle.get_result_async(), 60)
    assert res.status == GoalStatus.STATUS_ABORTED
    assert "did not answer" in res.result.message or "not available" in res.result.message
    assert expert.alive()
    from diagnostic_msgs.msg import DiagnosticArray
    health = []
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", health.append, 10)
    assert spin_until(ros_node, lambda: any(s.name == "/ilc_expert" for a in health
                                            for s in a.status), 5)
    values = {kv.key: kv.value for a in health for s in a.status if s.name == "/ilc_expert"
              for kv in s.values}
    assert float(values["certificate_x"]) < 1 and int(values["aborted"]) >= 1


def build(*args, timeout=240):
    return subprocess.run(["ros2", "run", "ilc_expert", "build_dataset", "--no-progress",
                           *args], capture_output=True, text=True, timeout=timeout)


def log_ids(path):
    return [json.loads(line)["id"] for line in (path / "log.jsonl").read_text().splitlines()]


def test_build_dataset_survives_a_killed_sim_and_resumes(ros2_run, ros_node, tmp_path):
    ros2_run("trajectory_server", "server")
    sims = [ros2_run("mmpa_sim", "sim"),
            ros2_run("mmpa_sim", "sim", "--ros-args", "-r", "__node:=mmpa_sim_2")]
    served = {"/trajectory_server/get_set", "/mmpa_sim/run_trial", "/mmpa_sim_2/run_trial"}
    assert spin_until(ros_node, lambda: served <= {  # the nodes are up: --sim-wait is short
        name for name, _ in ros_node.get_service_names_and_types()}, 60)
    out = tmp_path / "ds"
    proc = subprocess.Popen(["ros2", "run", "ilc_expert", "build_dataset", "--no-progress",
                             "--set", "train", "--count", "14", "--output", str(out),
                             "--sims", "mmpa_sim,mmpa_sim_2", "--sim-wait", "5",
                             "--ros-args", "-p", "trial_timeout:=6.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (out / "log.jsonl").exists() and len(log_ids(out)) >= 2:
            break
        time.sleep(0.05)
    sims[1].kill_node()  # one sim crashes mid-build: its trajectory is requeued
    output, _ = proc.communicate(timeout=240)
    assert proc.returncode == 0, output
    ids = log_ids(out)
    assert sorted(ids) == [f"train-{i:04d}" for i in range(14)], output
    # The only sim dies: the build stops after --sim-wait and says to rerun.
    proc = subprocess.Popen(["ros2", "run", "ilc_expert", "build_dataset", "--no-progress",
                             "--set", "train", "--count", "30", "--output", str(out),
                             "--sims", "mmpa_sim", "--sim-wait", "3",
                             "--ros-args", "-p", "trial_timeout:=6.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    while len(log_ids(out)) < 16 and time.monotonic() < deadline + 120:
        time.sleep(0.05)
    sims[0].kill_node()
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode != 0 and "rerun to resume" in output, output
    ros2_run("mmpa_sim", "sim")
    res = build("--set", "train", "--count", "30", "--output", str(out), "--sims", "mmpa_sim",
                "--sim-wait", "30")
    assert res.returncode == 0, res.stdout + res.stderr
    done_before = int(res.stdout.split(" already done")[0].rsplit(" ", 1)[1])
    assert done_before >= 16 and f"{30 - done_before} to learn" in res.stdout
    ids = log_ids(out)
    assert sorted(ids) == [f"train-{i:04d}" for i in range(30)]  # each learned once
    data = load_expert_dataset(out)
    assert data.ids == [f"train-{i:04d}" for i in range(30)]
    assert data.stack("learned", "y").shape == (30, 20833)
    peaks = np.array([r.final_peak_error for r in data.records])
    assert np.all(peaks < 5e-9) and all(c < 1 for r in data.records
                                         for c in r.certificates.values())
    # The noise of trial k of a trajectory is seeded by (noise_seed, id, k): learned again
    # from scratch on one sim, without interruptions, the first trajectories (among them
    # the one requeued after the kill) come out identical, sample for sample.
    again = tmp_path / "again"
    res = build("--set", "train", "--count", "8", "--output", str(again), "--sims", "mmpa_sim")
    assert res.returncode == 0, res.stdout + res.stderr
    fresh = load_expert_dataset(again)
    assert fresh.ids == data.ids[:8]
    for name in ("learned", "applied", "error"):
        for axis in ("x", "y"):
            np.testing.assert_array_equal(fresh.stack(name, axis), data.stack(name, axis)[:8],
                                          err_msg=f"{name} {axis}")
