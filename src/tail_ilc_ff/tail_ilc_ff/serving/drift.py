"""Noticing a changed plant from the trials run with served feedforward.

Every answer the server gives with the model's default policy for a task like its
training class (novelty <= 1) is remembered with what the model expects of it: the
90th percentile of that policy's peak error in the scanning windows of the held-out
training tasks (metrics ``peak_tracking_held_out_p90_m``; the median where a model has
no percentile): a task harder than most on the same plant does not count against it.
The first trial
run with that answer (its ``served_id`` and policy, as the sims report on
``trial_metrics``; each answer counts once) gives the ratio

    rho = measured peak error / expected peak error,

and the monitor warns while the median of the last ``trials`` ratios exceeds
``factor``: one bad trial (a noisy one, an odd task) does not warn, a plant whose
served error has grown does, within ``trials`` trials.
"""
from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass, field

import numpy as np


def expected_peak(metrics: dict, policy: str) -> float | None:
    """The held-out 90th percentile (else median) of the peak error [m] of ``policy`` in
    a model's metrics, or None."""
    table = (metrics.get("peak_tracking_held_out_p90_m")
             or metrics.get("peak_tracking_held_out_median_m") or {})
    value = table.get(policy)
    return float(value) if isinstance(value, (int, float)) and value > 0 else None


def watched_expectation(model, policy: str, novelty: float) -> float | None:
    """What the monitor expects of an answer of ``model`` (one axis) [m], or None when it
    is not watched: only the default policy (chosen on the held-out tasks, its held-out
    error carries to new tasks of the class; a weaker student asked for by name can track
    a new task several times worse than its held-out median on an unchanged plant) and
    only tasks like the training class (novelty <= 1)."""
    if not novelty <= 1.0 or policy != model.default_policy:
        return None
    return expected_peak(model.metrics, policy)


@dataclass
class DriftMonitor:
    factor: float = 2.0        # warn when the median ratio exceeds this
    trials: int = 5            # over this many of the last trials
    remembered: int = 1000     # served tasks kept for matching trials
    served: OrderedDict = field(default_factory=OrderedDict)   # task id -> (policy, m)
    ratios: deque = field(default_factory=deque)

    def __post_init__(self) -> None:
        if not self.factor > 1:
            raise ValueError(f"drift_factor: {self.factor!r} must be > 1")
        if self.trials < 1:
            raise ValueError(f"drift_trials: {self.trials!r} must be >= 1")
        self.ratios = deque(self.ratios, maxlen=self.trials)

    @classmethod
    def from_params(cls, values: dict) -> DriftMonitor:
        """From the server's parameters (config/server.yaml)."""
        return cls(float(values["drift_factor"]), int(values["drift_trials"]))

    def answered(self, served_id: str, policy: str, expected_m: float | None) -> None:
        """A served answer: the first trial run with it (``policy``) is compared with
        ``expected_m`` (None: nothing is expected of it, not watched)."""
        self.served.pop(served_id, None)
        if expected_m is not None:
            self.served[served_id] = (policy, float(expected_m))
            while len(self.served) > self.remembered:
                self.served.popitem(last=False)

    def observe(self, served_id: str, policy: str, peak_m: float) -> float | None:
        """A trial's peak error [m]; its ratio when it ran a served answer not counted
        yet (the answer is then used up), else None."""
        entry = self.served.get(served_id)
        if entry is None or entry[0] != policy or not np.isfinite(peak_m):
            return None
        del self.served[served_id]
        ratio = float(peak_m) / entry[1]
        self.ratios.append(ratio)
        return ratio

    @property
    def median_ratio(self) -> float | None:
        return float(np.median(self.ratios)) if self.ratios else None

    @property
    def warning(self) -> bool:
        """The plant has changed: the last ``trials`` ratios' median exceeds ``factor``."""
        return len(self.ratios) == self.trials and self.median_ratio > self.factor

    def reset(self) -> None:
        """Forget the ratios (a model for the plant as it is now was swapped in)."""
        self.ratios.clear()
