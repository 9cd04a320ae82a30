"""Refitting a served model on a grown expert dataset, checked before it is used.

The closed-form students (those with ``task_gram`` and ``refit``: basis_ff) keep their
structure (pitch, wavevectors) and re-solve their coefficients by weighted least
squares over every task of the dataset,

    theta = argmin sum_i w_i ||X_i theta - f_i||^2 + sum_c p_c (theta_c - theta_now_c)^2,
    w_i = 1 for a task of the current regime, w_stale for one learned before ``since``
    (a changed plant: the tasks learned on the old one, down-weighted); p_c = prior x
    the mean diag(X_i^T X_i) of an old task (of any task when none is old) pulls each
    coefficient towards the current model's, so that what the tasks do not excite
    stays as it was while what they do (the mass, the terms they pass over) follows
    them (a dataset that holds few tasks, or an adaptation on a few).

Each task's Gram (X_i^T X_i, X_i^T f_i, f_i^T f_i) is computed once, when the task
arrives; a refit is then a sum and a solve. The new tasks (learned at or after
``since``; with ``since`` 0, those the model was not fitted on) check it by
leave-one-out, in closed form: task j's error under the fit without j,
||X_j theta_(-j) - f_j||^2 from its Gram. (w_stale, prior) is the pair of candidates
(``stale_weights`` x ``prior_tasks``; with ``since`` 0 every w_i is 1) with the lowest
leave-one-out error; the refit
replaces the model only when the median over the new tasks of that error (rms [N]) is
no worse, within ``tolerance``, than the current model's error on them. The nets are
retrained by ``train``. ``informative_tasks`` chooses which tasks to relearn after a
change: those whose references excite the most coefficients (D-optimal design).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from expert_dataset.dataset import ExpertDataset, dataset_ids, read_record
from tail_ilc_core.reference_check import reference_problem
from tail_ilc_ff.models.model import FeedforwardModel
from tail_ilc_ff.serving.refit_guard import OldTaskCheck, disagreeing, old_task_check

AMONG_NEW_PRIOR_TASKS = 1.0
"""The pull to the current coefficients, in tasks' worth, of the refit on the other new
tasks that tells whether a new task agrees with them."""


@dataclass(frozen=True)
class RefitSettings:
    since: float = 0.0          # tasks learned before this [s since the epoch] are stale; 0: none
    stale_weights: tuple = (0.1, 0.01, 0.001, 0.0)  # candidate weights of a stale task
    prior_tasks: tuple = (0.0, 1.0, 10.0)  # candidate strengths of the pull to the current
    #                                        coefficients, in stale tasks' worth of excitation
    min_new: int = 3            # new tasks needed before a refit (its leave-one-out check)
    tolerance: float = 0.0      # kept when its error <= (1 + tolerance) x the current's
    old_tolerance: float = 0.05  # ... and the old tasks' held-out error <= (1 + this) x
    #                             the baseline's (refit_guard.py)
    disagreement_factor: float = 5.0  # a new task off by more than this x the model's own
    #                                   held-out level disagrees (refit_guard.py)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.since) and self.since >= 0):
            raise ValueError(f"adapt_since: {self.since!r} must be a time >= 0 s")
        if not self.stale_weights or not all(0 <= w <= 1 for w in self.stale_weights):
            raise ValueError(f"stale_weights: {self.stale_weights!r} must be weights in [0, 1]")
        if not self.prior_tasks or not all(0 <= p < 1e9 for p in self.prior_tasks):
            raise ValueError(f"prior_tasks: {self.prior_tasks!r} must be finite and >= 0")
        if self.min_new < 2:
            raise ValueError(f"min_new_tasks: {self.min_new!r} must be >= 2")
        if not 0 <= self.tolerance <= 1:
            raise ValueError(f"refit_tolerance: {self.tolerance!r} must be in [0, 1]")
        if not 0 <= self.old_tolerance <= 1:
            raise ValueError(f"refit_old_tolerance: {self.old_tolerance!r} must be in [0, 1]")
        if not 1 < self.disagreement_factor < 1e6:
            raise ValueError(f"disagreement_factor: {self.disagreement_factor!r} must be in "
                             "(1, 1e6)")

    @classmethod
    def from_params(cls, values: dict) -> RefitSettings:
        """From the server's parameters (config/server.yaml)."""
        return cls(float(values["adapt_since"]),
                   tuple(float(w) for w in values["stale_weights"]),
                   tuple(float(p) for p in values["prior_tasks"]),
                   int(values["min_new_tasks"]), float(values["refit_tolerance"]),
                   float(values["refit_old_tolerance"]), float(values["disagreement_factor"]))

    def weight(self, learned_at: float, stale: float) -> float:
        """w_i of a task learned at ``learned_at`` [s since the epoch]."""
        return 1.0 if self.since <= 0 or learned_at >= self.since else stale


