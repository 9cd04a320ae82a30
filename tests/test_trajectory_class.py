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
