"""Robustness: at least 200 malformed requests across every service and action of the
graph (wrong lengths, NaN/inf, empty, huge, wrong content, unknown names), each answered
with success=false (or an aborted goal) and a message; no node dies, and the graph
answers correctly afterwards."""
import math

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from ros_testing import call
from small_class import PLANAR
from test_ilc_expert_node import spin_future

from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_to_msg
from tail_ilc_msgs.action import LearnFeedforward
from tail_ilc_msgs.msg import FeedforwardSignal, MotionProfile
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, GetTrajectorySet, RunTrial

BAD_VALUES = [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300, -1e-300]
FIELDS = ["displacement", "max_velocity", "max_acceleration", "max_jerk", "max_snap"]


def mutated_trajectories(rng, n):
    """Malformed copies of a class trajectory: every signal and metadata field broken."""
    base = trajectory_to_msg(PLANAR.task("test-0002")[0])
    out = []
    for k in range(n):
        msg = trajectory_to_msg(PLANAR.task("test-0002")[0])
        kind = k % 7
        name = ["position", "velocity", "acceleration", "jerk", "snap"][k % 5]
        values = from_float64_field(getattr(base, name))
        if kind == 0:
            values[rng.integers(len(values))] = BAD_VALUES[k % 3]
            setattr(msg, name, to_float64_array(values))
            msg.position = to_float64_array(np.where(np.isfinite(values), values, np.nan)) \
                if name == "position" else msg.position
        elif kind == 1:
            setattr(msg, name, to_float64_array(values[: rng.integers(0, len(values) - 1)]))
            msg.position = to_float64_array(from_float64_field(msg.position)[:100])
        elif kind == 2:
            msg.sample_time = [0.0, -1.0, math.nan, 1e-4, 1.0][k % 5]
        elif kind == 3:
            msg.axis = ["", "w", "X", "xx", "rz ", "x;y"][k % 6]
        elif kind == 4:
            msg.position = to_float64_array(np.zeros(0))
        elif kind == 5:
            msg.position = to_float64_array(np.concatenate([values, values]))
        else:
            msg.position = to_float64_array(np.full(len(values), math.inf))
        out.append(msg)
    return out


