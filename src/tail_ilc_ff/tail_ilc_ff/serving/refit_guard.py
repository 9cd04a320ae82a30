"""What a refit may not do: hurt the tasks the model already knew, learn from tasks that
disagree with the model and with each other, or adapt to a plant change nobody's data
shows.

Let O be the tasks the model was fitted on (the old ones), N the new ones, E_i(theta)
task i's rms error [N] under coefficients theta, and theta(S) the refit on the tasks S.

* **Old tasks, held out.** O is split into K folds O_k. The baseline of fold k is the
  refit without it, theta(O - O_k); the candidate adds the new tasks,
  theta(O - O_k + N). The refit is kept only when

      median_{i in O} E_i(candidate) <= (1 + old_tolerance) median_{i in O} E_i(baseline),

  so that tasks which pull the model away from what it knew are refused however well
  they agree with each other (an honest task moves the old tasks' error by a few %; a
  task of a motion nobody ran by orders of magnitude).
* **Quarantine.** The baseline's median held-out error b = median_{i in O}
  E_i(baseline) is the model's own level. A new task j disagrees with the model when
  E_j(theta_now) > factor b, and with the other new tasks when its error under the
  refit on them alone (pulled to theta_now by one task's worth), E_j(theta(N - j)),
  is too. Such a task is quarantined: not trained on, named in the log and on
  /diagnostics. Honest tasks of a changed plant agree with each other and are kept
  (they fail the old tasks' check instead, until the change is declared).
* **Adaptation is for a changed plant.** Down-weighting the old tasks (``since`` > 0)
  is honored only when the new tasks show the change, the median of E_j(theta_now)
  over them above factor b; otherwise the refit is judged as growth, old tasks held
  out. Setting ``adapt_since`` from the domain cannot make the model forget.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FOLDS = 5  # folds of the old tasks (fewer when there are fewer old tasks)


@dataclass
class OldTaskCheck:
    """The old tasks' held-out errors [N] under the baseline and the candidate refits."""

    baseline: list[float] = field(default_factory=list)
    candidate: list[float] = field(default_factory=list)

    @property
    def level(self) -> float | None:
        """b: the model's own held-out level on the old tasks (None: no old tasks)."""
        return float(np.median(self.baseline)) if self.baseline else None

    def ratio(self) -> float | None:
        """median candidate / median baseline (None: no old tasks)."""
        if not self.baseline:
            return None
        return float(np.median(self.candidate)) / max(float(np.median(self.baseline)), 1e-300)


def folds(ids: list[str], k: int = FOLDS) -> list[list[str]]:
    """``ids`` in ``min(k, len(ids))`` folds, by their sorted order (deterministic)."""
    ordered = sorted(ids)
    n = min(k, len(ordered))
    return [ordered[f::n] for f in range(n)] if n else []


def old_task_check(student, grams: dict, old: list[str], new: list[str],
                   new_weights: list[float], prior, rms) -> OldTaskCheck:
    """The held-out errors of the old tasks (module) for one student. ``grams``: id ->
    the task's Gram; ``rms(student, gram)``: its rms error [N] there."""
    check = OldTaskCheck()
    if len(old) < 2:
        return check
    sum_ = type(grams[old[0]]).weighted_sum
    total_old = sum_([grams[i] for i in old], [1.0] * len(old))
    total_new = sum_([grams[i] for i in new], new_weights) if new else None
    for held in folds(old):
        without = sum_([total_old, *[grams[i] for i in held]], [1.0] + [-1.0] * len(held))
        baseline = student.refit([without], [1.0], prior)
        candidate = (student.refit([without, total_new], [1.0, 1.0], prior)
                     if total_new is not None else baseline)
        for i in held:
            check.baseline.append(rms(baseline, grams[i]))
            check.candidate.append(rms(candidate, grams[i]))
    return check


def disagreeing(current: dict[str, float], others: dict[str, float], level: float | None,
                factor: float) -> list[str]:
    """The new tasks that disagree with the model (``current``: id -> E_j(theta_now))
    and with the other new tasks (``others``: id -> E_j(theta(N - j))), both above
    ``factor`` x ``level`` (none without a level)."""
    if level is None:
        return []
    limit = factor * level
    return sorted(j for j, e in current.items() if e > limit and others.get(j, 0.0) > limit)
