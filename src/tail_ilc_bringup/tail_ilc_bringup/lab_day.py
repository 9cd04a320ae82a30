"""A day in the lab, without ROS: the parts the nodes are made of (the model's default
answer, the simulator core, ``Learner`` warm-started, the dataset's append, ``Refitter``
and ``DriftMonitor``), run in the order a lab runs them (config/lab_day.yaml):

1. serve new tasks of the study's class on the plant the model was trained on; learn
   some of them warm-started from the served signal and append them; refit;
2. the same new tasks served before and after that refit, with the same noise;
3. trials to ``floor_factor`` x the noise floor, cold (from mass feedforward) and warm
   (from the served signal), on held-out tasks;
4. the plant changes (mass, wrench-error terms): serve until the drift monitor warns;
5. adapt: relearn a few tasks warm-started on the changed plant (the most informative
   of a pool: ``informative_tasks``), append them, refit with the tasks of the old
   plant down-weighted (``adapt_since``);
6. serve new tasks against the ILC re-learned on each of them on the changed plant.

``ros2 run tail_ilc_bringup lab_day`` and bench/in_service.py run it; the ROS nodes run
the same parts (tests/test_in_service.py).
"""
from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from expert_dataset.dataset import ExpertDatasetWriter, expert_record
from ilc_expert.convergence_report import noise_floor
from ilc_expert.frequency_ilc import ILCSettings
from ilc_expert.learning import Learner, LearnResult
from ilc_expert.offline import core_trial_runner
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import MMPAParameters
from tail_ilc_core.trajectory import AXES, Trajectory, task_windows, windows_mask
from tail_ilc_ff.models.model import FeedforwardModel, rest_refs
from tail_ilc_ff.serving.drift import DriftMonitor, watched_expectation
from tail_ilc_ff.serving.refit import RefitSettings, Refitter, excitation, informative_tasks


def changed_plant(params: MMPAParameters, change: dict) -> MMPAParameters:
    """``params`` with the true mass x ``mass_factor`` and every wrench-error term's
    amplitude x ``wrench_amplitude_factor``, phase + ``wrench_phase_shift_rad``."""
    terms = np.array(params.wrench_error_terms, dtype=float).reshape(-1, 6)
    terms[:, 4] *= float(change["wrench_amplitude_factor"])
    terms[:, 5] += float(change["wrench_phase_shift_rad"])
    mass_error = (1 + params.mass_error) * float(change["mass_factor"]) - 1
    return params.replace(mass_error=mass_error, wrench_error_terms=tuple(terms.ravel()))


def task_refs(task: list[Trajectory]) -> dict:
    """{axis: {signal: (1, n)}} of every planar axis (those the task lacks at rest at 0)."""
    refs = rest_refs(task[0].n_samples)
    for traj in task:
        refs[traj.axis] = {k: v[None] for k, v in traj.signals().items()}
    return refs


def trials_to(history: list[dict[int, float]], level: float) -> int | None:
    """Trials run until one's peak error (max over the axes) is at most ``level`` [m]."""
    for k, peaks in enumerate(history):
        if max(peaks.values()) <= level:
            return k + 1
    return None


