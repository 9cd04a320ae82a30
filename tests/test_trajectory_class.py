"""The trajectory class of the paper: 660 = 618 train + 42 test, seeded, stable ids."""
import copy

import numpy as np
import pytest
import yaml
from conftest import ROOT

from trajectory_server.fourth_order import ProfileError, phase_timing
from trajectory_server.trajectory_class import TrajectoryClass

CLASS_FILE = ROOT / "src/trajectory_server/config/trajectory_class.yaml"


@pytest.fixture(scope="module")
def config():
    return yaml.safe_load(CLASS_FILE.read_text())


def test_sizes_ids_and_split(config):
    tc = TrajectoryClass(config)
    train, test, every = tc.members("train"), tc.members("test"), tc.members("all")
    assert (len(train), len(test), len(every)) == (618, 42, 660)
    assert [m.id for m in train[:2]] == ["train-0000", "train-0001"]
    assert test[-1].id == "test-0041"
    assert {m.profile for m in train}.isdisjoint({m.profile for m in test})
    assert len({m.profile for m in every}) == 660
    # Seeded: the same file gives the same split, another seed another split.
    again = TrajectoryClass(copy.deepcopy(config))
    assert [m.profile for m in again.members("test")] == [m.profile for m in test]
    other = copy.deepcopy(config)
    other["split"]["seed"] += 1
    assert [m.profile for m in TrajectoryClass(other).members("test")] != [m.profile for m in test]


def test_every_member_scans_at_least_0_2_s_and_fits(config):
    tc = TrajectoryClass(config)
    tc.validate()
    windows = [phase_timing(*m.profile.as_tuple(), tc.sample_time).durations[3]
               for m in tc.members("all")]
    assert min(windows) >= 0.2
    traj = tc.trajectory("test-0007")
    assert traj.n_samples == 20833 and traj.id == "test-0007"
    assert traj.constant_velocity_end <= 2.5
    # Distinct members have distinct signals (no duplicate between train and test).
    signals = {np.round(tc.trajectory(m).position[::500], 12).tobytes()
               for m in tc.members("test")}
    assert len(signals) == 42


def test_a_class_that_breaks_the_scan_window_is_refused(config):
    bad = copy.deepcopy(config)
    bad["grid"]["displacement"]["min"] = 0.02
    with pytest.raises(ProfileError, match="min_constant_velocity"):
        TrajectoryClass(bad).validate()
    with pytest.raises(KeyError, match="unknown set name"):
        TrajectoryClass(config).members("validation")
    broken = copy.deepcopy(config)
    del broken["grid"]["max_jerk"]
    with pytest.raises(ValueError, match="malformed"):
        TrajectoryClass(broken)


def test_the_planar_class_covers_the_stroke_both_signs_and_a_stages_speeds():
    """Tasks of every kind, drawn over the plant's stroke: starts and the other axis'
    offsets spread over it, moves of both signs up to 1 m/s and 20 m/s^2, every scan at
    least min_constant_velocity; the same file and stroke give the same tasks."""
    from trajectory_server.planar_class import PlanarClass

    path = ROOT / "src/trajectory_server/config/planar_class.yaml"
    pc = PlanarClass.from_yaml(path)
    train = pc.members("train")
    assert {m.kind for m in train} == {"single", "planar", "sequence"}
    assert [m.id for m in train[:2]] == ["train-0000", "train-0001"]
    tasks = [pc.task(m) for m in train[:120]]
    starts = np.array([[t.position[0] for t in task] for task in tasks])
    assert starts.min() < -0.2 and starts.max() > 0.2
    moves = [t.position[-1] - t.position[0] for task in tasks for t in task]
    assert min(moves) < -0.2 and max(moves) > 0.2
    assert max(np.abs(t.velocity).max() for task in tasks for t in task) > 0.8
    assert max(np.abs(t.acceleration).max() for task in tasks for t in task) > 15.0
    for task, member in zip(tasks, train, strict=False):
        assert [t.axis for t in task] == ["x", "y"] and all(t.id == member.id for t in task)
        assert np.all(np.abs(np.concatenate([t.position for t in task])) <= 0.24 + 1e-12)
        for t in task:
            w = t.windows()
            if member.axes[t.axis].moves and member.axes[t.axis].scanning:
                assert np.min(w[:, 1] - w[:, 0]) >= pc.min_constant_velocity - 1e-9
    sequences = [m for m in pc.members("sequence")]
    assert {len(m.axes[a].moves) for m in sequences for a in m.axes
            if m.axes[a].scanning} <= {3, 4, 5}
    again = PlanarClass.from_yaml(path)
    assert np.array_equal(again.task("test-0003")[1].position, pc.task("test-0003")[1].position)
    smaller = PlanarClass.from_yaml(path, (-0.1, 0.1, -0.1, 0.1))
    assert np.max(np.abs(smaller.task("train-0000")[0].position)) <= 0.09 + 1e-12


def test_a_drawn_planar_class_is_read_back_from_the_cache_the_same(tmp_path, monkeypatch):
    """The second load of a class reads the sets the first drew (class_cache.py), equal
    member by member; another stroke is another key; a corrupt cache file is drawn
    again."""
    from trajectory_server.planar_class import PlanarClass
    monkeypatch.setenv("TAIL_ILC_CACHE", str(tmp_path))
    path = ROOT / "src/trajectory_server/config/planar_class.yaml"
    first = PlanarClass.from_yaml(path)
    (cached,) = tmp_path.glob("planar_class-*.json")

    def drawn(*_args):
        raise AssertionError("drawn")
    monkeypatch.setattr(PlanarClass, "_draw", drawn)
    second = PlanarClass.from_yaml(path)
    for name in first.set_names:
        assert second.members(name) == first.members(name)
    with pytest.raises(AssertionError, match="drawn"):
        PlanarClass.from_yaml(path, stroke=(-0.2, 0.2, -0.2, 0.2))
    cached.write_text("{not json")
    with pytest.raises(AssertionError, match="drawn"):
        PlanarClass.from_yaml(path)


def test_a_task_fits_by_its_timing_as_by_its_samples():
    """The draw decides from the timing and the rest positions alone (``_fits``: nothing
    sampled) what sampling every signal decides: candidates of every kind drawn for the
    plant's stroke, judged against a narrower one (many leave it), agree one by one."""
    from trajectory_server.fourth_order import ProfileError
    from trajectory_server.planar_class import KINDS, Draw, PlanarClass, TaskMember

    path = ROOT / "src/trajectory_server/config/planar_class.yaml"
    wide = PlanarClass.from_yaml(path)
    narrow = PlanarClass.from_yaml(path, (-0.2, 0.22, -0.18, 0.2))
    spec = wide._spec(wide.config["sets"]["train"], wide.config)
    draw = Draw(wide.config, np.random.default_rng(7))
    outcomes = []
    for i in range(240):
        kind = KINDS[i % len(KINDS)]
        member = TaskMember(f"c{i}", kind, wide.duration, getattr(wide, f"_{kind}")(draw, spec))
        try:
            task = narrow.task(member)
            sampled = all(
                not (member.axes[t.axis].moves and member.axes[t.axis].scanning)
                or (not t.notes and np.min(np.diff(t.windows(), axis=1))
                    >= narrow.min_constant_velocity - 1e-12) for t in task)
            why = "fits" if sampled else "window"
        except ProfileError as exc:
            sampled, why = False, "stroke" if "stroke" in str(exc) else "timing"
        assert narrow._fits(member) == sampled, (member, why)
        outcomes.append(why)
    assert set(outcomes) == {"fits", "stroke", "timing", "window"}, outcomes