@dataclass
class RefitOutcome:
    models: dict[str, FeedforwardModel] | None   # the refit, when it was kept
    accepted: bool
    new_ids: list[str]
    current_error_N: dict[str, float] = field(default_factory=dict)  # axis -> median rms [N]
    refit_error_N: dict[str, float] = field(default_factory=dict)    # leave-one-out, likewise
    message: str = ""
    seconds: float = 0.0
    stale_weight: float | None = None            # the candidates leave-one-out chose
    prior_tasks: float | None = None
    old_ratio: dict[str, float] = field(default_factory=dict)  # axis -> held-out old tasks'
    #                                    median error, candidate / baseline (refit_guard.py)
    quarantined: list[str] = field(default_factory=list)  # every task quarantined so far

    def summary(self) -> dict:
        return {"accepted": self.accepted, "new_tasks": len(self.new_ids),
                "stale_weight": self.stale_weight, "prior_tasks": self.prior_tasks,
                "current_error_N": self.current_error_N, "refit_error_N": self.refit_error_N,
                "old_ratio": self.old_ratio, "quarantined": list(self.quarantined),
                "message": self.message, "seconds": self.seconds}


def refittable(model: FeedforwardModel) -> list[str]:
    """The students of ``model`` that refit in closed form."""
    return [name for name, s in model.students.items() if hasattr(s, "task_gram")]


def rms(student, gram) -> float:
    """rms [N] of a student's error over the samples of a task's Gram."""
    return float(np.sqrt(max(student.task_sse(gram), 0.0) / max(gram.n, 1)))


@dataclass
class TaskGrams:
    """What a refit keeps of one task: when it was learned and its Grams per (axis,
    student); the signals themselves are not kept."""

    learned_at: float
    grams: dict[tuple[str, str], object]   # a student's Gram (basis_ff.Gram)


