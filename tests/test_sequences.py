"""Tasks of a planar stage as trajectories (no ROS): moves from any start, in either
direction, holds, sequences with dwells, every scanning window and no window of a
sample or two, the stroke."""
import numpy as np
import pytest

from tail_ilc_core.trajectory import MotionProfile, task_windows
from trajectory_server.fourth_order import ProfileError
from trajectory_server.generate import generate_sequence, generate_trajectory

TS = 120e-6
P = MotionProfile(0.15, 0.5, 10.0, 500.0, 5e4)


def test_a_move_from_a_start_position_in_either_direction():
    up = generate_trajectory(P, start_position=-0.1, start_time=0.1, duration=1.5)
    down = generate_trajectory(MotionProfile(-0.15, *P.as_tuple()[1:]), start_position=0.05,
                               start_time=0.1, duration=1.5)
    assert up.position[0] == -0.1 and up.position[-1] == pytest.approx(0.05, abs=1e-15)
    assert down.position[-1] == pytest.approx(-0.1, abs=1e-15)
    np.testing.assert_allclose(down.position - 0.05, -(up.position + 0.1), atol=1e-15)
    assert up.windows().shape == (1, 2) and up.constant_velocity_start > 0.1


def test_a_held_axis_rests_at_its_start_and_has_no_window():
    hold = generate_trajectory(MotionProfile(0.0, 0, 0, 0, 0), start_position=0.12,
                               duration=2.0)
    assert np.all(hold.position == 0.12) and not np.any(hold.velocity)
    assert not hold.constant_velocity_mask().any()
    with pytest.raises(ProfileError, match="give a duration"):
        generate_trajectory(MotionProfile(0.0, 0, 0, 0, 0))
    # in a task, the held axis adds no window: the moving axis' scan is measured
    move = generate_trajectory(P, duration=2.0, start_time=0.1)
    assert np.array_equal(task_windows([move, hold]), move.windows())


def test_a_sequence_scans_back_and_forth_with_dwells():
    back = MotionProfile(-0.15, *P.as_tuple()[1:])
    seq = generate_sequence([P, back, P], [0.1, 0.05, 0.0], start_position=-0.05,
                            start_time=0.1)
    windows = seq.windows()
    assert windows.shape == (3, 2) and np.all(np.diff(windows.ravel()) > 0)
    single = generate_trajectory(P, start_time=0.1, duration=1.0)
    n_move = round(single.move_time / TS)
    assert seq.move_time == pytest.approx((3 * n_move + round(0.15 / TS)) * TS)
    # each scan at constant velocity, alternating in sign; at rest where it dwells
    for (start, end), sign in zip(windows, (1, -1, 1), strict=True):
        k = slice(int(round(start / TS)) + 1, int(round(end / TS)) - 1)
        assert np.allclose(seq.velocity[k], seq.velocity[k][0])
        assert np.sign(seq.velocity[k][0]) == sign
    assert seq.position[-1] == pytest.approx(0.1, abs=1e-14)
    with pytest.raises(ProfileError, match="dwell_times: 2 given for 3 moves"):
        generate_sequence([P, back, P], [0.1, 0.1])
    with pytest.raises(ProfileError, match=r"moves\[1\]\.max_velocity"):
        generate_sequence([P, MotionProfile(0.1, -1, 1, 1, 1)], [])


def test_a_scan_shorter_than_min_scan_window_is_no_window_and_said_so():
    fast = MotionProfile(0.05, 0.9, 20.0, 2000.0, 2e5)    # a few ms at constant velocity
    seq = generate_sequence([P, fast], [0.1, 0.1], start_time=0.1, min_scan_window=0.02)
    assert len(seq.windows()) == 1
    assert seq.notes and "moves[1] scans for" in seq.notes[0]
    assert "min_scan_window 0.02" in seq.notes[0]
    mask = seq.constant_velocity_mask()
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate(([0], mask, [0])).astype(int))))
    assert runs[0] >= 0.02 / TS


def test_positions_outside_the_stroke_are_refused_by_name():
    with pytest.raises(ProfileError, match=r"position: x reaches 0\.25\d* m at t = .* outside "
                       r"the stroke \[-0.25, 0.25\] m"):
        generate_trajectory(MotionProfile(0.2, *P.as_tuple()[1:]), start_position=0.1,
                            duration=1.5, stroke=(-0.25, 0.25))
    ok = generate_trajectory(P, start_position=0.1, duration=1.5, stroke=(-0.25, 0.25))
    assert ok.position.max() == pytest.approx(0.25)
