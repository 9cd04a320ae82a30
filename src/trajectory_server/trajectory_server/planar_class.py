"""The planar task class: what a planar stage runs, drawn at random over its stroke.

A member is a task: a trajectory for every planar axis (x and y) of one trial. Kinds:

* ``single``: one axis moves (either sign, from a start anywhere in the stroke), the
  other is held at an offset;
* ``planar``: both axes move at once, each with its own profile, start and start time;
* ``sequence``: step-and-scan: scans back and forth on one axis with dwells between
  them, the other axis stepping during each dwell.

Every move's profile is drawn inside the class's bounds (uniform, or log-uniform where
``log`` is set), every move scans at least ``min_constant_velocity`` and stays inside
the stroke (less ``stroke_margin``); a draw that does not fit is drawn again. The sets
(``sets``: train and test, ``evaluation_sets``: other kinds, move counts and
durations) are drawn with seeds of their own: the test set is unseen, the evaluation
sets go beyond it (one of them, with a ``displacement`` of its own, across the whole
stroke). Ids are ``<set>-0000``.. in the order drawn; the same file and
stroke give the same tasks (read back from class_cache.py after the first draw).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from tail_ilc_core.stroke import Stroke
from tail_ilc_core.trajectory import PLANAR_AXES, MotionProfile, Trajectory
from trajectory_server.class_cache import class_key, load_sets, save_sets
from trajectory_server.fourth_order import ProfileError, phase_timing
from trajectory_server.generate import generate_sequence, plan_sequence

KINDS = ("single", "planar", "sequence")
PROFILE_FIELDS = ("displacement", "max_velocity", "max_acceleration", "max_jerk", "max_snap")


@dataclass(frozen=True)
class AxisPlan:
    """One axis of a task: where it starts, its moves and the rest after each."""

    start_position: float                 # [m]
    start_time: float                     # [s] when its first move starts
    moves: tuple[MotionProfile, ...] = ()  # none: held at start_position
    dwell_times: tuple[float, ...] = ()   # [s] after each move
    scanning: bool = True                 # its constant-velocity phases are exposures


@dataclass(frozen=True)
class TaskMember:
    id: str
    kind: str
    duration: float                       # [s]
    axes: dict[str, AxisPlan] = field(default_factory=dict)

    @property
    def profile(self) -> MotionProfile:
        """The first move of the first moving axis (GetTrajectorySet's profiles)."""
        for plan in self.axes.values():
            if plan.moves:
                return plan.moves[0]
        return MotionProfile(0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SetSpec:
    count: int
    seed: int
    kinds: dict[str, float]
    durations: tuple[float, ...]
    sequence_moves: tuple[int, int]
    displacement: tuple[float, float] | None = None   # the set's own |displacement| [m]


class Draw:
    """Random moves inside the class's bounds."""

    def __init__(self, config: dict, rng: np.random.Generator):
        self.bounds = {f: (float(config["profile"][f]["min"]), float(config["profile"][f]["max"]),
                           bool(config["profile"][f].get("log", False)))
                       for f in PROFILE_FIELDS}
        self.step = (float(config["step"]["min"]), float(config["step"]["max"]))
        self.dwell = (float(config["dwell"]["min"]), float(config["dwell"]["max"]))
        self.rng = rng

    def value(self, name: str) -> float:
        lo, hi, log = self.bounds[name]
        if log:
            return float(math.exp(self.rng.uniform(math.log(lo), math.log(hi))))
        return float(self.rng.uniform(lo, hi))

    def profile(self, start: float, lo: float, hi: float, size: float | None = None,
                sign: float | None = None) -> MotionProfile:
        """A move from ``start`` that ends inside [lo, hi]; ``sign`` and ``size`` fixed
        when given (else drawn)."""
        size = self.value("displacement") if size is None else size
        if sign is None:
            sign = float(self.rng.choice([-1.0, 1.0]))
        smallest = self.bounds["displacement"][0]
        room = (hi - start) if sign > 0 else (start - lo)
        if room < smallest:
            sign = -sign
            room = (hi - start) if sign > 0 else (start - lo)
        if size > room:  # drawn again inside the room, not piled up at the edge
            size = float(self.rng.uniform(min(smallest, room), room))
        return MotionProfile(sign * size, *(self.value(f) for f in PROFILE_FIELDS[1:]))


def default_stroke() -> Stroke:
    """The default plant's stroke (mmpa_model's declaration: the one default there is)."""
    from mmpa_model.parameters import MMPAParameters
    from tail_ilc_core.declared import defaults
    return Stroke.of(defaults(MMPAParameters)["stroke"])


class PlanarClass:
    """The sets of planar tasks of a class file, and how to sample them."""

    def __init__(self, config: dict, stroke=None, source: str = "<dict>"):
        """``stroke``: [x_min, x_max, y_min, y_max] [m] (None: the default plant's)."""
        self.source = source
        try:
            self.sample_time = float(config["sample_time"])
            self.duration = float(config["duration"])
            self.start_time = float(config["start_time"])
            self.min_constant_velocity = float(config["min_constant_velocity"])
            margin = float(config["stroke_margin"])
            self.config = config
            Draw(config, np.random.default_rng(0))  # bounds readable
            specs = {name: self._spec(spec, config) for name, spec in config["sets"].items()}
            specs.update({name: self._spec(spec, config)
                          for name, spec in (config.get("evaluation_sets") or {}).items()})
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"{source}: malformed planar class ({exc!r})") from exc
        self.stroke = Stroke.of(stroke) if stroke is not None else default_stroke()
        stroke = self.stroke
        self.inner = {a: (lo + margin, hi - margin)
                      for a in PLANAR_AXES for lo, hi in [stroke.range(a)]}
        if any(lo >= hi for lo, hi in self.inner.values()):
            raise ValueError(f"{source}: stroke_margin {margin} m leaves no stroke of {stroke}")
        if "train" not in specs or "test" not in specs:
            raise ValueError(f"{source}: sets must name train and test")
        self.axis = "x"
        key = class_key(config, stroke)
        self._sets = load_sets(key, TaskMember, AxisPlan)
        if self._sets is None or set(self._sets) != set(specs):
            self._sets = {name: self._draw(name, spec) for name, spec in specs.items()}
            save_sets(key, self._sets)
        self._sets["all"] = self._sets["train"] + self._sets["test"]
        self._by_id = {m.id: m for members in self._sets.values() for m in members}

    def _spec(self, spec: dict, config: dict) -> SetSpec:
        kinds = {str(k): float(v) for k, v in (spec.get("kinds") or config["kinds"]).items()}
        if not kinds or set(kinds) - set(KINDS) or min(kinds.values()) < 0 \
                or sum(kinds.values()) <= 0:
            raise ValueError(f"kinds {kinds}: shares of {', '.join(KINDS)}")
        moves = spec.get("sequence_moves") or config["sequence_moves"]
        lo, hi = int(moves["min"]), int(moves["max"])
        if not 2 <= lo <= hi <= 20:
            raise ValueError(f"sequence_moves {lo}..{hi} must lie in 2..20")
        size = spec.get("displacement")
        if size is not None:
            size = (float(size["min"]), float(size["max"]))
            if not 0 < size[0] <= size[1]:
                raise ValueError(f"displacement {size}: 0 < min <= max expected")
        return SetSpec(int(spec["count"]), int(spec["seed"]), kinds,
                       tuple(float(d) for d in spec.get("durations", [config["duration"]])),
                       (lo, hi), size)

    @classmethod
    def from_yaml(cls, path: str | Path, stroke=None) -> PlanarClass:
        with open(path, encoding="utf-8") as stream:
            return cls(yaml.safe_load(stream), stroke, source=str(path))

    # ---- drawing -------------------------------------------------------------------
    def _draw(self, name: str, spec: SetSpec) -> list[TaskMember]:
        rng = np.random.default_rng(spec.seed)
        draw = Draw(self.config, rng)
        if spec.displacement is not None:
            draw.bounds["displacement"] = (*spec.displacement, False)
        kinds, shares = list(spec.kinds), np.array(list(spec.kinds.values()))
        members: list[TaskMember] = []
        for _ in range(200 * max(spec.count, 1)):
            if len(members) == spec.count:
                return members
            duration = spec.durations[len(members) % len(spec.durations)]
            kind = kinds[int(rng.choice(len(kinds), p=shares / shares.sum()))]
            member_id = f"{name}-{len(members):04d}"
            plan = getattr(self, f"_{kind}")(draw, spec)
            member = TaskMember(member_id, kind, duration, plan)
            if self._fits(member):
                members.append(member)
        raise ValueError(f"{self.source}: set {name!r}: could not draw {spec.count} tasks "
                         f"that fit {spec.durations} s and scan >= {self.min_constant_velocity} s")

    def _start(self, draw: Draw, axis: str) -> float:
        return float(draw.rng.uniform(*self.inner[axis]))

    def _single(self, draw: Draw, spec: SetSpec) -> dict[str, AxisPlan]:
        moving = str(draw.rng.choice(PLANAR_AXES))
        plans = {}
        for axis in PLANAR_AXES:
            start = self._start(draw, axis)
            moves = (draw.profile(start, *self.inner[axis]),) if axis == moving else ()
            plans[axis] = AxisPlan(start, self.start_time, moves, (0.0,) * len(moves))
        return plans

    def _planar(self, draw: Draw, spec: SetSpec) -> dict[str, AxisPlan]:
        plans = {}
        delays = [0.0, float(draw.rng.uniform(0.0, 0.3))]
        draw.rng.shuffle(delays)
        for axis, delay in zip(PLANAR_AXES, delays, strict=True):
            start = self._start(draw, axis)
            plans[axis] = AxisPlan(start, self.start_time + delay,
                                   (draw.profile(start, *self.inner[axis]),), (0.0,))
        return plans

    def _sequence(self, draw: Draw, spec: SetSpec) -> dict[str, AxisPlan]:
        """Scans on one axis, back and forth, each of the same length; the other axis
        steps (one sign) in every dwell between two scans."""
        scan_axis = str(draw.rng.choice(PLANAR_AXES))
        step_axis = PLANAR_AXES[1 - PLANAR_AXES.index(scan_axis)]
        n_moves = int(draw.rng.integers(spec.sequence_moves[0], spec.sequence_moves[1] + 1))
        lo, hi = self.inner[scan_axis]
        start = self._start(draw, scan_axis)
        first = draw.profile(start, lo, hi)
        scans = [MotionProfile(first.displacement * (-1) ** i, *first.as_tuple()[1:])
                 for i in range(n_moves)]
        step_lo, step_hi = self.inner[step_axis]
        step_start = self._start(draw, step_axis)
        step_sign = 1.0 if step_start < 0.5 * (step_lo + step_hi) else -1.0
        step_size = float(draw.rng.uniform(*draw.step))
        step = MotionProfile(step_sign * step_size, *(draw.value(f) for f in PROFILE_FIELDS[1:]))
        step_time = phase_timing(*step.as_tuple(), self.sample_time).move_time
        scan_time = phase_timing(*first.as_tuple(), self.sample_time).move_time
        # scan, dwell (the step inside it, with a margin each side), scan, ...
        margin = float(draw.rng.uniform(*draw.dwell))
        dwell = step_time + 2 * margin
        scan_plan = AxisPlan(start, self.start_time, tuple(scans), (dwell,) * n_moves)
        step_plan = AxisPlan(step_start, self.start_time + scan_time + margin,
                             (step,) * (n_moves - 1), (scan_time + 2 * margin,) * (n_moves - 1),
                             scanning=False)
        return {scan_axis: scan_plan, step_axis: step_plan}

    def _fits(self, member: TaskMember) -> bool:
        """Every axis' plan passes generate_sequence's checks and the stroke, and every
        scanning axis' windows last min_constant_velocity: decided from the timing alone
        (``plan_sequence``), no signal sampled."""
        try:
            plans = [(name, plan_sequence(moves, dwells, **kwargs))
                     for name, moves, dwells, kwargs in self._sequences(member)]
            for name, plan in plans:
                plan.check_stroke(self.stroke.range(name), name)
        except ProfileError:
            return False
        for name, plan in plans:
            windows = np.array(plan.windows or [(0.0, 0.0)])
            if member.axes[name].moves and member.axes[name].scanning and (
                    plan.notes or np.min(np.diff(windows, axis=1)) <
                    self.min_constant_velocity - 1e-12):
                return False
        return True

    # ---- access --------------------------------------------------------------------
    @property
    def set_names(self) -> tuple[str, ...]:
        return tuple(self._sets)

    def members(self, name: str) -> list[TaskMember]:
        if name not in self._sets:
            raise KeyError(f"unknown set name {name!r}; known sets: {', '.join(self._sets)}")
        return self._sets[name]

    def task(self, member: TaskMember | str, axis: str | None = None) -> list[Trajectory]:
        """Every axis' trajectory of a task (``axis`` is for single-axis classes: a
        planar task has its own axes), each under the task's id."""
        if isinstance(member, str):
            if member not in self._by_id:
                raise KeyError(f"unknown trajectory id {member!r}")
            member = self._by_id[member]
        return [generate_sequence(moves, dwells, stroke=self.stroke.range(name),
                                  trajectory_id=member.id, **kwargs)
                for name, moves, dwells, kwargs in self._sequences(member)]

    def _sequences(self, member: TaskMember):
        """(axis, moves, dwell_times, the other arguments of generate_sequence) of every
        axis of a task, in PLANAR_AXES order."""
        for name in sorted(member.axes, key=PLANAR_AXES.index):
            plan = member.axes[name]
            moves = list(plan.moves) or [MotionProfile(0.0, 0.0, 0.0, 0.0, 0.0)]
            yield name, moves, list(plan.dwell_times), {
                "axis": name, "duration": member.duration, "sample_time": self.sample_time,
                "start_time": plan.start_time, "start_position": plan.start_position,
                "min_scan_window": self.min_constant_velocity, "scanning": plan.scanning}

    def validate(self) -> None:
        """Raise ProfileError unless every member fits (drawing guarantees it)."""
        for member in self._by_id.values():
            if not self._fits(member):
                raise ProfileError(f"{member.id}: does not fit {member.duration} s or scans "
                                   f"< min_constant_velocity {self.min_constant_velocity} s")