class Refitter:
    """The Grams of a dataset directory's tasks under the models' structure (which a
    refit keeps, so they stay valid), read as tasks arrive; ``refit`` combines them.

    ``fitted_ids``: the tasks the models were fitted on (None: all the dataset holds
    now), the baseline against which a grown dataset's new tasks are told."""

    def __init__(self, root: str | Path, models: dict[str, FeedforwardModel],
                 fitted_ids: set[str] | None = None):
        self.root, self.models = Path(root), dict(models)
        self.fitted_ids = set(dataset_ids(self.root)) if fitted_ids is None else set(fitted_ids)
        self.tasks: dict[str, TaskGrams] = {}
        self.unreadable: dict[str, str] = {}   # id -> why it was refused
        self.quarantined: dict[str, str] = {}  # id -> why it is never trained on (as read)
        self.disagreeing: dict[str, str] = {}  # id -> why the last refit left it out

    def update(self) -> list[str]:
        """Read the tasks not seen yet; their ids (a refused record is named in
        ``unreadable`` and never read again)."""
        new = [i for i in dataset_ids(self.root) if i not in self.tasks
               and i not in self.unreadable]
        for task_id in new:
            try:
                record = read_record(self.root / "trajectories" / f"{task_id}.npz")
            except ValueError as exc:
                self.unreadable[task_id] = str(exc)
                continue
            problem = next(filter(None, (reference_problem(t.signals(), t.sample_time,
                                                           f"{task_id}.{axis}")
                                         for axis, t in record.references.items())), None)
            if problem is not None:   # written by something that did not check it
                self.quarantined[task_id] = problem
            data = ExpertDataset({}, [record])
            refs = data.task_signals()
            grams = {}
            for axis, model in self.models.items():
                if axis in record.references:
                    for name in refittable(model):
                        grams[(axis, name)] = model.students[name].task_gram(
                            refs, record.learned[axis][None])
            self.tasks[task_id] = TaskGrams(record.learned_at, grams)
        return [i for i in new if i in self.tasks]

    def regime(self, settings: RefitSettings) -> list[str]:
        """The current regime's tasks, in the order they were learned: learned at or
        after ``since``; with since 0, those the models were not fitted on."""
        if settings.since > 0:
            ids = [i for i, t in self.tasks.items() if t.learned_at >= settings.since]
        else:
            ids = [i for i in self.tasks if i not in self.fitted_ids]
        ids = [i for i in ids if i not in self.quarantined and i not in self.disagreeing]
        return sorted(ids, key=lambda i: (self.tasks[i].learned_at, i))

    def trained(self, key: tuple[str, str]) -> list[str]:
        """The tasks a refit of (axis, student) learns from: all but the quarantined."""
        return [i for i, t in self.tasks.items() if key in t.grams
                and i not in self.quarantined and i not in self.disagreeing]

    def old(self, key: tuple[str, str], regime: list[str]) -> list[str]:
        """The tasks the model knew: trained on and not of the regime."""
        new = set(regime)
        return [i for i in self.trained(key) if i not in new]

    def refit(self, settings: RefitSettings) -> RefitOutcome:
        """Every axis model refit and checked (see the module and refit_guard.py);
        ``models`` of the outcome is None when the refit is not kept or cannot be made.
        Which new tasks disagree is judged afresh each time (a plant change declared
        later makes them the evidence)."""
        self.disagreeing = {}
        return self._refit(settings)

    def _refit(self, settings: RefitSettings) -> RefitOutcome:
        t0 = time.perf_counter()
        regime = self.regime(settings)
        outcome = RefitOutcome(None, False, regime,
                               quarantined=sorted({**self.quarantined, **self.disagreeing}))
        missing = [a for a, m in self.models.items() if not refittable(m)]
        if missing or len(regime) < settings.min_new:
            outcome.message = (f"axis {', '.join(missing)}: no student refits in closed form"
                               if missing else f"{len(regime)} new tasks: {settings.min_new} "
                               "are needed to check a refit")
            return outcome
        keys = [(a, n) for a, m in self.models.items() for n in refittable(m)]
        levels = {k: self._old_check(k, regime, settings, 0.0, with_new=False).level
                  for k in keys}
        current = {k: {i: rms(self.models[k[0]].students[k[1]], self.tasks[i].grams[k])
                       for i in regime if k in self.tasks[i].grams} for k in keys}
        note = ""
        if settings.since > 0 and not self._shows_change(current, levels, settings):
            note = ("; adapt_since not followed: the new tasks track at the model's own "
                    "level (no plant change in them), old tasks held out")
            settings = dataclasses.replace(settings, since=0.0)
        stale = settings.stale_weights if settings.since > 0 else (1.0,)
        candidates = [(w, p) for w in stale for p in settings.prior_tasks]
        scores = {c: self._leave_one_out(settings, regime, *c) for c in candidates}
        best = min(scores, key=lambda c: sum(np.sum(list(v.values())) for v in scores[c].values()))
        if settings.since <= 0:
            bad = set()
            for k in keys:
                bad.update(disagreeing(current[k], self._among_new(k, regime, settings),
                                       levels[k], settings.disagreement_factor))
            if bad:
                for i in bad:
                    self.disagreeing[i] = (f"disagrees with the model and with the other new "
                                           f"tasks (> {settings.disagreement_factor:g} x the "
                                           "model's held-out level)")
                again = self._refit(settings)
                again.message = (f"quarantined {len(bad)} task(s) ({', '.join(sorted(bad))}): "
                                 f"they disagree with the model and with each other; "
                                 f"{again.message}")
                return again
        for (axis, name), errors in scores[best].items():
            key = axis if len(refittable(self.models[axis])) == 1 else f"{axis}.{name}"
            outcome.current_error_N[key] = float(np.median(list(current[(axis, name)].values())))
            outcome.refit_error_N[key] = float(np.median(list(errors.values())))
            if settings.since <= 0:
                ratio = self._old_check((axis, name), regime, settings, best[1]).ratio()
                if ratio is not None:
                    outcome.old_ratio[key] = ratio
        cur, new = outcome.current_error_N, outcome.refit_error_N
        on_new = all(new[k] <= (1 + settings.tolerance) * cur[k] for k in cur)
        on_old = all(r <= 1 + settings.old_tolerance for r in outcome.old_ratio.values())
        outcome.accepted = on_new and on_old
        if outcome.accepted:
            outcome.models = {a: self._refit_axis(a, m, settings, *best)
                              for a, m in self.models.items()}
        outcome.prior_tasks = best[1]
        if settings.since > 0:
            outcome.stale_weight = best[0]
        verdict = ("kept" if outcome.accepted else "not kept (worse on the new tasks)"
                   if not on_new else "not kept (worse on the old tasks, held out)")
        errors = ", ".join(f"{k} {cur[k]:.4g} -> {new[k]:.4g} N" for k in cur)
        old = ", ".join(f"{k} x{r:.3g}" for k, r in outcome.old_ratio.items())
        weighting = (f", old tasks at weight {best[0]:g}" if settings.since > 0 else "") + \
            (f", pull to the current coefficients {best[1]:g} tasks" if best[1] else "")
        outcome.message = (f"refit on {len(self.trained(keys[0]))} tasks "
                           f"({len(regime)} new{weighting}), {verdict}: median rms on the new "
                           f"tasks (leave-one-out) {errors}"
                           + (f"; old tasks held out {old} (limit x{1 + settings.old_tolerance:g})"
                              if old else "") + note)
        outcome.seconds = time.perf_counter() - t0
        return outcome

    def _old_check(self, key: tuple[str, str], regime: list[str], settings: RefitSettings,
                   prior_tasks: float, with_new: bool = True) -> OldTaskCheck:
        """refit_guard.old_task_check of (axis, student) with the regime's tasks."""
        old = self.old(key, regime)
        new = [i for i in regime if key in self.tasks[i].grams] if with_new else []
        grams = {i: self.tasks[i].grams[key] for i in old + new}
        return old_task_check(self.models[key[0]].students[key[1]], grams, old, new,
                              self._weights(new, settings, 1.0),
                              self._prior(key, settings, prior_tasks), rms)

    def _among_new(self, key: tuple[str, str], regime: list[str],
                   settings: RefitSettings) -> dict[str, float]:
        """id -> the rms [N] of new task j under the refit on the other new tasks alone,
        pulled to the current coefficients by one task's worth (refit_guard.py: does j
        agree with them?)."""
        ids = [i for i in regime if key in self.tasks[i].grams]
        if len(ids) < 2:
            return {}
        grams = [self.tasks[i].grams[key] for i in ids]
        total = type(grams[0]).weighted_sum(grams, [1.0] * len(ids))
        prior = self._prior(key, settings, AMONG_NEW_PRIOR_TASKS)
        student = self.models[key[0]].students[key[1]]
        return {j: rms(student.refit([type(g).weighted_sum([total, g], [1.0, -1.0])], [1.0],
                                     prior), g) for j, g in zip(ids, grams, strict=True)}

    def _shows_change(self, current: dict, levels: dict, settings: RefitSettings) -> bool:
        """The new tasks show a changed plant: for some (axis, student), their median
        error under the current model exceeds disagreement_factor x its own held-out
        level on the old tasks (no old tasks: taken as shown)."""
        for key, errors in current.items():
            if levels[key] is None or not errors:
                return True
            if np.median(list(errors.values())) > settings.disagreement_factor * levels[key]:
                return True
        return False

    def _weights(self, ids: list[str], settings: RefitSettings, stale: float) -> list[float]:
        return [settings.weight(self.tasks[i].learned_at, stale) for i in ids]

    def _prior(self, key: tuple[str, str], settings: RefitSettings, tasks: float):
        """p_c = ``tasks`` x the mean excitation diag(X_i^T X_i) of a stale task (of any
        task when none is stale); None for 0."""
        known = [self.tasks[i] for i in self.trained(key)]
        grams = [t.grams[key].G for t in known]
        stale = [t.grams[key].G for t in known if settings.weight(t.learned_at, 0.0) == 0.0]
        if not tasks or not grams:
            return None
        return tasks * np.mean([np.diag(G) for G in stale or grams], axis=0)

    def _leave_one_out(self, settings: RefitSettings, regime: list[str], stale: float,
                       prior_tasks: float) -> dict[tuple[str, str], dict[str, float]]:
        """(axis, student) -> id -> the rms [N] of every new task under the refit without
        it."""
        out = {}
        for axis, model in self.models.items():
            for name in refittable(model):
                key = (axis, name)
                ids = self.trained(key)
                grams = [self.tasks[i].grams[key] for i in ids]
                weights = self._weights(ids, settings, stale)
                total = type(grams[0]).weighted_sum(grams, weights)
                student = model.students[name]
                prior = self._prior(key, settings, prior_tasks)
                errors = {}
                for j in regime:
                    if key not in self.tasks[j].grams:
                        continue
                    own = self.tasks[j].grams[key]
                    without = type(own).weighted_sum([total, own], [1.0, -1.0])
                    errors[j] = rms(student.refit([without], [1.0], prior), own)
                out[key] = errors
        return out

    def _refit_axis(self, axis: str, model: FeedforwardModel, settings: RefitSettings,
                    stale: float, prior_tasks: float) -> FeedforwardModel:
        """``model`` with its closed-form students re-solved on every task of ``axis``,
        those before ``since`` at weight ``stale``, pulled to the current coefficients
        by ``prior_tasks``."""
        names = refittable(model)
        students = {**model.students}
        for name in names:
            ids = self.trained((axis, name))
            weights = self._weights(ids, settings, stale)
            students[name] = model.students[name].refit(
                [self.tasks[i].grams[(axis, name)] for i in ids], weights,
                self._prior((axis, name), settings, prior_tasks))
        metrics = {**model.metrics, "refit": {
            "tasks": len(ids), "weight": float(np.sum(weights)), "since": settings.since,
            "stale_weight": stale, "prior_tasks": prior_tasks, "students": names}}
        return dataclasses.replace(model, students=students, metrics=metrics)

    def accept(self, outcome: RefitOutcome) -> None:
        """Refit from the kept models from now on (their structure is the same)."""
        if outcome.models is not None:
            self.models = dict(outcome.models)


