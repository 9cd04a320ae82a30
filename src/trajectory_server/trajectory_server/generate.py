"""A whole setpoint Trajectory from a MotionProfile: validation, timing, sampling.

The defaults (sample time, settling time, the sample cap) are those of the server's
``config/server.yaml``, read from there: one place for each value.
"""
from __future__ import annotations

import math
from functools import lru_cache

from tail_ilc_common.config import config_file, load_defaults
from tail_ilc_common.trajectory import AXES, MotionProfile, Trajectory
from trajectory_server.fourth_order import ProfileError, phase_timing, sample_profile

SAMPLE_TIME_RANGE = (1e-7, 1.0)    # [s] accepted sample times


@lru_cache(maxsize=1)
def defaults() -> dict:
    """The ros__parameters of config/server.yaml."""
    return load_defaults(config_file("trajectory_server", "server.yaml", __file__))


def sample_count(duration: float, sample_time: float) -> int:
    """Number of samples in ``duration``: floor(duration / Ts), 2.5 s at 120 us = 20833."""
    return int(math.floor(duration / sample_time + 1e-9))


def generate_trajectory(profile: MotionProfile, *, axis: str = "x", duration: float = 0.0,
                        sample_time: float | None = None, start_time: float = 0.0,
                        settling_time: float | None = None, max_samples: int | None = None,
                        trajectory_id: str = "") -> Trajectory:
    """Sample the time-optimal 4th-order profile; raise ProfileError naming the bad field.

    ``duration`` 0 gives the shortest trajectory that holds ``start_time``, the move and
    ``settling_time`` at rest after it. The scanning window is the move's constant-velocity
    phase, or, for a move too short to have one, the rest after it. Every bound is
    checked before any arithmetic that it could overflow."""
    d = defaults()
    sample_time = float(d["default_sample_time"] if sample_time is None else sample_time)
    settling_time = float(d["settling_time"] if settling_time is None else settling_time)
    max_samples = int(d["max_samples"] if max_samples is None else max_samples)
    if axis not in AXES:
        raise ProfileError(f"axis must be one of {' '.join(AXES)}, got {axis!r}")
    lo, hi = SAMPLE_TIME_RANGE
    if not (math.isfinite(sample_time) and lo <= sample_time <= hi):
        raise ProfileError(f"sample_time must be within [{lo:g}, {hi:g}] s, got {sample_time!r}")
    limit = max_samples * sample_time
    for name, value in (("duration", duration), ("start_time", start_time),
                        ("settling_time", settling_time)):
        if not (math.isfinite(value) and 0.0 <= value <= limit):
            raise ProfileError(f"{name} must be within [0, {limit:.6g}] s (max_samples = "
                               f"{max_samples} samples of {sample_time:g} s), got {value!r}")
    timing = phase_timing(*profile.as_tuple(), sample_time, max_samples=max_samples)
    start_sample = int(round(start_time / sample_time))
    if duration == 0.0:
        n = start_sample + timing.move_samples + int(math.ceil(settling_time / sample_time
                                                                - 1e-9)) + 1
        what = "start_time + move time + settling_time"
    else:
        n = sample_count(duration, sample_time)
        what = "duration / sample_time"
    if n > max_samples:
        raise ProfileError(f"{what} = {n} samples exceeds the limit max_samples = {max_samples}")
    if n < 2:
        raise ProfileError(f"duration {duration} s holds fewer than 2 samples of {sample_time} s")
    if start_sample + timing.move_samples > n - 1:
        raise ProfileError(
            f"move does not fit in duration: start_time {start_sample * sample_time:.6g} s + "
            f"move time {timing.move_time:.6g} s > duration {(n - 1) * sample_time:.6g} s "
            "(duration 0 = the shortest that fits)")
    signals = sample_profile(timing, profile.displacement, n, start_sample)
    n1, n2, n3, n4 = timing.samples
    if n4 > 0:   # the scanning window: the move's constant-velocity phase
        window = ((start_sample + 4 * n1 + 2 * n2 + n3) * sample_time,
                  (start_sample + 4 * n1 + 2 * n2 + n3 + n4) * sample_time)
    else:        # a move too short to reach a constant velocity: the rest after it
        end = start_sample + timing.move_samples
        if end >= n - 1:
            raise ProfileError(
                f"profile: the move never reaches a constant velocity and nothing follows "
                f"it in {duration} s: no window to measure; give a settling_time or a "
                "longer duration")
        window = (end * sample_time, n * sample_time)
    return Trajectory(
        id=trajectory_id, axis=axis, profile=profile, sample_time=sample_time,
        start_time=start_sample * sample_time, **signals,
        constant_velocity_start=window[0], constant_velocity_end=window[1],
        phase_durations=timing.durations, snap_used=timing.snap, move_time=timing.move_time)
