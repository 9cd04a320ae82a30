"""tail_ilc_msgs: the field names docs/interfaces.md documents and clients, bags and the
nodes rely on, and a round trip of 20833-sample arrays over real DDS between two nodes."""
import numpy as np
import pytest
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from ros_testing import spin_until

from tail_ilc_common.conversions import from_float64_field, to_float64_array, trajectory_to_msg
from tail_ilc_core.trajectory import MotionProfile
from tail_ilc_msgs import action, msg, srv
from trajectory_server.generate import generate_trajectory

CONTRACT = {
    msg.MotionProfile: "displacement max_velocity max_acceleration max_jerk max_snap",
    msg.Trajectory: "header id axis profile sample_time start_time position velocity "
                    "acceleration jerk snap constant_velocity_start constant_velocity_end",
    msg.FeedforwardSignal: "header trajectory_id axis sample_time force policy",
    msg.AxisResult: "axis error feedforward feedback peak_error_constant_velocity "
                    "rms_error_constant_velocity peak_error",
    msg.TrialResult: "header trajectory_id trial policy axes",
    srv.GenerateTrajectory.Request: "profile axis duration sample_time start_time",
    srv.GenerateTrajectory.Response: "success message trajectory",
    srv.GetTrajectorySet.Request: "name offset count with_signals",
    srv.GetTrajectorySet.Response: "success message total ids profiles trajectories",
    srv.RunTrial.Request: "references feedforward trial policy",
    srv.RunTrial.Response: "success message result",
    srv.GetFeedforward.Request: "reference policy",
    srv.GetFeedforward.Response: "success message feedforward compute_time in_distribution "
                                 "novelty",
    action.LearnFeedforward.Goal: "references max_trials tolerance",
    action.LearnFeedforward.Feedback: "trial peak_error_constant_velocity",
    action.LearnFeedforward.Result: "converged trials feedforward final",
}


@pytest.mark.parametrize("cls", list(CONTRACT), ids=lambda c: c.__name__)
def test_contract_fields_exist(cls):
    fields = cls.get_fields_and_field_types()
    missing = [f for f in CONTRACT[cls].split() if f not in fields]
    assert not missing, f"{cls.__name__} lacks {missing}"


def test_trajectory_and_trial_round_trip_over_dds(ros_context, ros_node):
    import rclpy

    traj = generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 250.0, 2e4), start_time=0.1,
                               duration=2.5, trajectory_id="rt")
    assert traj.n_samples == 20833
    sender = rclpy.create_node("round_trip_sender", context=ros_context)
    qos = QoSProfile(depth=5, reliability=QoSReliabilityPolicy.RELIABLE)
    received = {}
    ros_node.create_subscription(msg.Trajectory, "/round_trip/trajectory",
                                 lambda m: received.setdefault("traj", m), qos)
    ros_node.create_subscription(msg.TrialResult, "/round_trip/trial",
                                 lambda m: received.setdefault("trial", m), qos)
    pub_t = sender.create_publisher(msg.Trajectory, "/round_trip/trajectory", qos)
    pub_r = sender.create_publisher(msg.TrialResult, "/round_trip/trial", qos)
    rng = np.random.default_rng(0)
    error = rng.normal(scale=1e-9, size=traj.n_samples)
    trial = msg.TrialResult(trajectory_id="rt", trial=3, policy="mass")
    trial.axes = [msg.AxisResult(axis="x", error=to_float64_array(error),
                                 feedforward=to_float64_array(8.0 * traj.acceleration),
                                 feedback=to_float64_array(-error), peak_error=1e-9)]
    try:
        assert spin_until(ros_node, lambda: pub_t.get_subscription_count() > 0
                          and pub_r.get_subscription_count() > 0, 10.0)
        pub_t.publish(trajectory_to_msg(traj))
        pub_r.publish(trial)
        assert spin_until(ros_node, lambda: len(received) == 2, 10.0), received.keys()
    finally:
        sender.destroy_node()
    got = received["traj"]
    assert got.id == "rt" and got.profile.max_snap == 2e4
    for name in ("position", "velocity", "acceleration", "jerk", "snap"):
        assert np.array_equal(from_float64_field(getattr(got, name)), getattr(traj, name))
    assert np.array_equal(got.phase_durations, traj.phase_durations)
    axis = received["trial"].axes[0]
    assert received["trial"].trial == 3
    assert np.array_equal(from_float64_field(axis.error), error)
    assert np.array_equal(from_float64_field(axis.feedforward), 8.0 * traj.acceleration)
