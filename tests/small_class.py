"""Small expert datasets, built in seconds with the simulator core and the ILC core:
tasks of the planar class (every axis of a trial, learned at once), or trajectories of
the paper's class on one axis, on a plant of one's choice."""
from __future__ import annotations

from pathlib import Path

from expert_dataset.dataset import ExpertDatasetWriter, expert_record
from ilc_expert.learning import Learner
from ilc_expert.offline import core_trial_runner
from ilc_expert.settings import ilc_manifest
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import load_parameters
from tail_ilc_core.config import load_defaults
from tail_ilc_core.trajectory import AXES
from trajectory_server.planar_class import PlanarClass
from trajectory_server.trajectory_class import TrajectoryClass

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src/trajectory_server/config"
CLASS = TrajectoryClass.from_yaml(CONFIG / "trajectory_class.yaml")
PARAMS = load_parameters(ROOT / "src/mmpa_model/config/mmpa.yaml")
PLANAR = PlanarClass.from_yaml(CONFIG / "planar_class.yaml", PARAMS.stroke)


def learn(sim, task: list, seed: int, params=PARAMS):
    """The expert record of a task (its trajectories), learned against the core."""
    refs = {AXES.index(t.axis): t for t in task}
    res = Learner(params, refs).learn(core_trial_runner(sim, task, seed * 100), max_trials=8,
                                      tolerance=1e-10)
    return expert_record(task[0].id, refs, res)


def manifest(name: str) -> dict:
    """A dataset's manifest as the expert with its defaults (config/expert.yaml) makes it."""
    values = load_defaults(ROOT / "src/ilc_expert/config/expert.yaml")
    return {"set": name, "axis": "class", **ilc_manifest(values, PARAMS),
            "max_trials": 8, "tolerance": 1e-10, "noise_seed": 0}


def build(root: Path, name: str, tasks: list[list], params=PARAMS) -> Path:
    sim = ClosedLoopSimulator(params)
    writer = ExpertDatasetWriter(root / name, manifest(name))
    for i, task in enumerate(tasks):
        writer.write(learn(sim, task, i, params))
    return root / name


def build_planar(root: Path, params=PARAMS, n_train: int = 48, n_test: int = 8
                 ) -> tuple[Path, Path]:
    """(train, test) datasets: the first tasks of the planar class's train and test sets,
    drawn over the plant's stroke."""
    tasks = PLANAR if params.stroke == PARAMS.stroke else PlanarClass.from_yaml(
        CONFIG / "planar_class.yaml", params.stroke)
    return (build(root, "train", [tasks.task(m) for m in tasks.members("train")[:n_train]],
                  params),
            build(root, "test", [tasks.task(m) for m in tasks.members("test")[:n_test]],
                  params))


def build_paper(root: Path, axis: str = "x", every: int = 31) -> tuple[Path, Path]:
    """(train, test) datasets of the paper's class on ``axis``: every ``every``-th
    training trajectory and 6 test trajectories."""
    train_ids = [m.id for m in CLASS.members("train")[::every]]
    test_ids = [m.id for m in CLASS.members("test")[::7]]
    suffix = "" if axis == "x" else f"-{axis}"
    return (build(root, f"train{suffix}", [CLASS.task(i, axis) for i in train_ids]),
            build(root, f"test{suffix}", [CLASS.task(i, axis) for i in test_ids]))
