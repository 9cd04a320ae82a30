"""A RunTrial request turned into the simulator's arrays, or a TrialInputError that
names the bad field and the limit. Works on the message objects, needs no rclpy."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmpa_sim.parameters import N_DOF
from tail_ilc_common.conversions import from_float64_field
from tail_ilc_common.trajectory import AXES


class TrialInputError(ValueError):
    """A request the simulator refuses; the message names the field."""


@dataclass
class TrialInputs:
    reference: np.ndarray        # (6, n) setpoints, non-moving axes 0 [m | rad]
    feedforward: np.ndarray      # (6, n) [N | N m]
    moving: list[int]            # DOF indices of the references, in request order
    trajectory_id: str
    window: tuple[float, float]  # constant-velocity window of the first reference [s]


def _finite(name: str, values: np.ndarray) -> None:
    if not np.all(np.isfinite(values)):
        bad = int(np.argmax(~np.isfinite(values)))
        raise TrialInputError(f"{name}: non-finite value {values[bad]!r} at sample {bad}")


def parse_trial_request(request, sample_time: float, max_samples: int) -> TrialInputs:
    """Validate references and feedforward of a RunTrial request; build (6, n) arrays."""
    refs = list(request.references)
    if not refs:
        raise TrialInputError("references: at least one Trajectory is needed")
    n = len(refs[0].position)
    moving: list[int] = []
    reference = None
    for i, ref in enumerate(refs):
        name = f"references[{i}]"
        if ref.axis not in AXES:
            raise TrialInputError(f"{name}.axis: {ref.axis!r} is not one of {' '.join(AXES)}")
        dof = AXES.index(ref.axis)
        if dof in moving:
            raise TrialInputError(f"{name}.axis: axis {ref.axis} appears twice")
        if not abs(ref.sample_time - sample_time) <= 1e-9 * sample_time:
            raise TrialInputError(f"{name}.sample_time: {ref.sample_time!r} s is not the "
                                  f"plant's sample time {sample_time} s")
        if len(ref.position) != n:
            raise TrialInputError(f"{name}.position: {len(ref.position)} samples, but "
                                  f"references[0] has {n}")
        if n < 2:
            raise TrialInputError(f"{name}.position: {n} samples, at least 2 are needed")
        if n > max_samples:
            raise TrialInputError(f"{name}.position: {n} samples exceed the limit "
                                  f"max_samples = {max_samples}")
        if reference is None:
            reference = np.zeros((N_DOF, n))
        reference[dof] = from_float64_field(ref.position)
        _finite(f"{name}.position", reference[dof])
        for signal in ("velocity", "acceleration", "jerk", "snap"):
            values = from_float64_field(getattr(ref, signal))
            if len(values) not in (0, n):  # the derivatives are optional for the sim
                raise TrialInputError(f"{name}.{signal}: {len(values)} samples, position "
                                      f"has {n}")
            _finite(f"{name}.{signal}", values)
        moving.append(dof)
    first = refs[0]
    window = (float(first.constant_velocity_start), float(first.constant_velocity_end))
    if not (np.isfinite(window).all() and 0 <= window[0] < window[1] <= n * sample_time):
        raise TrialInputError(
            f"references[0].constant_velocity_start/end: window {window} s must satisfy "
            f"0 <= start < end <= {n * sample_time:.6g} s")
    feedforward = np.zeros((N_DOF, n))
    seen: set[int] = set()
    for i, ff in enumerate(request.feedforward):
        name = f"feedforward[{i}]"
        if ff.axis not in AXES or AXES.index(ff.axis) not in moving:
            raise TrialInputError(f"{name}.axis: {ff.axis!r} matches no reference axis "
                                  f"({' '.join(AXES[d] for d in moving)})")
        dof = AXES.index(ff.axis)
        if dof in seen:
            raise TrialInputError(f"{name}.axis: axis {ff.axis} appears twice")
        if len(ff.force) != n:
            raise TrialInputError(f"{name}.force: {len(ff.force)} samples, the references "
                                  f"have {n}")
        if ff.sample_time and not abs(ff.sample_time - sample_time) <= 1e-9 * sample_time:
            raise TrialInputError(f"{name}.sample_time: {ff.sample_time!r} s is not the "
                                  f"plant's sample time {sample_time} s")
        feedforward[dof] = from_float64_field(ff.force)
        _finite(f"{name}.force", feedforward[dof])
        seen.add(dof)
    return TrialInputs(reference, feedforward, moving, first.id, window)
