"""A whole setpoint Trajectory from motion profiles: validation, timing, sampling.

One move (``generate_trajectory``) or a sequence of moves with dwells between them
(``generate_sequence``: step-and-scan, back and forth), from any start position; a
displacement of 0 holds the axis. The scanning windows are the moves' constant-velocity
phases that last at least ``min_scan_window``; a shorter one is no window, and the
trajectory's ``notes`` say so (never a window of a sample or two). A single move too
short to scan is measured in the rest after it, as a settling task.

The defaults (sample time, settling time, the sample cap, the shortest window) are those
of the server's ``config/server.yaml``, read from there: one place for each value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from tail_ilc_core.config import config_file, load_defaults
from tail_ilc_core.trajectory import AXES, DERIVATIVES, MotionProfile, Trajectory
from trajectory_server.fourth_order import PhaseTiming, ProfileError, phase_timing, sample_move

SAMPLE_TIME_RANGE = (1e-7, 1.0)    # [s] accepted sample times
MAX_MOVES = 1000                   # moves of one sequence at most


@lru_cache(maxsize=1)
def defaults() -> dict:
    """The ros__parameters of config/server.yaml."""
    return load_defaults(config_file("trajectory_server", "server.yaml", __file__))


def sample_count(duration: float, sample_time: float) -> int:
    """Number of samples in ``duration``: floor(duration / Ts), 2.5 s at 120 us = 20833."""
    return int(math.floor(duration / sample_time + 1e-9))


def _timing(profile: MotionProfile, sample_time: float, max_samples: int,
            name: str) -> PhaseTiming | None:
    """The move's timing, or None for a hold (displacement 0; its bounds unused)."""
    if profile.displacement == 0.0:
        return None
    try:
        return phase_timing(*profile.as_tuple(), sample_time, max_samples=max_samples)
    except ProfileError as exc:
        raise ProfileError(str(exc).replace("profile", name, 1)) from None


def generate_trajectory(profile: MotionProfile, *, axis: str = "x", duration: float = 0.0,
                        sample_time: float | None = None, start_time: float = 0.0,
                        start_position: float = 0.0, settling_time: float | None = None,
                        max_samples: int | None = None, min_scan_window: float | None = None,
                        stroke: tuple[float, float] | None = None,
                        trajectory_id: str = "") -> Trajectory:
    """One move (or a hold, displacement 0) from ``start_position``; see
    ``generate_sequence``, whose errors name ``profile`` here."""
    return generate_sequence(
        [profile], [], axis=axis, duration=duration, sample_time=sample_time,
        start_time=start_time, start_position=start_position, settling_time=settling_time,
        max_samples=max_samples, min_scan_window=min_scan_window, stroke=stroke,
        trajectory_id=trajectory_id, names=("profile",))


@dataclass(frozen=True)
class SequencePlan:
    """Where the moves of a sequence lie, in whole samples, before any is sampled."""
    sample_time: float                          # [s]
    n: int                                      # samples of the trajectory
    timings: tuple[PhaseTiming | None, ...]     # per move; None: a hold
    starts: tuple[int, ...]                     # first sample of each move
    last_end: int                               # the sample the last move ends at
    windows: tuple[tuple[float, float], ...]    # scanning windows [s]
    notes: tuple[str, ...]
    rest_positions: tuple[float, ...]           # at the start and after each move [m]

    def check_stroke(self, stroke: tuple[float, float], axis: str) -> None:
        """Raise ProfileError if a rest position lies outside the stroke. A move runs
        monotonically from one rest position to the next (its velocity keeps one sign),
        so this is the sampled check without sampling (used to draw classes)."""
        ends = [0, *(k0 + (t.move_samples if t else 0)
                     for k0, t in zip(self.starts, self.timings, strict=True))]
        _check_stroke(np.array(self.rest_positions), stroke, axis, self.sample_time,
                      np.array(ends))


