"""A whole setpoint Trajectory from a MotionProfile: validation, timing, sampling."""
from __future__ import annotations

import math

from tail_ilc_common.trajectory import AXES, MotionProfile, Trajectory
from trajectory_server.fourth_order import ProfileError, phase_timing, sample_profile

DEFAULT_DURATION = 2.5          # [s], the paper's trial length
DEFAULT_SAMPLE_TIME = 120e-6    # [s], 8.33 kHz: 2.5 s = 20833 samples
DEFAULT_MAX_SAMPLES = 10_000_000


def sample_count(duration: float, sample_time: float) -> int:
    """Number of samples in ``duration``: floor(duration / Ts), 2.5 s at 120 us = 20833."""
    return int(math.floor(duration / sample_time + 1e-9))


def generate_trajectory(profile: MotionProfile, *, axis: str = "x",
                        duration: float = DEFAULT_DURATION,
                        sample_time: float = DEFAULT_SAMPLE_TIME, start_time: float = 0.0,
                        max_samples: int = DEFAULT_MAX_SAMPLES,
                        trajectory_id: str = "") -> Trajectory:
    """Sample the time-optimal 4th-order profile; raise ProfileError naming the bad field."""
    if axis not in AXES:
        raise ProfileError(f"axis must be one of {' '.join(AXES)}, got {axis!r}")
    if not math.isfinite(sample_time) or sample_time <= 0.0:
        raise ProfileError(f"sample_time must be finite and > 0 s, got {sample_time!r}")
    if not math.isfinite(duration) or duration <= 0.0:
        raise ProfileError(f"duration must be finite and > 0 s, got {duration!r}")
    if not math.isfinite(start_time) or start_time < 0.0:
        raise ProfileError(f"start_time must be finite and >= 0 s, got {start_time!r}")
    n = sample_count(duration, sample_time)
    if n > max_samples:
        raise ProfileError(f"duration / sample_time = {n} samples exceeds the limit "
                           f"max_samples = {max_samples}")
    if n < 2:
        raise ProfileError(f"duration {duration} s holds fewer than 2 samples of {sample_time} s")
    timing = phase_timing(*profile.as_tuple(), sample_time)
    start_sample = int(round(start_time / sample_time))
    if start_sample + timing.move_samples > n - 1:
        raise ProfileError(
            f"move does not fit in duration: start_time {start_sample * sample_time:.6g} s + "
            f"move time {timing.move_time:.6g} s > duration {(n - 1) * sample_time:.6g} s")
    signals = sample_profile(timing, profile.displacement, n, start_sample)
    n1, n2, n3, n4 = timing.samples
    cv_start = (start_sample + 4 * n1 + 2 * n2 + n3) * sample_time
    return Trajectory(
        id=trajectory_id, axis=axis, profile=profile, sample_time=sample_time,
        start_time=start_sample * sample_time, **signals,
        constant_velocity_start=cv_start, constant_velocity_end=cv_start + n4 * sample_time,
        phase_durations=timing.durations, snap_used=timing.snap, move_time=timing.move_time)
