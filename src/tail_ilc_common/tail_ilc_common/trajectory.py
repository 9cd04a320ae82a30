"""Plain containers for motion profiles and sampled setpoint trajectories (no ROS)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
"""The six degrees of freedom of the mover, REP-103 order: translations [m], rotations [rad]."""


@dataclass(frozen=True)
class MotionProfile:
    """The five parameters of a 4th-order point-to-point profile (axis units, SI)."""

    displacement: float       # [m | rad], signed
    max_velocity: float       # [m/s | rad/s]
    max_acceleration: float   # [m/s^2 | rad/s^2]
    max_jerk: float           # [m/s^3 | rad/s^3]
    max_snap: float           # [m/s^4 | rad/s^4]

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        return (self.displacement, self.max_velocity, self.max_acceleration,
                self.max_jerk, self.max_snap)


@dataclass
class Trajectory:
    """A sampled setpoint trajectory of one axis; sample k is at time k * sample_time."""

    id: str
    axis: str
    profile: MotionProfile
    sample_time: float                 # [s]
    start_time: float                  # [s], when the move starts
    position: np.ndarray               # [m | rad]
    velocity: np.ndarray               # [m/s | rad/s]
    acceleration: np.ndarray           # [m/s^2 | rad/s^2]
    jerk: np.ndarray                   # [m/s^3 | rad/s^3]
    snap: np.ndarray                   # [m/s^4 | rad/s^4]
    constant_velocity_start: float     # [s]
    constant_velocity_end: float       # [s]
    phase_durations: np.ndarray = field(default_factory=lambda: np.zeros(4))  # t1..t4 [s]
    snap_used: float = 0.0             # snap amplitude actually used [m/s^4 | rad/s^4]
    move_time: float = 0.0             # [s]

    @property
    def n_samples(self) -> int:
        return int(self.position.shape[0])

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return np.arange(self.n_samples) * self.sample_time

    def constant_velocity_mask(self) -> np.ndarray:
        """Boolean mask of the samples inside the constant-velocity (scanning) window."""
        return constant_velocity_mask(self.n_samples, self.sample_time,
                                      self.constant_velocity_start, self.constant_velocity_end)


def constant_velocity_mask(n_samples: int, sample_time: float, start: float,
                           end: float) -> np.ndarray:
    """Samples k with start <= k Ts < end (to half a sample), the scanning window."""
    k = np.arange(n_samples)
    k0 = int(np.ceil(start / sample_time - 0.5))
    k1 = int(np.ceil(end / sample_time - 0.5))
    return (k >= k0) & (k < k1)
