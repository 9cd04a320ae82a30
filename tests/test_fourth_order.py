"""The 4th-order profile core against its analytic properties (no ROS)."""
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from tail_ilc_core.trajectory import MotionProfile
from trajectory_server.fourth_order import (
    ProfileError,
    continuous_phase_durations,
    phase_timing,
    segment_states,
)
from trajectory_server.generate import generate_trajectory, sample_count

TS = 120e-6
CASES = [  # displacement, v, a, j, d: each with a different limiting bound
    (0.20, 0.30, 7.5, 250.0, 2e4),    # class-like, t4 > 0
    (0.30, 2.00, 50.0, 5e3, 1e6),     # displacement-limited short move
    (0.01, 0.50, 100.0, 1e5, 1e5),    # snap/displacement-limited
    (0.05, 0.10, 100.0, 1e4, 1e7),    # velocity-limited, jerk phases
    (-0.15, 0.25, 5.0, 200.0, 3e4),   # negative displacement
    (1e-3, 0.05, 1.0, 50.0, 1e4),     # small move
]


@pytest.mark.parametrize("p,v,a,j,d", CASES)
def test_peaks_follow_the_closed_forms_and_hold_the_bounds(p, v, a, j, d):
    timing = phase_timing(p, v, a, j, d, TS)
    t1, t2, t3, t4 = timing.durations
    peaks = timing.peaks()
    assert peaks["jerk"] == pytest.approx(timing.snap * t1)
    assert peaks["acceleration"] == pytest.approx(timing.snap * t1 * (t1 + t2))
    assert peaks["velocity"] == pytest.approx(timing.snap * t1 * (t1 + t2) * (2 * t1 + t2 + t3))
    assert peaks["velocity"] * (4 * t1 + 2 * t2 + t3 + t4) == pytest.approx(abs(p), rel=1e-13)
    n = int(math.ceil(timing.move_time / TS)) + 400
    traj = generate_trajectory(MotionProfile(p, v, a, j, d), duration=n * TS, start_time=0.01)
    rel = 1e-12
    assert np.max(np.abs(traj.velocity)) <= v * (1 + rel)
    assert np.max(np.abs(traj.acceleration)) <= a * (1 + rel)
    assert np.max(np.abs(traj.jerk)) <= j * (1 + rel)
    assert np.max(np.abs(traj.snap)) <= d * (1 + rel)
    # The sampled peaks are the closed-form ones (segment boundaries lie on samples).
    assert np.max(np.abs(traj.jerk)) == pytest.approx(peaks["jerk"], rel=1e-9)
    assert np.max(np.abs(traj.acceleration)) == pytest.approx(peaks["acceleration"], rel=1e-6)
    assert traj.move_time == pytest.approx(8 * t1 + 4 * t2 + 2 * t3 + t4)


@pytest.mark.parametrize("p,v,a,j,d", CASES)
def test_endpoint_exact_and_signals_consistent(p, v, a, j, d):
    timing = phase_timing(p, v, a, j, d, TS)
    n = int(math.ceil(timing.move_time / TS)) + 200
    traj = generate_trajectory(MotionProfile(p, v, a, j, d), duration=n * TS, start_time=0.012)
    k_end = round((traj.start_time + traj.move_time) / TS)
    # The quartics reach exactly (p, 0, 0, 0) at the end of the move; then it is held.
    end_state = segment_states(timing, p)[2][15]
    assert abs(end_state[0] - p) <= 1e-12
    assert np.allclose(end_state[1:], 0.0, atol=1e-12 * np.array([v, a, j]))
    assert np.all(traj.position[k_end:] == p)
    assert abs(traj.position[-1] - p) <= 1e-12
    assert np.all(traj.position[: round(traj.start_time / TS) + 1] == 0.0)
    for name in ("velocity", "acceleration", "jerk", "snap"):
        assert np.all(getattr(traj, name)[k_end:] == 0.0)
    # Each signal is the derivative of the one before: the trapezoid rule over one sample
    # errs by at most Ts^3/12 times the bound on the third derivative, and segment
    # boundaries lie on samples.
    assert np.allclose(np.diff(traj.jerk), traj.snap[:-1] * TS, rtol=0, atol=1e-12 * j)
    bound = {"position": TS**3 / 12 * j, "velocity": TS**3 / 12 * d, "acceleration": 1e-12 * a}
    for lower, upper in (("position", "velocity"), ("velocity", "acceleration"),
                         ("acceleration", "jerk")):
        x, dx = getattr(traj, lower), getattr(traj, upper)
        trapezoid = 0.5 * (dx[1:] + dx[:-1]) * TS
        assert np.max(np.abs(np.diff(x) - trapezoid)) <= 1.01 * bound[lower] + 1e-16
    # Monotone move for a point-to-point profile.
    assert np.all(np.sign(p) * np.diff(traj.position) >= -1e-15)


def _move_time(x, p, v, a, j, d):
    """Shortest move of the 15-segment family for t1, t2, t3 = x, any snap <= d."""
    t1, t2, t3 = abs(x[0]) + 1e-9, abs(x[1]), abs(x[2])
    g1, g2, g3 = t1, t1 * (t1 + t2), t1 * (t1 + t2) * (2 * t1 + t2 + t3)
    snap = min(d, j / g1, a / g2, v / g3, p / (g3 * (4 * t1 + 2 * t2 + t3)))
    return 4 * t1 + 2 * t2 + t3 + p / (snap * g3)


