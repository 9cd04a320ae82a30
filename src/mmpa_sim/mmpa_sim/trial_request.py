"""A RunTrial request turned into the simulator's arrays, or a TrialInputError that
names the bad field and the limit. Works on the message objects, needs no rclpy."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmpa_model.parameters import N_DOF
from mmpa_sim.errors import TrialInputError
from tail_ilc_common.conversions import from_float64_field
from tail_ilc_core.trajectory import AXES, DERIVATIVES, sample_count_problem


@dataclass
class TrialInputs:
    reference: np.ndarray        # (6, n) setpoints, non-moving axes 0 [m | rad]
    feedforward: np.ndarray      # (6, n) [N | N m]
    moving: list[int]            # DOF indices of the references, in request order
    trajectory_id: str
    windows: np.ndarray          # (k, 2) the scanning windows of every reference [s]


def _finite(name: str, values: np.ndarray) -> None:
    if not np.all(np.isfinite(values)):
        bad = int(np.argmax(~np.isfinite(values)))
        raise TrialInputError(f"{name}: non-finite value {values[bad]!r} at sample {bad}")


def _sample_time(name: str, value: float, sample_time: float) -> None:
    if not abs(value - sample_time) <= 1e-9 * sample_time:
        raise TrialInputError(f"{name}.sample_time: {value!r} s is not the plant's sample "
                              f"time {sample_time} s")


def _axis(name: str, axis: str, allowed: list[int], seen: list[int],
          allowed_are: str = "is not one of") -> int:
    """The DOF index of ``axis``: one of ``allowed``, not yet in ``seen``."""
    if axis not in AXES or AXES.index(axis) not in allowed:
        raise TrialInputError(f"{name}.axis: {axis!r} {allowed_are} "
                              f"{' '.join(AXES[d] for d in allowed)}")
    dof = AXES.index(axis)
    if dof in seen:
        raise TrialInputError(f"{name}.axis: axis {axis} appears twice")
    return dof


def _references(refs: list, sample_time: float, max_samples: int
                ) -> tuple[np.ndarray, list[int]]:
    """The (6, n) setpoints of the references and their DOFs, in request order."""
    n = len(refs[0].position)
    if problem := sample_count_problem("references[0].position", n, max_samples):
        raise TrialInputError(problem)
    reference = np.zeros((N_DOF, n))
    moving: list[int] = []
    for i, ref in enumerate(refs):
        name = f"references[{i}]"
        dof = _axis(name, ref.axis, list(range(N_DOF)), moving)
        _sample_time(name, ref.sample_time, sample_time)
        if len(ref.position) != n:
            raise TrialInputError(f"{name}.position: {len(ref.position)} samples, but "
                                  f"references[0] has {n}")
        reference[dof] = from_float64_field(ref.position)
        _finite(f"{name}.position", reference[dof])
        for signal in DERIVATIVES[1:]:
            values = from_float64_field(getattr(ref, signal))
            if len(values) not in (0, n):  # the derivatives are optional for the sim
                raise TrialInputError(f"{name}.{signal}: {len(values)} samples, position "
                                      f"has {n}")
            _finite(f"{name}.{signal}", values)
        moving.append(dof)
    return reference, moving


def _windows(refs: list, duration: float) -> np.ndarray:
    """The task's scanning windows [s]: every window of every reference (its
    constant_velocity_windows, or its first window alone when that list is empty), each
    inside the trial; none at all: the whole trial."""
    rows = []
    for i, ref in enumerate(refs):
        flat = from_float64_field(ref.constant_velocity_windows)
        if len(flat) % 2:
            raise TrialInputError(f"references[{i}].constant_velocity_windows: {len(flat)} "
                                  "values, must be start/end pairs")
        pairs = flat.reshape(-1, 2) if len(flat) else np.array(
            [[ref.constant_velocity_start, ref.constant_velocity_end]], dtype=float)
        for start, end in pairs:
            if not (np.isfinite([start, end]).all() and 0 <= start <= duration
                    and end <= duration):
                raise TrialInputError(
                    f"references[{i}].constant_velocity_windows: window ({start}, {end}) s "
                    f"must satisfy 0 <= start and end <= {duration:.6g} s")
            if end > start:
                rows.append((float(start), float(end)))
    return np.array(rows) if rows else np.array([[0.0, duration]])


def _stroke(reference: np.ndarray, moving: list[int], outside) -> None:
    """x and y of the references inside the plant's stroke (``outside`` names a breach)."""
    breach = outside(reference[0], reference[1])
    if breach:
        axis = breach.split(" ", 1)[0]
        index = moving.index(AXES.index(axis)) if AXES.index(axis) in moving else 0
        raise TrialInputError(f"references[{index}].position: {breach}")


def _feedforward(signals: list, moving: list[int], n: int, sample_time: float) -> np.ndarray:
    """The (6, n) feedforward [N | N m]; axes without a signal get zero."""
    feedforward = np.zeros((N_DOF, n))
    seen: list[int] = []
    for i, ff in enumerate(signals):
        name = f"feedforward[{i}]"
        dof = _axis(name, ff.axis, moving, seen, "matches no reference axis:")
        if len(ff.force) != n:
            raise TrialInputError(f"{name}.force: {len(ff.force)} samples, the references "
                                  f"have {n}")
        if ff.sample_time:
            _sample_time(name, ff.sample_time, sample_time)
        feedforward[dof] = from_float64_field(ff.force)
        _finite(f"{name}.force", feedforward[dof])
        seen.append(dof)
    return feedforward


def parse_trial_request(request, sample_time: float, max_samples: int,
                        outside_stroke=None) -> TrialInputs:
    """Validate references and feedforward of a RunTrial request; build (6, n) arrays.
    ``outside_stroke(x, y)``: what leaves the plant's stroke, or None."""
    refs = list(request.references)
    if not refs:
        raise TrialInputError("references: at least one Trajectory is needed")
    reference, moving = _references(refs, sample_time, max_samples)
    if outside_stroke is not None:
        _stroke(reference, moving, outside_stroke)
    n = reference.shape[1]
    windows = _windows(refs, n * sample_time)
    feedforward = _feedforward(list(request.feedforward), moving, n, sample_time)
    return TrialInputs(reference, feedforward, moving, refs[0].id, windows)
