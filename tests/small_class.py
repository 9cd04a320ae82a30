"""A small expert dataset, built in seconds with the simulator core and the ILC core:
36 training trajectories and 8 held-out ones drawn from the class, learned in x."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ilc_expert.frequency_ilc import ILCSettings
from ilc_expert.learning import Learner
from ilc_expert.offline import core_trial_runner
from mmpa_sim.closed_loop import ClosedLoopSimulator
from mmpa_sim.parameters import load_parameters
from tail_ilc_common.dataset import ExpertDatasetWriter, ExpertRecord
from trajectory_server.trajectory_class import TrajectoryClass

ROOT = Path(__file__).resolve().parents[1]
CLASS = TrajectoryClass.from_yaml(ROOT / "src/trajectory_server/config/trajectory_class.yaml")
PARAMS = load_parameters(ROOT / "src/mmpa_sim/config/mmpa.yaml")


def learn(sim, traj, seed):
    learner = Learner(PARAMS, {0: traj})
    res = learner.learn(core_trial_runner(sim, traj, seed * 100), max_trials=8, tolerance=1e-10)
    return ExpertRecord.for_trajectory(
        traj, learned=res.learned[0],
        applied=res.applied[0], error=res.error[0],
        peak_history=np.array([h[0] for h in res.history]), trials=res.trials,
        best_trial=res.best_trial, converged=res.converged,
        certificate=res.certificates[0].value)


def build(root: Path, name: str, ids: list[str]) -> Path:
    sim = ClosedLoopSimulator(PARAMS)
    ilc = ILCSettings()
    writer = ExpertDatasetWriter(root / name, {"set": name, "mode": "correction",
                                               "q_cutoff_hz": ilc.q_cutoff_hz,
                                               "q_order": ilc.q_order})
    for i, traj_id in enumerate(ids):
        writer.write(learn(sim, CLASS.trajectory(traj_id), i))
    return root / name


def build_small_class(root: Path) -> tuple[Path, Path]:
    train_ids = [m.id for m in CLASS.members("train")[::17]][:36]
    test_ids = [m.id for m in CLASS.members("test")[::5]][:8]
    return build(root, "train", train_ids), build(root, "test", test_ids)