def excitation(models: dict[str, FeedforwardModel], refs: dict) -> dict[str, np.ndarray]:
    """axis -> X^T X of one task's references {axis: {signal: (1, n)}} under the first
    closed-form student of each axis model (what ``informative_tasks`` compares)."""
    n = next(iter(refs.values()))["position"].shape[-1]
    out = {}
    for axis, model in models.items():
        names = refittable(model)
        if names:
            out[axis] = model.students[names[0]].task_gram(refs, np.zeros((1, n))).G
    return out


def informative_tasks(excitation: dict[str, dict[str, np.ndarray]], k: int,
                      relative_ridge: float = 1e-3) -> list[str]:
    """``k`` task ids chosen greedily for the most informative refit (D-optimal design):
    each pick maximizes sum over axes of log det(M + X_i^T X_i), M the picks' sum, with
    the columns scaled by the pool's mean excitation and ``relative_ridge`` I added.
    ``excitation``: id -> axis -> X_i^T X_i (a Gram's G: it depends on the references
    alone, so tasks not learned yet can be chosen)."""
    ids = list(excitation)
    axes = sorted({a for g in excitation.values() for a in g})
    scale = {a: np.sqrt(np.maximum(np.mean([np.diag(excitation[i][a]) for i in ids
                                            if a in excitation[i]], axis=0), 1e-300))
             for a in axes}
    norm = {i: {a: G / np.outer(scale[a], scale[a]) for a, G in excitation[i].items()}
            for i in ids}
    chosen: list[str] = []
    total = {a: relative_ridge * np.eye(len(scale[a])) for a in axes}

    def gain(i: str) -> float:
        return sum(np.linalg.slogdet(total[a] + G)[1] for a, G in norm[i].items())

    for _ in range(min(k, len(ids))):
        best = max((i for i in ids if i not in chosen), key=gain)
        chosen.append(best)
        for a, G in norm[best].items():
            total[a] = total[a] + G
    return chosen
