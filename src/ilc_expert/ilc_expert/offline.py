"""ILC trials against the simulator core, without ROS: for design checks, tests and
quick studies (the node and build_dataset run the same ILC through the sim's service)."""
from __future__ import annotations

import numpy as np

from ilc_expert.learning import TrialFailed, TrialOutcome
from mmpa_model.closed_loop import ClosedLoopSimulator
from tail_ilc_core.trajectory import AXES, Trajectory, task_windows, windows_mask


def core_trial_runner(sim: ClosedLoopSimulator, traj: Trajectory | list[Trajectory],
                      seed_base: int = 0):
    """A ``run_trial(applied, k)`` for ``Learner.learn`` on a task (a trajectory, or the
    trajectories of its axes): trial k with the applied feedforward, sensor noise seeded
    with ``seed_base + k``, the errors in the task's scanning windows."""
    task = traj if isinstance(traj, list) else [traj]
    window = windows_mask(task[0].n_samples, task[0].sample_time, task_windows(task))
    positions = {AXES.index(t.axis): t.position for t in task}

    def run(applied: dict[int, np.ndarray], k: int) -> TrialOutcome:
        s, metrics = sim.task_trial(positions, applied, window, seed_base + k)
        if s.diverged_at is not None:
            raise TrialFailed(f"diverged at sample {s.diverged_at}")
        return TrialOutcome({d: s.error[d] for d in positions},
                            {d: m.peak_error_constant_velocity for d, m in metrics.items()})

    return run
