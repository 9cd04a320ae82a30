"""Learning in service without ROS: the ILC warm-started from a served signal, the
dataset's append (duplicates refused, a kill mid-append loses nothing), the refit and its
leave-one-out check, the choice of tasks to relearn, and the drift monitor on a plant
that changed and on one that did not."""
from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from small_class import PARAMS, PLANAR, ROOT, learn

from expert_dataset.dataset import DuplicateTask, ExpertDatasetWriter, read_record
from expert_dataset.loader import load_expert_dataset
from ilc_expert.learning import Learner
from ilc_expert.offline import core_trial_runner
from mmpa_model.closed_loop import ClosedLoopSimulator
from tail_ilc_bringup.lab_day import Lab, changed_plant, task_refs, trials_to
from tail_ilc_core.config import load_defaults
from tail_ilc_core.trajectory import AXES
from tail_ilc_ff.models.model_set import load_models
from tail_ilc_ff.serving.drift import DriftMonitor, watched_expectation
from tail_ilc_ff.serving.refit import RefitSettings, Refitter, excitation, informative_tasks

CHANGE = {"mass_factor": 1.06, "wrench_amplitude_factor": 1.3, "wrench_phase_shift_rad": 0.3}
SERVER = load_defaults(ROOT / "src/tail_ilc_ff/config/server.yaml")
EXPERT = load_defaults(ROOT / "src/ilc_expert/config/expert.yaml")
NEW = [PLANAR.task(m) for m in PLANAR.members("test")[8:30]]   # not in the small datasets


def lab(small_model, dataset, tmp_path, plant=PARAMS) -> Lab:
    from ilc_expert.settings import ilc_manifest, ilc_settings
    copy = tmp_path / "lab"
    shutil.copytree(dataset, copy)
    return Lab(load_models(small_model).models, copy, plant, PARAMS, ilc_settings(EXPERT),
               EXPERT["mode"], ilc_manifest(EXPERT, PARAMS), SERVER)


def test_a_warm_start_begins_at_the_served_signal_and_needs_fewer_trials():
    sim = ClosedLoopSimulator(PARAMS)
    task = NEW[0]
    refs = {AXES.index(t.axis): t for t in task}
    cold = Learner(PARAMS, refs).learn(core_trial_runner(sim, task, 7), 10, 1e-10)
    warm = Learner(PARAMS, refs).learn(core_trial_runner(sim, task, 7), 10, 1e-10,
                                       initial=cold.applied)
    first = [max(h.values()) for h in (cold.history[0], warm.history[0])]
    assert first[1] < first[0] / 100          # trial 0 applies the given signal, not mass
    assert first[1] < 2 * cold.best_peak      # and starts where the cold run ended
    level = 1.2 * cold.best_peak
    assert trials_to(warm.history, level) < trials_to(cold.history, level)
    with pytest.raises(ValueError, match="initial feedforward of axis x: shape"):
        Learner(PARAMS, refs).learn(core_trial_runner(sim, task, 7), 2, 0.0,
                                    initial={0: np.zeros(5)})
    with pytest.raises(ValueError, match="initial feedforward of axis z"):
        Learner(PARAMS, refs).learn(core_trial_runner(sim, task, 7), 2, 0.0,
                                    initial={2: np.zeros(task[0].n_samples)})


def test_an_append_keeps_provenance_and_refuses_a_task_the_dataset_holds(tmp_path):
    record = learn(ClosedLoopSimulator(PARAMS), NEW[1], 3)
    record.provenance = {"source": "learn", "time": 123.5, "plant_id": PARAMS.fingerprint}
    writer = ExpertDatasetWriter(tmp_path / "d", {"set": "d", "mode": "correction"})
    writer.append(record)
    again = learn(ClosedLoopSimulator(PARAMS), NEW[1], 4)
    with pytest.raises(DuplicateTask, match="already holds task"):
        writer.append(again)
    back = load_expert_dataset(tmp_path / "d").records
    assert [r.id for r in back] == [record.id]
    assert back[0].provenance == record.provenance and back[0].learned_at == 123.5
    np.testing.assert_array_equal(back[0].learned["x"], record.learned["x"])
    assert not list((tmp_path / "d" / "trajectories").glob(".*"))   # no temporary left


