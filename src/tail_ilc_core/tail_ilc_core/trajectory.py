"""Plain containers for motion profiles and sampled setpoint trajectories (no ROS)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
"""The six degrees of freedom of the mover, REP-103 order: translations [m], rotations [rad]."""
PLANAR_AXES: tuple[str, ...] = ("x", "y")
"""The axes a planar task moves (and holds); the others rest at 0."""
DERIVATIVES: tuple[str, ...] = ("position", "velocity", "acceleration", "jerk", "snap")
"""The signals of a setpoint trajectory, position to snap (the one definition)."""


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
    constant_velocity_start: float     # [s] the first scanning window
    constant_velocity_end: float       # [s]
    phase_durations: np.ndarray = field(default_factory=lambda: np.zeros(4))  # t1..t4 [s]
    snap_used: float = 0.0             # snap amplitude actually used [m/s^4 | rad/s^4]
    move_time: float = 0.0             # [s]
    constant_velocity_windows: np.ndarray | None = None  # (k, 2) every scanning window [s];
                                       # None: the first alone; rows with end <= start: none
    notes: tuple[str, ...] = ()        # what generation noted (a scan too short to count)

    @property
    def n_samples(self) -> int:
        return int(self.position.shape[0])

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return np.arange(self.n_samples) * self.sample_time

    def windows(self) -> np.ndarray:
        """(k, 2) every scanning window [s], empty ones included."""
        if self.constant_velocity_windows is None or len(self.constant_velocity_windows) == 0:
            return np.array([[self.constant_velocity_start, self.constant_velocity_end]])
        return np.asarray(self.constant_velocity_windows, dtype=float).reshape(-1, 2)

    def constant_velocity_mask(self) -> np.ndarray:
        """Boolean mask of the samples inside any of its scanning windows."""
        return windows_mask(self.n_samples, self.sample_time, self.windows())

    def signals(self) -> dict[str, np.ndarray]:
        """position..snap by name."""
        return {name: getattr(self, name) for name in DERIVATIVES}


def windows_mask(n_samples: int, sample_time: float, windows) -> np.ndarray:
    """Samples inside any window (rows start, end [s]; empty rows add nothing)."""
    mask = np.zeros(n_samples, dtype=bool)
    for start, end in np.asarray(windows, dtype=float).reshape(-1, 2):
        if end > start:
            mask |= constant_velocity_mask(n_samples, sample_time, start, end)
    return mask


def task_windows(trajectories) -> np.ndarray:
    """(k, 2) the scanning windows of a task: every window of every axis (a held axis
    has none); a task whose axes have none is measured over the whole trial."""
    rows = [w for t in trajectories for w in t.windows() if w[1] > w[0]]
    if not rows:
        t = trajectories[0]
        return np.array([[0.0, t.n_samples * t.sample_time]])
    return np.array(rows)


def constant_velocity_mask(n_samples: int, sample_time: float, start: float,
                           end: float) -> np.ndarray:
    """Samples k with start <= k Ts < end (to half a sample), the scanning window."""
    k = np.arange(n_samples)
    k0 = int(np.ceil(start / sample_time - 0.5))
    k1 = int(np.ceil(end / sample_time - 0.5))
    return (k >= k0) & (k < k1)


def sample_count_problem(field: str, n: int, max_samples: int, why: str = "") -> str | None:
    """None when a signal of ``n`` samples may be taken, else why not, naming ``field``
    and the limit: at least 2 samples, at most ``max_samples`` (``why`` says what that
    limit is)."""
    if n < 2:
        return f"{field}: {n} samples, at least 2 are needed"
    if n > max_samples:
        return (f"{field}: {n} samples, more than max_samples = {max_samples}"
                + (f" ({why})" if why else ""))
    return None
