"""``ros2 run trajectory_server server`` in a subprocess, called over DDS: the services,
the setpoints topic, every bad input (the node keeps serving), a clean SIGINT stop."""
import math

import numpy as np
import pytest
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from ros_testing import call, spin_until

from tail_ilc_common.conversions import from_float64_field
from tail_ilc_msgs.msg import MotionProfile, Trajectory
from tail_ilc_msgs.srv import GenerateSequence, GenerateTrajectory, GetTrajectorySet

GOOD = {"displacement": 0.2, "max_velocity": 0.3, "max_acceleration": 7.5, "max_jerk": 250.0,
        "max_snap": 2e4}


@pytest.fixture
def server(ros2_run, ros_node):
    proc = ros2_run("trajectory_server", "server")
    gen = ros_node.create_client(GenerateTrajectory, "/trajectory_server/generate")
    get_set = ros_node.create_client(GetTrajectorySet, "/trajectory_server/get_set")
    if not gen.wait_for_service(timeout_sec=20.0):
        pytest.fail("trajectory_server did not come up:\n" + proc.output())
    return proc, gen, get_set


def generate(node, client, **overrides):
    profile = {**GOOD, **overrides.pop("profile", {})}
    req = GenerateTrajectory.Request(profile=MotionProfile(**profile), **overrides)
    return call(node, client, req)


def test_services_topic_and_clean_stop(server, ros_node):
    proc, gen, get_set = server
    seen = []
    ros_node.create_subscription(Trajectory, "/trajectory_server/setpoints", seen.append,
                                 QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE))
    spin_until(ros_node, lambda: ros_node.count_publishers("/trajectory_server/setpoints") > 0)
    res = generate(ros_node, gen, start_time=0.1, duration=2.5)
    assert res.success, res.message
    traj = res.trajectory
    pos = from_float64_field(traj.position)
    assert len(pos) == 20833 and traj.sample_time == pytest.approx(120e-6)
    # duration 0: the shortest trajectory holding the start, the move and 0.2 s at rest
    short = generate(ros_node, gen, start_time=0.1, start_position=-0.22,
                     profile={"displacement": 0.45})
    assert short.success, short.message
    n = len(short.trajectory.position)
    assert n == round(0.1 / 120e-6) + round(short.trajectory.move_time / 120e-6) + \
        round(0.2 / 120e-6) + 1
    assert from_float64_field(short.trajectory.position)[[0, -1]] == pytest.approx([-0.22, 0.23])
    assert pos[-1] == 0.2 and traj.constant_velocity_end - traj.constant_velocity_start >= 0.2
    assert list(traj.constant_velocity_windows) == [traj.constant_velocity_start,
                                                    traj.constant_velocity_end]
    assert spin_until(ros_node, lambda: len(seen) >= 1)
    assert seen[0].id == traj.id
    # a sequence: back and forth with dwells, one window per scan
    seq_client = ros_node.create_client(GenerateSequence, "/trajectory_server/generate_sequence")
    back = {**GOOD, "displacement": -0.2}
    res = call(ros_node, seq_client, GenerateSequence.Request(
        moves=[MotionProfile(**GOOD), MotionProfile(**back), MotionProfile(**GOOD)],
        dwell_times=[0.05, 0.05, 0.0], start_position=-0.1, axis="y", start_time=0.1))
    assert res.success, res.message
    assert len(res.trajectory.constant_velocity_windows) == 6 and res.trajectory.axis == "y"
    assert from_float64_field(res.trajectory.position)[-1] == pytest.approx(0.1)
    # the planar class: every task's trajectories of x and y, under its id
    res = call(ros_node, get_set, GetTrajectorySet.Request(name="train", offset=10, count=5))
    assert res.success and res.total == 618
    assert list(res.ids) == [f"train-{i:04d}" for i in range(10, 15)]
    assert len(res.profiles) == 5 and len(res.trajectories) == 0
    res = call(ros_node, get_set, GetTrajectorySet.Request(name="test", offset=40))
    assert res.success and list(res.ids) == ["test-0040", "test-0041"]
    res = call(ros_node, get_set, GetTrajectorySet.Request(name="all", offset=0, count=3,
                                                           with_signals=True))
    assert res.success and res.total == 660
    assert [(t.id, t.axis) for t in res.trajectories][4:] == [("train-0002", "x"),
                                                              ("train-0002", "y")]
    assert len(res.trajectories[5].velocity) == 20833
    for name, total in (("single", 40), ("planar", 40), ("sequence", 30), ("durations", 20)):
        res = call(ros_node, get_set, GetTrajectorySet.Request(name=name, count=2,
                                                               with_signals=True))
        assert res.success and res.total == total and res.ids[0] == f"{name}-0000"
    assert {len(t.position) for t in res.trajectories} == {round(1.5 / 120e-6),
                                                           round(4.0 / 120e-6)}
    assert proc.stop() == 0, proc.output()