def plan_sequence(moves: list[MotionProfile], dwell_times: list[float], *,
                  axis: str = "x", duration: float = 0.0,
                  sample_time: float | None = None, start_time: float = 0.0,
                  start_position: float = 0.0, settling_time: float | None = None,
                  max_samples: int | None = None, min_scan_window: float | None = None,
                  names: tuple[str, ...] | None = None, scanning: bool = True
                  ) -> SequencePlan:
    """Every check and the timing of ``generate_sequence`` (its arguments but the
    stroke), without sampling a signal."""
    d = defaults()
    sample_time = float(d["default_sample_time"] if sample_time is None else sample_time)
    settling_time = float(d["settling_time"] if settling_time is None else settling_time)
    max_samples = int(d["max_samples"] if max_samples is None else max_samples)
    min_scan_window = float(d["min_scan_window"] if min_scan_window is None
                            else min_scan_window)
    names = names or tuple(f"moves[{i}]" for i in range(len(moves)))
    if axis not in AXES:
        raise ProfileError(f"axis must be one of {' '.join(AXES)}, got {axis!r}")
    if not 1 <= len(moves) <= MAX_MOVES:
        raise ProfileError(f"moves: {len(moves)} given, must be 1..{MAX_MOVES}")
    if dwell_times and len(dwell_times) != len(moves):
        raise ProfileError(f"dwell_times: {len(dwell_times)} given for {len(moves)} moves "
                           "(one per move, or none)")
    lo, hi = SAMPLE_TIME_RANGE
    if not (math.isfinite(sample_time) and lo <= sample_time <= hi):
        raise ProfileError(f"sample_time must be within [{lo:g}, {hi:g}] s, got {sample_time!r}")
    limit = max_samples * sample_time
    dwells = [float(t) for t in dwell_times] or [0.0] * len(moves)
    for name, value in (("duration", duration), ("start_time", start_time),
                        ("settling_time", settling_time), ("min_scan_window", min_scan_window),
                        *((f"dwell_times[{i}]", t) for i, t in enumerate(dwells))):
        if not (math.isfinite(value) and 0.0 <= value <= limit):
            raise ProfileError(f"{name} must be within [0, {limit:.6g}] s (max_samples = "
                               f"{max_samples} samples of {sample_time:g} s), got {value!r}")
    if not (math.isfinite(start_position) and abs(start_position) <= 1e6):
        raise ProfileError(f"start_position must be finite (|.| <= 1e6), got {start_position!r}")
    for name, p in zip(names, moves, strict=True):
        for field, value in zip(("displacement", "max_velocity", "max_acceleration",
                                 "max_jerk", "max_snap"), p.as_tuple(), strict=True):
            if not math.isfinite(value) or (field != "displacement" and value < 0):
                raise ProfileError(f"{name}.{field} must be finite"
                                   + (" and >= 0" if field != "displacement" else "")
                                   + f", got {value!r}")
    timings = [_timing(p, sample_time, max_samples, name) for p, name in zip(moves, names,
                                                                             strict=True)]
    if all(t is None for t in timings) and duration == 0.0:
        raise ProfileError(f"{names[0]}.displacement 0 holds the axis: give a duration")
    # whole samples: where each move starts, and the end of the last one
    starts, k = [], int(round(start_time / sample_time))
    for t, dwell in zip(timings, dwells, strict=True):
        starts.append(k)
        k += (t.move_samples if t else 0) + int(round(dwell / sample_time))
        if k > max_samples:
            raise ProfileError(f"the moves and dwells take {k} samples, more than "
                               f"max_samples = {max_samples}")
    last_end = starts[-1] + (timings[-1].move_samples if timings[-1] else 0)
    if duration == 0.0:
        n = max(k, last_end) + int(math.ceil(settling_time / sample_time - 1e-9)) + 1
        what = "start_time + moves + dwells + settling_time"
    else:
        n = sample_count(duration, sample_time)
        what = "duration / sample_time"
    if n > max_samples:
        raise ProfileError(f"{what} = {n} samples exceeds the limit max_samples = {max_samples}")
    if n < 2:
        raise ProfileError(f"duration {duration} s holds fewer than 2 samples of {sample_time} s")
    if last_end > n - 1:
        raise ProfileError(
            f"the last move does not fit in duration: it ends at {last_end * sample_time:.6g} "
            f"s > duration {(n - 1) * sample_time:.6g} s (duration 0 = the shortest that "
            "fits)")
    windows, notes = [], []
    rest = [float(start_position)]
    min_samples = int(math.ceil(min_scan_window / sample_time - 1e-9))
    for i, (t, p, k0) in enumerate(zip(timings, moves, starts, strict=True)):
        if t is None:
            rest.append(rest[-1])
            continue
        rest.append(rest[-1] + p.displacement)
        n1, n2, n3, n4 = t.samples
        scan0 = k0 + 4 * n1 + 2 * n2 + n3
        if not scanning:
            continue
        if n4 >= max(min_samples, 1):
            windows.append((scan0 * sample_time, (scan0 + n4) * sample_time))
        else:
            notes.append(f"{names[i]} scans for {n4 * sample_time:.4g} s, less than "
                         f"min_scan_window {min_scan_window:g} s: not a scanning window")
    moving = [t for t in timings if t is not None]
    if not windows and scanning and len(moving) == 1 and len(moves) == 1:
        # a move too short to reach a constant velocity: the rest after it
        if last_end >= n - 1:
            raise ProfileError(
                f"profile: the move never reaches a constant velocity and nothing follows "
                f"it in {duration} s: no window to measure; give a settling_time or a "
                "longer duration")
        windows.append((last_end * sample_time, n * sample_time))
    return SequencePlan(sample_time, n, tuple(timings), tuple(starts), last_end,
                        tuple(windows), tuple(notes), tuple(rest))


