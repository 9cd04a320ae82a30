"""ILC trials against the simulator core, without ROS: for design checks, tests and
quick studies (the node and build_dataset run the same ILC through the sim's service)."""
from __future__ import annotations

import numpy as np

from ilc_expert.learning import TrialFailed, TrialOutcome
from mmpa_model.closed_loop import ClosedLoopSimulator
from tail_ilc_common.trajectory import AXES, Trajectory


def core_trial_runner(sim: ClosedLoopSimulator, traj: Trajectory, seed_base: int = 0):
    """A ``run_trial(applied, k)`` for ``Learner.learn`` on the trajectory's axis: trial
    k of ``traj`` with the applied feedforward, sensor noise seeded with
    ``seed_base + k``."""
    window = traj.constant_velocity_mask()
    dof = AXES.index(traj.axis)

    def run(applied: dict[int, np.ndarray], k: int) -> TrialOutcome:
        s, m = sim.axis_trial(dof, traj.position, applied[dof], window, seed_base + k)
        if s.diverged_at is not None:
            raise TrialFailed(f"diverged at sample {s.diverged_at}")
        return TrialOutcome({dof: s.error[dof]}, {dof: m.peak_error_constant_velocity})

    return run