@pytest.mark.parametrize("p,v,a,j,d", CASES[:4])
def test_time_optimal_against_brute_force(p, v, a, j, d):
    t = continuous_phase_durations(abs(p), v, a, j, d)
    algo = 8 * t[0] + 4 * t[1] + 2 * t[2] + t[3]
    rng = np.random.default_rng(1)
    best = math.inf
    for _ in range(25):
        x0 = rng.uniform(0, 1, 3) * max(t[:3]) * 2 + 1e-6
        res = minimize(_move_time, x0, args=(abs(p), v, a, j, d), method="Nelder-Mead",
                       options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
        best = min(best, res.fun)
    assert algo <= best * (1 + 1e-9)
    # Discrete time: rounding each phase up costs at most 15 samples.
    timing = phase_timing(p, v, a, j, d, TS)
    assert algo <= timing.move_time <= algo + 15 * TS + 1e-12


def test_the_papers_length_and_the_shortest_duration():
    assert sample_count(2.5, 120e-6) == 20833
    traj = generate_trajectory(MotionProfile(0.2, 0.3, 7.5, 250.0, 2e4), start_time=0.1,
                               duration=2.5)
    assert traj.n_samples == 20833
    # duration 0: the start, the move and the settling time at rest, nothing more.
    for p, start, settle in ((0.2, 0.1, 0.2), (0.8, 0.0, 0.05), (-0.013, 0.3, 0.0)):
        short = generate_trajectory(MotionProfile(p, 0.3, 7.5, 250.0, 2e4), start_time=start,
                                    settling_time=settle, min_scan_window=0.0)
        rest = short.n_samples - 1 - round(start / TS) - round(short.move_time / TS)
        assert rest == math.ceil(settle / TS - 1e-9), (p, rest)
        assert short.position[-1] == p and short.velocity[-1] == 0.0
    assert traj.constant_velocity_end - traj.constant_velocity_start == pytest.approx(
        traj.phase_durations[3])
    cv = traj.constant_velocity_mask()
    assert np.allclose(traj.velocity[cv], traj.velocity[cv][0], rtol=1e-12)
    assert np.all(traj.acceleration[cv] == 0.0)


@pytest.mark.parametrize("kwargs,field", [
    ({"profile": MotionProfile(0.0, 1, 1, 1, 1)}, "profile.displacement"),
    ({"profile": MotionProfile(math.nan, 1, 1, 1, 1)}, "profile.displacement"),
    ({"profile": MotionProfile(0.1, -1, 1, 1, 1)}, "profile.max_velocity"),
    ({"profile": MotionProfile(0.1, 1, math.inf, 1, 1)}, "profile.max_acceleration"),
    ({"profile": MotionProfile(0.1, 1, 1, 0.0, 1)}, "profile.max_jerk"),
    ({"profile": MotionProfile(0.1, 1, 1, 1, math.nan)}, "profile.max_snap"),
    ({"sample_time": 0.0}, "sample_time"),
    ({"sample_time": -1e-4}, "sample_time"),
    ({"duration": math.inf}, "duration"),
    ({"start_time": -0.1}, "start_time"),
    ({"axis": "w"}, "axis"),
    ({"duration": 2000.0}, "max_samples"),
    ({"duration": 1.7e308}, "duration"),
    ({"start_time": 1.7e308}, "start_time"),
    ({"sample_time": 5e-324}, "sample_time"),
    ({"profile": MotionProfile(0.2, 0.3, 7.5, 250.0, 5e-324)}, "profile"),
    ({"profile": MotionProfile(5e-324, 0.3, 7.5, 250.0, 2e4)}, "profile"),
    ({"profile": MotionProfile(0.2, 1e-300, 7.5, 250.0, 2e4)}, "max_samples"),
    ({"profile": MotionProfile(5.0, 0.1, 1, 10, 100), "duration": 2.5}, "does not fit"),
])
def test_bad_input_names_the_field(kwargs, field):
    args = {"profile": MotionProfile(0.2, 0.3, 7.5, 250.0, 2e4), **kwargs}
    with pytest.raises(ProfileError, match=field.replace(".", r"\.")):
        generate_trajectory(**args)


def test_a_move_without_a_constant_velocity_phase_is_measured_at_rest_after_it():
    """A 1 mm move never reaches a constant velocity: its window is the rest after it
    (not an empty window the sim would refuse); with nothing after it, a clear error."""
    t = generate_trajectory(MotionProfile(0.001, 0.3, 7.5, 250.0, 2e4), start_time=0.1)
    assert t.phase_durations[3] == 0.0
    window = t.constant_velocity_mask()
    move = round(t.move_time / TS)
    assert window.sum() == t.n_samples - round(0.1 / TS) - move  # from the move's end on
    assert np.all(t.velocity[window] == 0.0) and np.all(t.position[window] == 0.001)
    assert t.constant_velocity_end == pytest.approx(t.n_samples * TS)
    with pytest.raises(ProfileError, match="never reaches a constant velocity"):
        generate_trajectory(MotionProfile(0.001, 0.3, 7.5, 250.0, 2e4),
                            duration=(move + 1) * TS)
