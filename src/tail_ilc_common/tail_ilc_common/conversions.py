"""numpy <-> tail_ilc_msgs conversion.

Array fields are set from ``array.array('d')``: rclpy then stores them without a
per-element check, which is what makes 20833-sample messages cheap to build.
"""
from __future__ import annotations

import array

import numpy as np

from tail_ilc_core.trajectory import DERIVATIVES, MotionProfile, Trajectory
from tail_ilc_msgs.msg import MotionProfile as MotionProfileMsg
from tail_ilc_msgs.msg import Trajectory as TrajectoryMsg
from tail_ilc_msgs.msg import TrialMetrics, TrialResult


def to_float64_array(values: np.ndarray) -> array.array:
    """A float64 ``array.array`` holding ``values`` (for a float64[] message field)."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def from_float64_field(field) -> np.ndarray:
    """A float64 numpy copy of a float64[] message field."""
    if isinstance(field, array.array):
        return np.frombuffer(field, dtype=np.float64).copy()
    return np.asarray(field, dtype=np.float64).copy()


def profile_to_msg(profile: MotionProfile) -> MotionProfileMsg:
    return MotionProfileMsg(
        displacement=float(profile.displacement), max_velocity=float(profile.max_velocity),
        max_acceleration=float(profile.max_acceleration), max_jerk=float(profile.max_jerk),
        max_snap=float(profile.max_snap))


def profile_from_msg(msg: MotionProfileMsg) -> MotionProfile:
    return MotionProfile(msg.displacement, msg.max_velocity, msg.max_acceleration,
                         msg.max_jerk, msg.max_snap)


def trajectory_to_msg(traj: Trajectory, stamp=None) -> TrajectoryMsg:
    """A Trajectory message of ``traj``; ``stamp`` (builtin_interfaces/Time) is optional."""
    msg = TrajectoryMsg()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.id = traj.id
    msg.axis = traj.axis
    msg.profile = profile_to_msg(traj.profile)
    msg.sample_time = float(traj.sample_time)
    msg.start_time = float(traj.start_time)
    for name in DERIVATIVES:
        setattr(msg, name, to_float64_array(getattr(traj, name)))
    msg.constant_velocity_start = float(traj.constant_velocity_start)
    msg.constant_velocity_end = float(traj.constant_velocity_end)
    msg.phase_durations = np.asarray(traj.phase_durations, dtype=np.float64)
    msg.snap_used = float(traj.snap_used)
    msg.move_time = float(traj.move_time)
    msg.constant_velocity_windows = to_float64_array(traj.windows().ravel())
    return msg


def trajectory_from_msg(msg: TrajectoryMsg) -> Trajectory:
    """The Trajectory of a message (arrays copied; no validation, see the consumer)."""
    return Trajectory(
        id=msg.id, axis=msg.axis, profile=profile_from_msg(msg.profile),
        sample_time=msg.sample_time, start_time=msg.start_time,
        **{name: from_float64_field(getattr(msg, name)) for name in DERIVATIVES},
        constant_velocity_start=msg.constant_velocity_start,
        constant_velocity_end=msg.constant_velocity_end,
        phase_durations=np.asarray(msg.phase_durations, dtype=np.float64).copy(),
        snap_used=msg.snap_used, move_time=msg.move_time,
        constant_velocity_windows=windows_from_field(msg.constant_velocity_windows))


def windows_from_field(field) -> np.ndarray | None:
    """(k, 2) windows of a flat start, end, ... field; None for an empty (or odd) one,
    i.e. the message's first window alone."""
    flat = from_float64_field(field)
    if len(flat) == 0 or len(flat) % 2:
        return None
    return flat.reshape(-1, 2)


def trial_metrics(result: TrialResult, sim: str = "") -> TrialMetrics:
    """The metrics of a trial without its signals (a few hundred bytes, not megabytes)."""
    return TrialMetrics(
        header=result.header, trajectory_id=result.trajectory_id, trial=result.trial,
        policy=result.policy, sim=sim, axes=[a.axis for a in result.axes],
        peak_error_constant_velocity=[a.peak_error_constant_velocity for a in result.axes],
        rms_error_constant_velocity=[a.rms_error_constant_velocity for a in result.axes],
        peak_error=[a.peak_error for a in result.axes], noise_seed=result.noise_seed,
        compute_time=result.compute_time, served_id=result.served_id)
