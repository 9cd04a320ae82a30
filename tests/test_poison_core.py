"""Learning in service against a hostile participant, without ROS: a goal whose signals
are not one motion is refused, a task learned in one trial (or short of the noise
floor) never joins a dataset, and tasks that would pull the model away from what it
knew are quarantined or refused by the refit, however they got into the dataset."""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time

import numpy as np
import pytest
from small_class import PARAMS, PLANAR, ROOT

from ilc_expert.admission import admission_problem
from ilc_expert.learning import Learner
from ilc_expert.offline import core_trial_runner
from mmpa_model.closed_loop import ClosedLoopSimulator
from tail_ilc_bringup.lab_day import Lab, changed_plant
from tail_ilc_core.config import load_defaults
from tail_ilc_core.reference_check import reference_problem
from tail_ilc_core.trajectory import AXES
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_ff.serving.refit_guard import disagreeing, folds

SERVER = load_defaults(ROOT / "src/tail_ilc_ff/config/server.yaml")
EXPERT = load_defaults(ROOT / "src/ilc_expert/config/expert.yaml")
NEW = [PLANAR.task(m) for m in PLANAR.members("test")[8:30]]   # not in the small datasets
SIGMA = {d: PARAMS.noise_rms[d] for d in (0, 1)}
CHANGE = {"mass_factor": 1.06, "wrench_amplitude_factor": 1.3, "wrench_phase_shift_rad": 0.3}


def scaled(task, factor: float = 10.0):
    """The task with acceleration, jerk and snap x ``factor``: the position of one motion,
    the derivatives of another."""
    return [dataclasses.replace(t, id=f"{t.id}.forged", acceleration=factor * t.acceleration,
                                jerk=factor * t.jerk, snap=factor * t.snap) for t in task]


def test_a_reference_whose_derivatives_are_not_its_positions_is_named():
    for task in NEW[:6]:
        for t in task:
            assert reference_problem(t.signals(), t.sample_time, "references[0]") is None
    forged = scaled(NEW[0])[0]
    problem = reference_problem(forged.signals(), forged.sample_time, "references[0]")
    assert problem.startswith("references[0].acceleration: its integral leaves velocity")
    assert "limit 0.05" in problem
    moving = dataclasses.replace(NEW[0][0], velocity=NEW[0][0].velocity + 0.01)
    problem = reference_problem(moving.signals(), moving.sample_time, "references[1]")
    assert problem.startswith("references[1].")  # not the position's derivative, or not at rest


def test_a_task_joins_only_when_the_sims_error_reached_its_noise_floor():
    task = NEW[1]
    refs = {AXES.index(t.axis): t for t in task}
    sim_runner = core_trial_runner(ClosedLoopSimulator(PARAMS), task, 11)
    full = Learner(PARAMS, refs).learn(sim_runner, 6, 0.0, patience=10)
    limits = (int(EXPERT["append_min_trials"]), float(EXPERT["append_noise_factor"]))
    assert admission_problem(full, SIGMA, PARAMS.fingerprint, *limits) is None
    one = Learner(PARAMS, refs).learn(sim_runner, 1, 0.0)     # the client's trial 0 alone
    assert "1 trial(s) run" in admission_problem(one, SIGMA, PARAMS.fingerprint, *limits)
    two = Learner(PARAMS, refs).learn(sim_runner, 3, 1.0)      # stops on a huge tolerance
    assert full.best_peak < two.best_peak or two.best_peak < 10 * SIGMA[0]
    far = dataclasses.replace(full, history=[{d: 100 * SIGMA[d] for d in refs}] * full.trials)
    assert "not converged" in admission_problem(far, SIGMA, PARAMS.fingerprint, *limits)
    assert "plant fingerprint" in admission_problem(full, SIGMA, "", *limits)
    assert "noise rms" in admission_problem(full, {0: 0.0, 1: 0.0}, PARAMS.fingerprint,
                                            *limits)


def test_the_guards_folds_and_disagreement_are_what_they_say():
    ids = [f"t{i:02d}" for i in range(12)]
    assert folds(ids) == [ids[f::5] for f in range(5)]
    assert folds(["a", "b"]) == [["a"], ["b"]] and folds([]) == []
    assert disagreeing({"a": 10.0, "b": 10.0, "c": 1.0}, {"a": 10.0, "b": 1.0, "c": 10.0},
                       1.0, 5.0) == ["a"]
    assert disagreeing({"a": 10.0}, {"a": 10.0}, None, 5.0) == []


def lab(small_model, dataset, tmp_path) -> Lab:
    from ilc_expert.settings import ilc_manifest, ilc_settings
    copy = tmp_path / "lab"
    shutil.copytree(dataset, copy)
    return Lab(load_models(small_model).models, copy, PARAMS, PARAMS, ilc_settings(EXPERT),
               EXPERT["mode"], ilc_manifest(EXPERT, PARAMS), SERVER)


