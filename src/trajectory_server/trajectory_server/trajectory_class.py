"""The trajectory class: a grid over the 5 profile parameters with a seeded train/test split.

Ids are stable for a given class file: ``train-0000``.. in grid order of the training
members, ``test-0000``.. likewise; ``all`` lists train then test.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from tail_ilc_common.trajectory import MotionProfile, Trajectory
from trajectory_server.fourth_order import ProfileError, phase_timing
from trajectory_server.generate import generate_trajectory, sample_count

GRID_FIELDS = ("displacement", "max_velocity", "max_acceleration", "max_jerk", "max_snap")
SET_NAMES = ("train", "test", "all")


@dataclass(frozen=True)
class ClassMember:
    id: str
    profile: MotionProfile


class TrajectoryClass:
    """The members of the class and how to sample them."""

    def __init__(self, config: dict, source: str = "<dict>"):
        self.source = source  # where the config came from (a path), for messages
        try:
            self.axis = str(config.get("axis", "x"))
            self.sample_time = float(config["sample_time"])
            self.duration = float(config["duration"])
            self.start_time = float(config["start_time"])
            self.min_constant_velocity = float(config["min_constant_velocity"])
            axes = [np.linspace(float(config["grid"][f]["min"]), float(config["grid"][f]["max"]),
                                int(config["grid"][f]["count"])) for f in GRID_FIELDS]
            test_count = int(config["split"]["test_count"])
            seed = int(config["split"]["seed"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{source}: malformed trajectory class ({exc!r})") from exc
        grid = [MotionProfile(*map(float, values)) for values in itertools.product(*axes)]
        if not 0 < test_count < len(grid):
            raise ValueError(f"{source}: split.test_count {test_count} must be in "
                             f"1..{len(grid) - 1}")
        order = np.random.default_rng(seed).permutation(len(grid))
        test_idx = np.sort(order[:test_count])
        train_idx = np.sort(order[test_count:])
        self._sets = {
            "train": [ClassMember(f"train-{i:04d}", grid[g]) for i, g in enumerate(train_idx)],
            "test": [ClassMember(f"test-{i:04d}", grid[g]) for i, g in enumerate(test_idx)],
        }
        self._sets["all"] = self._sets["train"] + self._sets["test"]
        self._by_id = {m.id: m for m in self._sets["all"]}

    @classmethod
    def from_yaml(cls, path: str | Path) -> TrajectoryClass:
        with open(path, encoding="utf-8") as stream:
            return cls(yaml.safe_load(stream), source=str(path))

    @classmethod
    def installed(cls) -> TrajectoryClass:
        """The class of the installed ``share/trajectory_server/config/trajectory_class.yaml``."""
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory("trajectory_server"))
        return cls.from_yaml(share / "config" / "trajectory_class.yaml")

    @property
    def set_names(self) -> tuple[str, ...]:
        return tuple(self._sets)

    def members(self, name: str) -> list[ClassMember]:
        if name not in self._sets:
            raise KeyError(f"unknown set name {name!r}; known sets: {', '.join(self._sets)}")
        return self._sets[name]

    def trajectory(self, member: ClassMember | str) -> Trajectory:
        """The sampled trajectory of a member (or of a member id)."""
        if isinstance(member, str):
            if member not in self._by_id:
                raise KeyError(f"unknown trajectory id {member!r}")
            member = self._by_id[member]
        return generate_trajectory(member.profile, axis=self.axis, duration=self.duration,
                                   sample_time=self.sample_time, start_time=self.start_time,
                                   trajectory_id=member.id)

    def validate(self) -> None:
        """Raise ProfileError unless every member fits and scans >= min_constant_velocity."""
        n = sample_count(self.duration, self.sample_time)
        start = int(round(self.start_time / self.sample_time))
        for member in self._sets["all"]:
            timing = phase_timing(*member.profile.as_tuple(), self.sample_time)
            if start + timing.move_samples > n - 1:
                raise ProfileError(f"{member.id} {member.profile}: move time "
                                   f"{timing.move_time:.4f} s does not fit in the trial")
            window = timing.durations[3]
            if window < self.min_constant_velocity - 1e-12:
                raise ProfileError(
                    f"{member.id} {member.profile}: constant-velocity window {window:.4f} s "
                    f"< min_constant_velocity {self.min_constant_velocity} s")
