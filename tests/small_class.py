"""A small expert dataset, built in seconds with the simulator core and the ILC core:
36 training trajectories and 8 held-out ones drawn from the class, learned in x (or on
another axis, on another plant)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ilc_expert.dataset import ExpertDatasetWriter, ExpertRecord
from ilc_expert.frequency_ilc import ILCSettings
from ilc_expert.learning import Learner
from ilc_expert.offline import core_trial_runner
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import load_parameters
from tail_ilc_common.trajectory import AXES
from trajectory_server.trajectory_class import TrajectoryClass

ROOT = Path(__file__).resolve().parents[1]
CLASS = TrajectoryClass.from_yaml(ROOT / "src/trajectory_server/config/trajectory_class.yaml")
PARAMS = load_parameters(ROOT / "src/mmpa_model/config/mmpa.yaml")


def learn(sim, traj, seed, params=PARAMS):
    dof = AXES.index(traj.axis)
    learner = Learner(params, {dof: traj})
    res = learner.learn(core_trial_runner(sim, traj, seed * 100), max_trials=8, tolerance=1e-10)
    return ExpertRecord.for_trajectory(
        traj, learned=res.learned[dof],
        applied=res.applied[dof], error=res.error[dof],
        peak_history=np.array([h[dof] for h in res.history]), trials=res.trials,
        best_trial=res.best_trial, converged=res.converged,
        certificate=res.certificates[dof].value)


def build(root: Path, name: str, ids: list[str], params=PARAMS, axis: str = "x") -> Path:
    sim = ClosedLoopSimulator(params)
    ilc = ILCSettings.defaults()
    writer = ExpertDatasetWriter(root / name, {"set": name, "mode": "correction",
                                               "q_cutoff_hz": ilc.q_cutoff_hz,
                                               "q_order": ilc.q_order})
    for i, traj_id in enumerate(ids):
        writer.write(learn(sim, CLASS.trajectory(traj_id, axis), i, params))
    return root / name


def build_small_class(root: Path, axis: str = "x", every: int = 17) -> tuple[Path, Path]:
    """(train, test) datasets of ``axis``: every ``every``-th training trajectory (36 at
    most) and 8 test trajectories."""
    train_ids = [m.id for m in CLASS.members("train")[::every]][:36]
    test_ids = [m.id for m in CLASS.members("test")[::5]][:8]
    suffix = "" if axis == "x" else f"-{axis}"
    return (build(root, f"train{suffix}", train_ids, axis=axis),
            build(root, f"test{suffix}", test_ids, axis=axis))