def forge(day: Lab, tasks, kind: str, seed: int) -> list[str]:
    """Records no honest expert writes, appended straight to the dataset: ``scaled``, the
    attack of four learn goals (acceleration, jerk, snap x10, the served answer applied
    in one trial); ``lie``, real references whose learned signal is 3x the served
    answer (they agree with each other, not with the plant)."""
    ids = []
    for i, task in enumerate(tasks):
        answer = day.serve(task)[0]
        refs = scaled(task) if kind == "scaled" else [
            dataclasses.replace(t, id=f"{t.id}.lie") for t in task]
        initial = answer if kind == "scaled" else {d: 3 * f for d, f in answer.items()}
        learner = Learner(PARAMS, {AXES.index(t.axis): t for t in refs}, day.ilc, day.mode)
        result = learner.learn(core_trial_runner(day.sim, task, seed + i), 1, 0.0,
                               initial=initial)
        day.append(refs, result, "learn")
        ids.append(refs[0].id)
    return ids


@pytest.mark.parametrize("kind,adapt", [("scaled", False), ("lie", False), ("scaled", True)],
                         ids=["scaled derivatives", "coherent lies", "scaled, adapt_since set"])
def test_forged_tasks_in_the_dataset_change_nothing_and_honest_ones_still_refit(
        small_model, small_datasets, tmp_path, kind, adapt):
    """However forged tasks got into the dataset, the refit keeps the model: tasks that
    are not one motion are quarantined when read; tasks that agree with each other but
    not with what the model knew fail the old tasks' held-out check. Honest tasks after
    them still refit (with adapt_since set from the domain, too)."""
    day = lab(small_model, small_datasets[0], tmp_path)
    before = {a: m.students["basis_ff"].coefficients.copy() for a, m in day.models.items()}
    since = time.time() - 1.0 if adapt else 0.0
    forged = forge(day, NEW[:4], kind, 40)
    summary = day.refit(since)
    assert not summary["accepted"], summary["message"]
    assert all(np.array_equal(day.models[a].students["basis_ff"].coefficients, before[a])
               for a in before)
    if kind == "scaled":
        assert set(summary["quarantined"]) == set(forged), summary
    else:
        assert "worse on the old tasks" in summary["message"] or set(
            summary["quarantined"]) == set(forged), summary["message"]
    if adapt:                                      # the plant did change: adapt follows
        day.change_plant(changed_plant(PARAMS, CHANGE))
    for i, task in enumerate(NEW[4:8]):            # honest, warm, converged
        day.append(task, day.learn(task, 4, True, 60 + 20 * i, tolerance=0.0), "learn")
    honest = day.refit(since)
    assert set(honest["quarantined"]) <= set(forged), honest
    if adapt:
        assert honest["accepted"], honest["message"]
    else:   # judged on its merits: the guard lets honest tasks of the same plant through
        assert all(r <= 1.1 for r in honest["old_ratio"].values()), honest["message"]


def test_a_model_whose_files_are_not_their_size_is_refused_before_it_is_read(small_model,
                                                                            tmp_path):
    from tail_ilc_ff.models.model import ModelError, read_model
    from tail_ilc_ff.models.model_set import save_models
    save_models(tmp_path / "m", load_models(small_model).models)
    tensors = tmp_path / "m" / "x" / "tensors.pt"
    os.truncate(tensors, 2**30)           # 1 GiB, sparse: nothing of it is read
    with pytest.raises(ModelError, match="bytes, model.json names tensors_bytes"):
        read_model(tmp_path / "m" / "x")
    big = tmp_path / "m" / "y" / "model.json"
    os.truncate(big, 2**27)
    with pytest.raises(ModelError, match="model.json: 134217728 bytes, more than"):
        read_model(tmp_path / "m" / "y")


def test_a_dataset_refuses_links_that_leave_it_and_values_no_stage_has(small_datasets,
                                                                        tmp_path):
    from expert_dataset.dataset import (
        check_manifest,
        dataset_ids,
        read_dataset_directory,
        read_record,
    )
    train, test = small_datasets
    copy = tmp_path / "d"
    shutil.copytree(train, copy)
    outside = next((test / "trajectories").glob("*.npz"))
    (copy / "trajectories" / f"{outside.stem}.npz").symlink_to(outside)
    with pytest.raises(ValueError, match="a symlink; a record lives in its dataset"):
        read_dataset_directory(copy)
    linked = tmp_path / "linked"
    linked.mkdir()
    shutil.copy(train / "manifest.json", linked / "manifest.json")
    (linked / "trajectories").symlink_to(test / "trajectories")
    with pytest.raises(ValueError, match="trajectories: a symlink"):
        dataset_ids(linked)
    manifest = json.loads((train / "manifest.json").read_text())
    for key, value in (("q_cutoff_hz", 1e308), ("q_order", 1e6), ("max_trials", 1e30)):
        with pytest.raises(ValueError, match=f"{key} .* must be a number in"):
            check_manifest({**manifest, key: value}, "manifest.json")
    record = read_record(next((train / "trajectories").glob("*.npz")))
    record.learned["x"] = record.learned["x"] + 1e11
    with pytest.raises(ValueError, match="x learned.* is not a finite value of at most 100000"):
        record.check()