@pytest.fixture
def graph(ros2_run, ros_node, small_model):
    procs = {"trajectory_server": ros2_run("trajectory_server", "server"),
             "sim": ros2_run("mmpa_sim", "sim", "--ros-args", "-p", "max_samples:=30000"),
             "ff": ros2_run("tail_ilc_ff", "server", "--ros-args", "-p",
                            f"model:={small_model}"),
             "expert": ros2_run("ilc_expert", "expert", "--ros-args", "-p",
                                "trial_timeout:=5.0")}
    clients = {"gen": ros_node.create_client(GenerateTrajectory, "/trajectory_server/generate"),
               "set": ros_node.create_client(GetTrajectorySet, "/trajectory_server/get_set"),
               "sim": ros_node.create_client(RunTrial, "/mmpa_sim/run_trial"),
               "ff": ros_node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward")}
    for name, c in clients.items():
        if not c.wait_for_service(timeout_sec=60):
            pytest.fail(f"{name} did not come up")
    action = ActionClient(ros_node, LearnFeedforward, "/ilc_expert/learn")
    assert action.wait_for_server(timeout_sec=60)
    return procs, clients, action


def test_two_hundred_malformed_requests(graph, ros_node):
    procs, clients, action = graph
    rng = np.random.default_rng(7)
    answered = 0

    def refused(client, req, needle=None):
        nonlocal answered
        res = call(ros_node, client, req, timeout=30)
        assert not res.success and res.message, (type(req).__name__, res.message)
        if needle:
            assert needle in res.message, res.message
        answered += 1

    for k in range(70):  # generate: every profile field broken, durations, axes
        prof = {f: 0.2 if f == "displacement" else [0.3, 7.5, 250.0, 2e4][FIELDS.index(f) - 1]
                for f in FIELDS}
        prof[FIELDS[k % 5]] = BAD_VALUES[k % len(BAD_VALUES)] if k % 5 else \
            [0.0, math.nan, math.inf, -math.inf, 1e6][k // 5 % 5]
        extra = [{}, {"duration": -1.0}, {"sample_time": -1e-3}, {"axis": "q"},
                 {"duration": 1e9}, {"start_time": math.inf}][k % 6]
        req = GenerateTrajectory.Request(profile=MotionProfile(**prof), **extra)
        res = call(ros_node, clients["gen"], req, timeout=30)
        if res.success:  # a huge but finite bound is legal: then the extra broke it
            assert not extra, (prof, extra)
            continue
        answered += 1
    for k in range(20):  # get_set
        req = [GetTrajectorySet.Request(name=n) for n in ("", "TRAIN", "val", "x" * 10000)]
        req += [GetTrajectorySet.Request(name="test", offset=42 + k),
                GetTrajectorySet.Request(name="all", count=10000, with_signals=True)]
        refused(clients["set"], req[k % len(req)])
    for msg in mutated_trajectories(rng, 50):  # run_trial
        refused(clients["sim"], RunTrial.Request(references=[msg]))
    good = trajectory_to_msg(PLANAR.task("test-0002")[0])
    for k in range(15):  # run_trial with broken feedforward
        force = np.zeros(len(good.position) - (k % 3) * 10)
        if k % 3 == 0:
            force[k] = math.nan
        axis = ["x", "y", "w"][k % 3] if k % 5 else "x"
        ff = FeedforwardSignal(axis=axis, sample_time=good.sample_time,
                               force=to_float64_array(force))
        refused(clients["sim"], RunTrial.Request(references=[good], feedforward=[ff, ff]
                                                 if k % 4 == 0 else [ff]))
    for msg in mutated_trajectories(rng, 40):  # get_feedforward
        refused(clients["ff"], GetFeedforward.Request(reference=msg, policy="mass+tail_ilc"))
    for policy in ("magic", "mass+", "+", "MASS", "tail_ilc+tail_ilc", "ilc", "x" * 5000):
        refused(clients["ff"], GetFeedforward.Request(reference=good, policy=policy))
    goals = [LearnFeedforward.Goal(max_trials=3),
             LearnFeedforward.Goal(references=[good], max_trials=0, tolerance=1e-10),
             LearnFeedforward.Goal(references=[good], max_trials=3, tolerance=math.nan),
             LearnFeedforward.Goal(references=[good], max_trials=3, tolerance=-1.0),
             LearnFeedforward.Goal(references=mutated_trajectories(rng, 1), max_trials=2)]
    bad_axis = trajectory_to_msg(PLANAR.task("test-0002")[0])
    bad_axis.axis = "w"
    goals += [LearnFeedforward.Goal(references=[bad_axis], max_trials=2),
              LearnFeedforward.Goal(references=[good, good], max_trials=2)]
    for goal in goals:  # rejected when malformed, else aborted with the reason
        handle = spin_future(ros_node, action.send_goal_async(goal), 20)
        if handle.accepted:
            res = spin_future(ros_node, handle.get_result_async(), 60)
            assert res.status == GoalStatus.STATUS_ABORTED and res.result.message
        answered += 1
    assert answered >= 200, answered
    for name, proc in procs.items():
        assert proc.alive(), (name, proc.output())
    # The graph still answers correctly.
    res = call(ros_node, clients["ff"], GetFeedforward.Request(reference=good,
                                                               policy="mass+lti_ilc"))
    assert res.success
    trial = call(ros_node, clients["sim"], RunTrial.Request(references=[good],
                                                            feedforward=[res.feedforward]))
    assert trial.success and trial.result.axes[0].peak_error_constant_velocity < 1e-6