def test_the_papers_class_is_a_parameter_away(ros2_run, ros_node):
    """class_config:=trajectory_class.yaml serves the paper's 618 + 42, on any axis."""
    from trajectory_server.trajectory_class import class_file

    proc = ros2_run("trajectory_server", "server", "--ros-args", "-p",
                    f"class_config:={class_file('trajectory_class.yaml')}")
    get_set = ros_node.create_client(GetTrajectorySet, "/trajectory_server/get_set")
    assert get_set.wait_for_service(timeout_sec=20.0), proc.output()
    res = call(ros_node, get_set, GetTrajectorySet.Request(name="all", count=3,
                                                           with_signals=True))
    assert res.success and res.total == 660 and res.trajectories[2].id == "train-0002"
    res = call(ros_node, get_set, GetTrajectorySet.Request(name="test", count=2, axis="y",
                                                           with_signals=True))
    assert res.success and [t.axis for t in res.trajectories] == ["y", "y"]
    for name, total in (("random", 40), ("durations", 20)):  # the evaluation sets
        res = call(ros_node, get_set, GetTrajectorySet.Request(name=name))
        assert res.success and res.total == total
    assert proc.stop() == 0, proc.output()


BAD_GENERATE = [
    ({"profile": {"max_velocity": math.nan}}, "profile.max_velocity"),
    ({"profile": {"max_acceleration": -1.0}}, "profile.max_acceleration"),
    ({"profile": {"max_jerk": math.inf}}, "profile.max_jerk"),
    ({"profile": {"max_snap": 0.0}}, "profile.max_snap"),
    ({"profile": {"displacement": 0.0}}, "profile.displacement"),
    ({"profile": {"displacement": 3.0}, "duration": 2.5}, "does not fit"),
    ({"sample_time": 5e-324}, "sample_time must be within"),
    ({"duration": 1.7e308}, "duration must be within"),
    ({"start_time": 1.7e308}, "start_time must be within"),
    ({"profile": {"max_snap": 5e-324}}, "profile"),
    ({"profile": {"displacement": 5e-324}}, "profile"),
    ({"sample_time": -1e-4}, "sample_time"),
    ({"duration": -1.0}, "duration"),
    ({"duration": 1e4}, "max_samples = 10000000"),
    ({"start_time": math.nan}, "start_time"),
    ({"axis": "q"}, "axis"),
    ({"start_position": 0.2}, "outside the stroke [-0.25, 0.25] m"),
    ({"start_position": math.inf}, "start_position must be finite"),
]

BAD_SET = [
    ({"name": "validation"}, "unknown set name"),
    ({"name": ""}, "unknown set name"),
    ({"name": "test", "offset": 42}, "offset 42 is past the end"),
    ({"name": "train", "count": 100, "with_signals": True}, "max_signals_per_request 64"),
    ({"name": "train", "axis": "w", "with_signals": True}, "axis: 'w'"),
]


def test_every_bad_input_is_refused_and_the_node_keeps_serving(server, ros_node):
    proc, gen, get_set = server
    for overrides, needle in BAD_GENERATE:
        res = generate(ros_node, gen, **overrides)
        assert not res.success and needle in res.message, (overrides, res.message)
    for fields, needle in BAD_SET:
        res = call(ros_node, get_set, GetTrajectorySet.Request(**fields))
        assert not res.success and needle in res.message, (fields, res.message)
    res = generate(ros_node, gen, profile={"displacement": -0.1})
    assert res.success and from_float64_field(res.trajectory.position)[-1] == -0.1
    assert np.min(from_float64_field(res.trajectory.velocity)) < 0
    assert proc.alive()
    assert proc.stop() == 0, proc.output()


def test_out_of_range_parameter_is_a_clear_startup_error(ros2_run):
    proc = ros2_run("trajectory_server", "server", "--ros-args", "-p", "max_samples:=1")
    code = proc.proc.wait(30)
    assert code != 0
    assert "cannot start" in proc.output() and "max_samples" in proc.output()