KILLED_APPEND = """
import sys, time, numpy as np
sys.path.insert(0, {tests!r})
from expert_dataset.dataset import ExpertDatasetWriter, read_record
record = read_record({src!r})
record.id = "killed-task"
real = np.savez
def slow(stream, **arrays):
    real(stream, **arrays)
    print("written, not yet renamed", flush=True)
    time.sleep(60)
np.savez = slow
ExpertDatasetWriter({root!r}, {{"set": "d", "mode": "correction"}}).append(record)
"""


def test_a_kill_in_the_middle_of_an_append_leaves_the_dataset_as_it_was(tmp_path):
    first = learn(ClosedLoopSimulator(PARAMS), NEW[2], 5)
    writer = ExpertDatasetWriter(tmp_path / "d", {"set": "d", "mode": "correction"})
    writer.append(first)
    src = tmp_path / "d" / "trajectories" / f"{first.id}.npz"
    code = KILLED_APPEND.format(tests=str(ROOT / "tests"), src=str(src),
                                root=str(tmp_path / "d"))
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "written, not yet renamed"
    child.send_signal(signal.SIGKILL)
    child.wait(10)
    data = load_expert_dataset(tmp_path / "d")
    assert data.ids == [first.id]             # the killed task is not there, half or whole
    record = read_record(src)
    record.id = "killed-task"
    writer.append(record)                     # and it can be appended again afterwards
    assert load_expert_dataset(tmp_path / "d").ids == sorted([first.id, "killed-task"])


def test_a_refit_on_a_changed_plant_is_kept_and_tracks_better(small_model,
                                                                    small_datasets, tmp_path):
    day = lab(small_model, small_datasets[0], tmp_path)
    day.change_plant(changed_plant(PARAMS, CHANGE))
    held = NEW[12:16]
    before = np.median([day.trial(t, day.serve(t)[0], 900 + i) for i, t in enumerate(held)])
    since = time.time()
    for i, task in enumerate(day.informative(NEW[:12], 6)):
        day.append(task, day.learn(task, 3, True, 100 + 20 * i), "adapt")
    summary = day.refit(since)
    assert summary["accepted"], summary["message"]
    assert all(summary["refit_error_N"][a] < summary["current_error_N"][a] / 10
               for a in ("x", "y"))
    served = np.median([day.trial(t, day.serve(t)[0], 900 + i) for i, t in enumerate(held)])
    relearned = np.median([day.learn(t, 10, False, 950 + i).best_peak
                           for i, t in enumerate(held)])
    # a model of 48 tasks is far from the ILC on any plant; the refit takes it back
    # from the changed plant's error to the model's own level
    assert served < before / 3 and served > relearned, (before, served, relearned)


def test_a_refit_that_is_worse_on_the_new_tasks_is_not_kept(small_model, small_datasets,
                                                            tmp_path, monkeypatch):
    from tail_ilc_ff.students.basis_ff import BasisFF
    day = lab(small_model, small_datasets[0], tmp_path)
    for i, task in enumerate(NEW[:4]):
        day.append(task, day.learn(task, 3, True, 300 + 20 * i), "learn")
    real = BasisFF.refit

    def off(self, grams, weights, prior=None):    # a solve that went wrong
        new = real(self, grams, weights, prior)
        new.coefficients = new.coefficients * 1.5
        return new
    monkeypatch.setattr(BasisFF, "refit", off)
    before = {a: m.students["basis_ff"].coefficients.copy() for a, m in day.models.items()}
    summary = day.refit()
    assert not summary["accepted"] and "not kept" in summary["message"], summary
    assert all(summary["refit_error_N"][a] > summary["current_error_N"][a] for a in before)
    assert all(np.array_equal(day.models[a].students["basis_ff"].coefficients, before[a])
               for a in before)
    monkeypatch.setattr(BasisFF, "refit", real)
    right = day.refit()                        # the same tasks, refit right: near the model
    assert all(right["refit_error_N"][a] < summary["refit_error_N"][a] / 10 for a in before)