def generate_sequence(moves: list[MotionProfile], dwell_times: list[float], *,
                      axis: str = "x", duration: float = 0.0,
                      sample_time: float | None = None, start_time: float = 0.0,
                      start_position: float = 0.0, settling_time: float | None = None,
                      max_samples: int | None = None, min_scan_window: float | None = None,
                      stroke: tuple[float, float] | None = None, trajectory_id: str = "",
                      names: tuple[str, ...] | None = None, scanning: bool = True
                      ) -> Trajectory:
    """The time-optimal 4th-order moves one after the other, each from where the last
    ended, with ``dwell_times[i]`` [s] at rest after move i; raise ProfileError naming
    the bad field. ``duration`` 0 gives the shortest trajectory that holds
    ``start_time``, the moves, their dwells and ``settling_time`` at rest after the
    last. ``stroke`` (lo, hi) [m]: every position must stay inside it. ``scanning``
    False: the moves are steps between exposures, no scanning window. Every bound is
    checked before any arithmetic that it could overflow (``plan_sequence``)."""
    plan = plan_sequence(moves, dwell_times, axis=axis, duration=duration,
                         sample_time=sample_time, start_time=start_time,
                         start_position=start_position, settling_time=settling_time,
                         max_samples=max_samples, min_scan_window=min_scan_window,
                         names=names, scanning=scanning)
    sample_time = plan.sample_time
    signals = {name: np.zeros(plan.n) for name in DERIVATIVES}
    signals["position"][:] = float(start_position)
    for t, p, k0 in zip(plan.timings, moves, plan.starts, strict=True):
        if t is None:
            continue
        move, end = sample_move(t, p.displacement), k0 + t.move_samples
        for name in DERIVATIVES:
            signals[name][k0:end] += move[name]
        signals["position"][end:] += p.displacement
    if stroke is not None:
        _check_stroke(signals["position"], stroke, axis, sample_time)
    moving = [t for t in plan.timings if t is not None]
    first = moving[0] if moving else None
    window_list = np.array(plan.windows or [(0.0, 0.0)], dtype=float)
    return Trajectory(
        id=trajectory_id, axis=axis, profile=moves[0], sample_time=sample_time,
        start_time=plan.starts[0] * sample_time, **signals,
        constant_velocity_start=float(window_list[0, 0]),
        constant_velocity_end=float(window_list[0, 1]),
        phase_durations=first.durations if first else np.zeros(4),
        snap_used=first.snap if first else 0.0,
        move_time=(plan.last_end - plan.starts[0]) * sample_time if moving else 0.0,
        constant_velocity_windows=window_list, notes=plan.notes)


def _check_stroke(position: np.ndarray, stroke: tuple[float, float], axis: str,
                  sample_time: float, samples: np.ndarray | None = None) -> None:
    """Raise ProfileError at the first position outside the stroke; ``samples``: the
    sample of each position (default: its index)."""
    lo, hi = stroke
    bad = (position < lo - 1e-12) | (position > hi + 1e-12)
    if bad.any():
        i = int(np.argmax(bad))
        k = i if samples is None else int(samples[i])
        raise ProfileError(f"position: {axis} reaches {position[i]:.6g} m at t = "
                           f"{k * sample_time:.4f} s, outside the stroke [{lo:g}, {hi:g}] m")

