"""The paper's trajectory class: a grid over the 5 profile parameters with a seeded
train/test split, and evaluation sets drawn at random inside the grid's bounds (off the grid).

Ids are stable for a given class file: ``train-0000``.. in grid order of the training
members, ``test-0000``.. likewise; ``all`` lists train then test; an evaluation set
``<name>-0000``.. in the order drawn. An evaluation set may give its members other
trial durations than the class's (``durations``, used in turn); a drawn profile that
does not fit its duration, or scans for less than ``min_constant_velocity``, is drawn
again. Any member can be sampled on any axis.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from tail_ilc_core.trajectory import MotionProfile, Trajectory
from trajectory_server.fourth_order import ProfileError, phase_timing
from trajectory_server.generate import generate_trajectory, sample_count

GRID_FIELDS = ("displacement", "max_velocity", "max_acceleration", "max_jerk", "max_snap")


@dataclass(frozen=True)
class ClassMember:
    id: str
    profile: MotionProfile
    duration: float | None = None   # [s]; None = the class's


def _fits(profile: MotionProfile, sample_time: float, duration: float, start_time: float,
          min_window: float) -> bool:
    timing = phase_timing(*profile.as_tuple(), sample_time)
    start = int(round(start_time / sample_time))
    return (start + timing.move_samples <= sample_count(duration, sample_time) - 1
            and timing.durations[3] >= min_window - 1e-12)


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
            bounds = [(float(config["grid"][f]["min"]), float(config["grid"][f]["max"]))
                      for f in GRID_FIELDS]
            axes = [np.linspace(lo, hi, int(config["grid"][f]["count"]))
                    for (lo, hi), f in zip(bounds, GRID_FIELDS, strict=True)]
            test_count = int(config["split"]["test_count"])
            seed = int(config["split"]["seed"])
            evaluation = {str(name): (int(e["count"]), int(e["seed"]),
                                      [float(d) for d in e.get("durations", [self.duration])])
                          for name, e in (config.get("evaluation_sets") or {}).items()}
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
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
        for name, (count, set_seed, durations) in evaluation.items():
            if name in self._sets or not name.isidentifier():
                raise ValueError(f"{source}: evaluation set name {name!r} is taken or not a "
                                 "plain name")
            self._sets[name] = self._draw(name, count, set_seed, durations, bounds)
        self._by_id = {m.id: m for members in self._sets.values() for m in members}

    def _draw(self, name: str, count: int, seed: int, durations: list[float],
              bounds: list[tuple[float, float]]) -> list[ClassMember]:
        """``count`` profiles uniform inside ``bounds``, durations in turn; each fits."""
        rng = np.random.default_rng(seed)
        members: list[ClassMember] = []
        for _ in range(1000 * max(count, 1)):
            if len(members) == count:
                return members
            duration = durations[len(members) % len(durations)]
            profile = MotionProfile(*(float(rng.uniform(lo, hi)) for lo, hi in bounds))
            if _fits(profile, self.sample_time, duration, self.start_time,
                     self.min_constant_velocity):
                members.append(ClassMember(f"{name}-{len(members):04d}", profile,
                                           None if duration == self.duration else duration))
        raise ValueError(f"{self.source}: evaluation set {name!r}: no {count} profiles inside "
                         f"the grid's bounds fit durations {durations} s")

    @classmethod
    def from_yaml(cls, path: str | Path) -> TrajectoryClass:
        with open(path, encoding="utf-8") as stream:
            return cls(yaml.safe_load(stream), source=str(path))

    @property
    def set_names(self) -> tuple[str, ...]:
        return tuple(self._sets)

    def members(self, name: str) -> list[ClassMember]:
        if name not in self._sets:
            raise KeyError(f"unknown set name {name!r}; known sets: {', '.join(self._sets)}")
        return self._sets[name]

    def trajectory(self, member: ClassMember | str, axis: str | None = None) -> Trajectory:
        """The sampled trajectory of a member (or of a member id), on ``axis`` (default
        the class's)."""
        if isinstance(member, str):
            if member not in self._by_id:
                raise KeyError(f"unknown trajectory id {member!r}")
            member = self._by_id[member]
        return generate_trajectory(member.profile, axis=axis or self.axis,
                                   duration=member.duration or self.duration,
                                   sample_time=self.sample_time, start_time=self.start_time,
                                   trajectory_id=member.id)

    def task(self, member: ClassMember | str, axis: str | None = None) -> list[Trajectory]:
        """The member as a task: its one trajectory (the other axes rest at 0)."""
        return [self.trajectory(member, axis)]

    def validate(self) -> None:
        """Raise ProfileError unless every member fits and scans >= min_constant_velocity."""
        for member in self._by_id.values():
            duration = member.duration or self.duration
            if not _fits(member.profile, self.sample_time, duration, self.start_time,
                         self.min_constant_velocity):
                timing = phase_timing(*member.profile.as_tuple(), self.sample_time)
                raise ProfileError(
                    f"{member.id} {member.profile}: move time {timing.move_time:.4f} s in "
                    f"{duration} s or constant-velocity window {timing.durations[3]:.4f} s "
                    f"< min_constant_velocity {self.min_constant_velocity} s")


def load_class(path: str | Path, stroke=None):
    """The class of a file, every member checked to fit: a planar task class (``kind:
    planar``, drawn over ``stroke`` [x_min, x_max, y_min, y_max] m, each task checked as
    it is drawn) or the paper's grid of one-axis moves (validated here)."""
    from trajectory_server.planar_class import PlanarClass

    with open(path, encoding="utf-8") as stream:
        config = yaml.safe_load(stream)
    if isinstance(config, dict) and config.get("kind") == "planar":
        return PlanarClass(config, stroke, str(path))
    paper_class = TrajectoryClass(config, source=str(path))
    paper_class.validate()
    return paper_class


def class_file(name: str) -> Path:
    """config/<name> of the installed trajectory_server (or of the source tree)."""
    from tail_ilc_core.config import config_file

    return config_file("trajectory_server", name, __file__)