def test_fewer_new_tasks_than_min_new_tasks_refit_nothing(small_model, small_datasets):
    refitter = Refitter(small_datasets[0], load_models(small_model).models)
    refitter.update()
    outcome = refitter.refit(RefitSettings(min_new=3))
    assert outcome.models is None and "0 new tasks: 3 are needed" in outcome.message
    with pytest.raises(ValueError, match="stale_weights"):
        RefitSettings(stale_weights=(2.0,))


def test_the_informative_tasks_excite_more_than_the_first_ones(small_model):
    models = load_models(small_model).models
    grams = {t[0].id: excitation(models, task_refs(t)) for t in NEW[:12]}
    chosen = informative_tasks(grams, 4)
    assert len(set(chosen)) == 4

    def logdet(ids):
        return sum(np.linalg.slogdet(sum(grams[i][a] for i in ids) + 1e-6 * np.eye(
            grams[ids[0]][a].shape[0]))[1] for a in ("x", "y"))
    assert logdet(chosen) > logdet(list(grams)[:4])


def test_the_monitor_warns_on_a_changed_plant_and_not_over_100_trials_of_the_same(
        small_model, small_datasets, tmp_path):
    day = lab(small_model, small_datasets[0], tmp_path)
    tasks = [PLANAR.task(m) for m in PLANAR.members("test")[30:42]]  # unseen, of the class
    for i in range(100):
        day.serve_and_run(tasks[i % len(tasks)], "served", 2000 + i)
        assert not day.monitor.warning, json.dumps(day.log[-5:])
    watched = [r for r in day.log if r["ratio"] is not None]
    assert len(watched) >= 75    # compared (the rest are tasks unlike the small class)
    day.change_plant(changed_plant(PARAMS, CHANGE))
    for i in range(day.monitor.trials):
        day.serve_and_run(NEW[i], "changed", 3000 + i)
    assert day.monitor.warning and day.monitor.median_ratio > day.monitor.factor
    with pytest.raises(ValueError, match="drift_factor"):
        DriftMonitor(factor=0.5)


def test_the_monitor_watches_the_default_policy_on_tasks_of_the_class(small_model):
    """Another policy asked for by name is not watched: its held-out error says little of
    a new task (the smoke model's tail_ilc tracks its test tasks several times worse
    than its held-out ones on the same plant)."""
    model = load_models(small_model).models["x"]
    default = model.default_policy
    expected = watched_expectation(model, default, 0.5)
    assert expected == model.metrics["peak_tracking_held_out_p90_m"][default] > 0
    others = [p for p in model.metrics["peak_tracking_held_out_median_m"] if p != default]
    assert others and all(watched_expectation(model, p, 0.5) is None for p in others)
    assert watched_expectation(model, default, 1.5) is None
    assert watched_expectation(model, default, float("nan")) is None


def test_the_keeper_refits_from_a_dataset_that_did_not_exist_when_it_began(small_model,
                                                                          tmp_path):
    from ilc_expert.settings import ilc_manifest
    from tail_ilc_ff.serving.model_keeper import ModelKeeper
    keeper = ModelKeeper(load_models(small_model), str(small_model), log=lambda _m: None)
    keeper.watch(str(tmp_path / "new"), lambda: RefitSettings(min_new=3, tolerance=0.01),
                 str(tmp_path / "refits"))
    assert keeper.step() is None and keeper.current.version == "small@0"
    writer = ExpertDatasetWriter(tmp_path / "new", ilc_manifest(EXPERT, PARAMS))
    sim = ClosedLoopSimulator(changed_plant(PARAMS, CHANGE))   # a refit that tells
    for i, task in enumerate(NEW[:4]):
        writer.append(learn(sim, task, 60 + i))
    summary = keeper.step()                    # all four are new to the model
    assert summary["new_tasks"] == 4 and summary["accepted"], str(summary)
    assert keeper.current.version == "small@1"
    assert load_models(tmp_path / "refits" / "v1").axes == ["x", "y"]
    assert keeper.step() is None               # nothing new: nothing done