@dataclass
class Lab:
    """The served model, its dataset, the monitor, and the stage (a simulator core)."""

    models: dict[str, FeedforwardModel]
    dataset: Path
    plant: MMPAParameters          # the stage as it is
    design: MMPAParameters         # what the expert designs its ILC from
    ilc: ILCSettings
    mode: str
    manifest: dict
    server: dict                   # the server's parameters (drift, refit)
    log: list[dict] = field(default_factory=list)       # one row per served trial
    events: list[tuple[int, str]] = field(default_factory=list)
    version: int = 0

    def __post_init__(self) -> None:
        self.sim = ClosedLoopSimulator(self.plant)
        self.monitor = DriftMonitor.from_params(self.server)
        self.refitter = Refitter(self.dataset, self.models)
        self.refitter.update()
        self.writer = ExpertDatasetWriter(self.dataset, self.manifest,
                                          compare=tuple(self.manifest))

    def change_plant(self, plant: MMPAParameters) -> None:
        self.plant, self.sim = plant, ClosedLoopSimulator(plant)
        self.events.append((len(self.log), "plant changed"))

    def serve(self, task: list[Trajectory]) -> tuple[dict[int, np.ndarray], str, float]:
        """The default answer for every axis of the task, its policy, its novelty."""
        refs = task_refs(task)
        first = self.models[task[0].axis]
        policy = first.default_policy
        forces = {AXES.index(t.axis): self.models[t.axis].predict(policy, refs)[0]
                  for t in task}
        return forces, policy, float(first.novelty_score(refs)[0])

    def trial(self, task: list[Trajectory], forces: dict[int, np.ndarray], seed: int) -> float:
        window = windows_mask(task[0].n_samples, task[0].sample_time, task_windows(task))
        positions = {AXES.index(t.axis): t.position for t in task}
        _, metrics = self.sim.task_trial(positions, forces, window, seed)
        return max(m.peak_error_constant_velocity for m in metrics.values())

    def serve_and_run(self, task: list[Trajectory], phase: str, seed: int) -> float:
        """A served answer applied in one trial, watched by the monitor (as the server
        watches the sims' trial_metrics)."""
        forces, policy, novelty = self.serve(task)
        self.monitor.answered(task[0].id, policy,
                              watched_expectation(self.models[task[0].axis], policy, novelty))
        peak = self.trial(task, forces, seed)
        ratio = self.monitor.observe(task[0].id, policy, peak)
        self.log.append({"index": len(self.log), "task": task[0].id, "phase": phase,
                         "peak_m": peak, "ratio": ratio, "warning": self.monitor.warning,
                         "model_version": self.version})
        return peak

    def learn(self, task: list[Trajectory], max_trials: int, warm: bool, seed: int,
              tolerance: float = 1e-10, patience: int = 2) -> LearnResult:
        learner = Learner(self.design, {AXES.index(t.axis): t for t in task}, self.ilc,
                          self.mode)
        initial = self.serve(task)[0] if warm else None
        return learner.learn(core_trial_runner(self.sim, task, seed), max_trials, tolerance,
                             patience, initial=initial)

    def informative(self, pool: list[list[Trajectory]], k: int) -> list[list[Trajectory]]:
        """The ``k`` tasks of ``pool`` whose relearning tells a refit the most."""
        by_id = {task[0].id: task for task in pool}
        chosen = informative_tasks({i: excitation(self.models, task_refs(t))
                                    for i, t in by_id.items()}, k)
        return [by_id[i] for i in chosen]

    def append(self, task: list[Trajectory], result: LearnResult, source: str) -> None:
        record = expert_record(task[0].id, {AXES.index(t.axis): t for t in task}, result)
        record.provenance = {"source": source, "time": time.time(), "trials": result.trials,
                             "plant_id": self.plant.fingerprint}
        self.writer.append(record)

    def refit(self, since: float = 0.0) -> dict:
        """Refit on what the dataset holds now; swap the models when the refit is kept."""
        self.refitter.update()
        settings = RefitSettings.from_params({**self.server, "adapt_since": since})
        outcome = self.refitter.refit(settings)
        if outcome.accepted:
            self.refitter.accept(outcome)
            self.models = dict(outcome.models)
            self.version += 1
            if since > 0:
                self.monitor.reset()
        self.events.append((len(self.log), f"refit v{self.version}" if outcome.accepted
                            else "refit not kept"))
        return outcome.summary()


def copy_dataset(source: Path, target: Path) -> Path:
    """A dataset the lab may append to: its records hard-linked (a record is never
    written again, only new ones are added), the manifest and the log copied (the log
    is appended to)."""
    if target.exists():
        shutil.rmtree(target)

    def link(src: str, dst: str) -> None:
        if not src.endswith(".npz"):
            shutil.copy2(src, dst)
            return
        try:
            os.link(src, dst)
        except OSError:   # another file system
            shutil.copy2(src, dst)
    shutil.copytree(source, target, copy_function=link)
    return target


def warm_and_cold(lab: Lab, tasks: list, cfg: dict, seed: int) -> dict:
    """Trials to floor_factor x the noise floor, cold and warm, per task."""
    rows = []
    for i, task in enumerate(tasks):
        seeds = range(seed + 1000 * i, seed + 1000 * i + cfg["floor_seeds"])
        floor = noise_floor(lab.sim, task, seeds)
        level = cfg["floor_factor"] * floor
        cold = lab.learn(task, cfg["learn_trials"], False, seed + 100 * i)
        warm = lab.learn(task, cfg["learn_trials"], True, seed + 100 * i)
        rows.append({"task": task[0].id, "floor_m": floor,
                     "cold": trials_to(cold.history, level),
                     "warm": trials_to(warm.history, level),
                     "cold_best_m": cold.best_peak, "warm_best_m": warm.best_peak})
    return {"tasks": rows, **{f"{k}_median": _median_trials([r[k] for r in rows])
                              for k in ("cold", "warm")}}


def _median_trials(values: list[int | None]) -> float | None:
    """Median of trials to the floor; a task that never reached it counts as +inf."""
    if not values:
        return None
    m = float(np.median([np.inf if v is None else v for v in values]))
    return m if np.isfinite(m) else None
