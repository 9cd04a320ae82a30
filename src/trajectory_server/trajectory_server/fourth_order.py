"""4th-order (snap-limited) point-to-point profiles in discrete time.

Lambrechts, Boerlage, Steinbuch, "Trajectory planning and feedforward design for
electromechanical motion systems", Control Engineering Practice 13 (2005) 145-157.

The profile has 15 segments of constant snap +d,0,-d,0,-d,0,+d,0,-d,0,+d,0,+d,0,-d
lasting t1,t2,t1,t3,t1,t2,t1,t4,t1,t2,t1,t3,t1,t2,t1, so that

    peak jerk         j' = d t1
    peak acceleration a' = d t1 (t1 + t2)
    peak velocity     v' = d t1 (t1 + t2)(2 t1 + t2 + t3)
    displacement      p  = v' (4 t1 + 2 t2 + t3 + t4)
    move time         T  = 8 t1 + 4 t2 + 2 t3 + t4.

Each ti follows analytically from the most restrictive bound in turn (t1 from p, v, a,
j; then t2 from p, v, a; then t3 from p, v; then t4 from p). In discrete time each ti
is rounded up to whole samples and d is lowered so that p is met exactly; every peak
above then shrinks, so no bound is exceeded.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Snap sign and phase (0: t1, 1: t2, 2: t3, 3: t4) of the 15 segments.
SEGMENT_SNAP_SIGN = np.array([+1, 0, -1, 0, -1, 0, +1, 0, -1, 0, +1, 0, +1, 0, -1], dtype=float)
SEGMENT_PHASE = np.array([0, 1, 0, 2, 0, 1, 0, 3, 0, 1, 0, 2, 0, 1, 0])


class ProfileError(ValueError):
    """A profile request that cannot be met; the message names the field and the limit."""


@dataclass(frozen=True)
class PhaseTiming:
    """Whole-sample phase lengths n1..n4 and the snap d that meets the displacement."""

    samples: tuple[int, int, int, int]   # n1 (const snap), n2 (jerk), n3 (acc), n4 (vel)
    sample_time: float                   # [s]
    snap: float                          # d, >= 0 [m/s^4 | rad/s^4]

    @property
    def durations(self) -> np.ndarray:
        """t1..t4 [s]."""
        return np.array(self.samples, dtype=float) * self.sample_time

    @property
    def move_samples(self) -> int:
        n1, n2, n3, n4 = self.samples
        return 8 * n1 + 4 * n2 + 2 * n3 + n4

    @property
    def move_time(self) -> float:
        return self.move_samples * self.sample_time

    def peaks(self) -> dict[str, float]:
        """Peak |velocity|, |acceleration|, |jerk|, |snap| of the profile (closed form)."""
        t1, t2, t3, _ = self.durations
        return {"velocity": self.snap * t1 * (t1 + t2) * (2 * t1 + t2 + t3),
                "acceleration": self.snap * t1 * (t1 + t2),
                "jerk": self.snap * t1, "snap": self.snap}


def _require_positive(name: str, value: float) -> None:
    if not math.isfinite(value) or value <= 0.0:
        raise ProfileError(f"{name} must be finite and > 0, got {value!r}")


def continuous_phase_durations(p: float, v: float, a: float, j: float, d: float
                               ) -> tuple[float, float, float, float]:
    """t1..t4 [s] of the continuous-time profile for |displacement| p and bounds v, a, j, d."""
    t1 = min((p / (8.0 * d)) ** 0.25, (v / (2.0 * d)) ** (1.0 / 3.0), math.sqrt(a / d), j / d)
    jp = d * t1  # jerk reached with t1
    # t2: acceleration bound, velocity bound (t3 = 0), displacement (t3 = t4 = 0):
    #   jp (t1 + t2) = a;  jp (t1 + t2)(2 t1 + t2) = v;  2 jp (t1 + t2)(2 t1 + t2)^2 = p.
    cubic = np.roots([1.0, 5.0 * t1, 8.0 * t1**2, 4.0 * t1**3 - p / (2.0 * jp)])
    t2_p = max(float(r.real) for r in cubic if abs(r.imag) <= 1e-9 * max(1.0, abs(r.real)))
    t2_v = 0.5 * (-3.0 * t1 + math.sqrt(t1**2 + 4.0 * v / jp))
    t2 = max(0.0, min(a / jp - t1, t2_v, t2_p))
    ap = jp * (t1 + t2)  # acceleration reached with t1, t2
    c = 2.0 * t1 + t2
    # t3: velocity bound ap (c + t3) = v; displacement (t4 = 0) ap (c + t3)(2c + t3) = p.
    t3 = max(0.0, min(v / ap - c, 0.5 * (-3.0 * c + math.sqrt(c**2 + 4.0 * p / ap))))
    vp = ap * (c + t3)
    t4 = max(0.0, p / vp - (2.0 * c + t3))
    return t1, t2, t3, t4


def phase_timing(displacement: float, max_velocity: float, max_acceleration: float,
                 max_jerk: float, max_snap: float, sample_time: float,
                 max_samples: int = 10**9) -> PhaseTiming:
    """Discrete-time phase lengths: each ti rounded up to samples, d lowered to meet p.
    A move longer than ``max_samples`` (or bounds so extreme that the timing is not a
    finite number) is a ProfileError, before any rounding could overflow."""
    if not math.isfinite(displacement) or displacement == 0.0:
        raise ProfileError(f"profile.displacement must be finite and != 0, got {displacement!r}")
    for name, value in (("profile.max_velocity", max_velocity),
                        ("profile.max_acceleration", max_acceleration),
                        ("profile.max_jerk", max_jerk), ("profile.max_snap", max_snap),
                        ("sample_time", sample_time)):
        _require_positive(name, value)
    p = abs(displacement)
    try:
        times = continuous_phase_durations(p, max_velocity, max_acceleration, max_jerk,
                                           max_snap)
    except (ZeroDivisionError, OverflowError, ValueError, np.linalg.LinAlgError) as exc:
        raise ProfileError(f"profile: bounds {displacement!r}, {max_velocity!r}, "
                           f"{max_acceleration!r}, {max_jerk!r}, {max_snap!r} give no finite "
                           f"timing ({exc})") from exc
    move = 8 * times[0] + 4 * times[1] + 2 * times[2] + times[3]
    if not all(math.isfinite(t) and t >= 0 for t in times) or move / sample_time > max_samples:
        raise ProfileError(f"profile: the move takes {move:.6g} s, more than max_samples = "
                           f"{max_samples} samples of {sample_time:g} s")
    samples = [math.ceil(t / sample_time) for t in times]
    samples[0] = max(samples[0], 1)
    n1, n2, n3, n4 = samples
    t1, t2, t3, t4 = (n * sample_time for n in samples)
    snap = p / (t1 * (t1 + t2) * (2 * t1 + t2 + t3) * (4 * t1 + 2 * t2 + t3 + t4))
    if not (math.isfinite(snap) and snap > 0):
        raise ProfileError(f"profile: snap {snap!r} m/s^4 after rounding to samples of "
                           f"{sample_time:g} s is not a finite positive number")
    return PhaseTiming((n1, n2, n3, n4), sample_time, snap)


def segment_states(timing: PhaseTiming, displacement: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First sample, snap, and (position, velocity, acceleration, jerk) at the start of
    each of the 15 segments; row 15 of the states is the end of the move, (p, 0, 0, 0)."""
    ts = timing.sample_time
    seg_samples = np.array(timing.samples)[SEGMENT_PHASE]
    seg_start = np.concatenate(([0], np.cumsum(seg_samples)[:-1]))
    seg_snap = math.copysign(timing.snap, displacement) * SEGMENT_SNAP_SIGN
    state = np.zeros((16, 4))
    for s in range(15):
        tau = seg_samples[s] * ts
        x, v, a, j = state[s]
        d = seg_snap[s]
        state[s + 1] = (x + v * tau + a * tau**2 / 2 + j * tau**3 / 6 + d * tau**4 / 24,
                        v + a * tau + j * tau**2 / 2 + d * tau**3 / 6,
                        a + j * tau + d * tau**2 / 2,
                        j + d * tau)
    return seg_start, seg_snap, state


def sample_move(timing: PhaseTiming, displacement: float) -> dict[str, np.ndarray]:
    """Position..snap at the move's own samples k = 0..move_samples-1 (k = 0 its first),
    from rest at 0; from sample ``move_samples`` on the setpoint rests at
    ``displacement`` (exactly). Each segment is evaluated as its exact quartic from the
    state at its start."""
    seg_start, seg_snap, state = segment_states(timing, displacement)
    km = np.arange(timing.move_samples)
    seg = np.searchsorted(seg_start, km, side="right") - 1
    tau = (km - seg_start[seg]) * timing.sample_time
    x0, v0, a0, j0 = state[seg].T
    d = seg_snap[seg]
    return {"position": x0 + v0 * tau + a0 * tau**2 / 2 + j0 * tau**3 / 6 + d * tau**4 / 24,
            "velocity": v0 + a0 * tau + j0 * tau**2 / 2 + d * tau**3 / 6,
            "acceleration": a0 + j0 * tau + d * tau**2 / 2,
            "jerk": j0 + d * tau,
            "snap": d}
