"""A trial as standard messages: the measured 6-DOF pose (geometry_msgs/PoseStamped) and
the commanded force and torque (geometry_msgs/WrenchStamped), decimated to a rate and
stamped with the trial's own time, so PlotJuggler, Foxglove or rqt_plot show a trial
over time without knowing the project's types. Builds messages only; no rclpy."""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped

FRAME = "mmpa_stator"   # the stator frame the mover's pose is measured in


def decimation(sample_time: float, rate_hz: float) -> int:
    """Every n-th sample gives at most ``rate_hz`` (n >= 1)."""
    return max(1, int(math.ceil(1.0 / (rate_hz * sample_time) - 1e-9)))


def quaternion(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation rz about z after ry about y after rx about x [rad]."""
    cx, sx = math.cos(rx / 2), math.sin(rx / 2)
    cy, sy = math.cos(ry / 2), math.sin(ry / 2)
    cz, sz = math.cos(rz / 2), math.sin(rz / 2)
    return (sx * cy * cz - cx * sy * sz, cx * sy * cz + sx * cy * sz,
            cx * cy * sz - sx * sy * cz, cx * cy * cz + sx * sy * sz)


def stamp(ns: int) -> Time:
    return Time(sec=int(ns // 10**9), nanosec=int(ns % 10**9))


def pose_wrench_messages(measured: np.ndarray, force: np.ndarray, start_ns: int,
                         sample_time: float, rate_hz: float
                         ) -> tuple[list[PoseStamped], list[WrenchStamped]]:
    """Messages of samples 0, n, 2n, ... of a trial: ``measured`` (6, N) [m | rad] and
    ``force`` (6, N) [N | N m], sample k stamped start_ns + k Ts."""
    step = decimation(sample_time, rate_hz)
    poses, wrenches = [], []
    for k in range(0, measured.shape[1], step):
        t = stamp(start_ns + int(round(k * sample_time * 1e9)))
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = t, FRAME
        p = measured[:, k]
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p[:3])
        q = quaternion(*map(float, p[3:]))
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        wrench = WrenchStamped()
        wrench.header.stamp, wrench.header.frame_id = t, FRAME
        f = force[:, k]
        wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.force.z = map(float, f[:3])
        wrench.wrench.torque.x, wrench.wrench.torque.y, wrench.wrench.torque.z = \
            map(float, f[3:])
        poses.append(pose)
        wrenches.append(wrench)
    return poses, wrenches
