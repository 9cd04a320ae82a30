"""ILC across trials: run a trial, update the feedforward, stop when the peak error in
the constant-velocity window no longer improves; keep the best trial.

The trial itself is a callable (``RunTrial``): the node makes it a ROS service call to
a sim, as it would be to a real stage. Nothing here imports rclpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ilc_expert.certificate import Certificate, convergence_certificate
from ilc_expert.frequency_ilc import FrequencyILC, ILCSettings
from mmpa_model.feedforward import mass_feedforward
from mmpa_model.parameters import MMPAParameters
from tail_ilc_core.trajectory import AXES, Trajectory

MODES = ("correction", "total")
"""correction: the ILC learns a signal on top of mass feedforward (applied = mass + f);
total: the ILC learns the whole feedforward from zero (applied = f)."""


def policy_label(mode: str) -> str:
    """The policy name of the applied feedforward: mass+ilc (correction) or ilc (total)."""
    return "mass+ilc" if mode == "correction" else "ilc"


class TrialFailed(RuntimeError):
    """A trial that could not be run or diverged; the message says why."""


class CertificateError(ValueError):
    """The run is refused: max |Q (1 - J L)| >= 1 for some axis."""


@dataclass
class TrialOutcome:
    """What the ILC needs from one trial: the error per DOF and its window metric."""

    error: dict[int, np.ndarray]          # measured e per moving DOF [m | rad]
    peak_error_constant_velocity: dict[int, float]


@dataclass
class LearnResult:
    learned: dict[int, np.ndarray]        # the learned ILC signal per DOF (best trial)
    applied: dict[int, np.ndarray]        # what was applied in the best trial
    error: dict[int, np.ndarray]          # error of the best trial
    best_trial: int
    trials: int
    converged: bool                       # stopped on tolerance (not max_trials / failure)
    history: list[dict[int, float]]       # peak CV error per trial and DOF
    certificates: dict[int, Certificate]
    mode: str
    message: str
    failed: bool = False
    failure: TrialFailed | None = None    # the failure that stopped the trials, typed

    @property
    def policy(self) -> str:
        """What the applied feedforward is: mass+ilc (correction mode) or ilc."""
        return policy_label(self.mode)

    @property
    def best_peak(self) -> float:
        return max(self.history[self.best_trial].values()) if self.history else math.nan


@dataclass
class Learner:
    """The ILC of one motion task (one reference per moving DOF)."""

    params: MMPAParameters
    references: dict[int, Trajectory]
    settings: ILCSettings = field(default_factory=ILCSettings.defaults)
    mode: str = "correction"
    force: bool = False

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode {self.mode!r} must be one of {', '.join(MODES)}")
        if not self.references:
            raise ValueError("references: at least one is needed")
        lengths = {t.n_samples for t in self.references.values()}
        if len(lengths) != 1:
            raise ValueError(f"references of unequal length {sorted(lengths)}")
        n = lengths.pop()
        self.filters = {d: FrequencyILC(self.params, d, n, self.settings) for d in self.references}
        self.certificates = {d: convergence_certificate(self.params, d, self.settings)
                             for d in self.references}
        bad = {AXES[d]: c for d, c in self.certificates.items() if not c.converges}
        if bad and not self.force:
            worst = ", ".join(f"{a}: {c.value:.3g} at {c.frequency_hz:.0f} Hz"
                              for a, c in bad.items())
            raise CertificateError(
                f"convergence certificate max|Q(1-JL)| >= 1 ({worst}); lower q_cutoff_hz "
                f"below the first |1-JL| = 1 crossing "
                f"({min(c.first_unity_hz for c in bad.values()):.0f} Hz) or force the run")
        self.base = {d: mass_feedforward(self.params, d, t.acceleration, t.jerk, t.snap)
                     if self.mode == "correction" else np.zeros(n)
                     for d, t in self.references.items()}

    def applied(self, learned: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
        return {d: self.base[d] + learned[d] for d in self.references}

    def warm_start(self, initial: dict[int, np.ndarray], n: int) -> dict[int, np.ndarray]:
        """The learned signal f_0 whose applied feedforward is ``initial`` (f_0 = initial
        - base); ValueError naming a DOF that is not the task's or of the wrong length."""
        learned = {d: np.zeros(n) for d in self.references}
        for d, f in initial.items():
            f = np.asarray(f, dtype=float)
            if d not in self.references:
                raise ValueError(f"initial feedforward of axis {AXES[d]}: the task moves "
                                 f"{', '.join(AXES[k] for k in self.references)}")
            if f.shape != (n,) or not np.all(np.isfinite(f)):
                raise ValueError(f"initial feedforward of axis {AXES[d]}: shape {f.shape} "
                                 f"(finite values needed), the task has {n} samples")
            learned[d] = f - self.base[d]
        return learned

    def learn(self, run_trial: Callable[[dict[int, np.ndarray], int], TrialOutcome],
              max_trials: int, tolerance: float, patience: int = 2,
              on_trial: Callable[[int, TrialOutcome], None] | None = None,
              should_stop: Callable[[], bool] | None = None,
              initial: dict[int, np.ndarray] | None = None) -> LearnResult:
        """Trials k = 0..max_trials-1 with f_{k+1} = Q(f_k + alpha L e_k).

        ``initial``: the whole feedforward of trial 0 per DOF [N] (a warm start, such
        as the served answer; a DOF it leaves out starts from the mode's base); None:
        trial 0 applies the base alone (mass feedforward, or zero). Stops early when
        ``patience`` trials in a row improve the best peak constant-velocity error (max
        over DOFs) by less than ``tolerance`` [m].
        """
        if int(max_trials) < 1:
            raise ValueError(f"max_trials {max_trials!r} must be >= 1")
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise ValueError(f"tolerance {tolerance!r} must be finite and >= 0 m")
        n = next(iter(self.references.values())).n_samples
        learned = self.warm_start(initial or {}, n)
        history: list[dict[int, float]] = []
        best = None
        stale = 0
        message = f"stopped after max_trials = {max_trials}"
        converged = failed = False
        failure: TrialFailed | None = None
        for k in range(int(max_trials)):
            if should_stop is not None and should_stop():
                message = f"stopped on request after {k} trials"
                break
            applied = self.applied(learned)
            try:
                outcome = run_trial(applied, k)
            except TrialFailed as exc:
                message, failed, failure = f"trial {k} failed: {exc}", True, exc
                break
            history.append(dict(outcome.peak_error_constant_velocity))
            peak = max(outcome.peak_error_constant_velocity.values())
            if on_trial is not None:
                on_trial(k, outcome)
            if best is None or peak < best[0] - tolerance:
                stale = 0
            else:
                stale += 1
            if best is None or peak < best[0]:
                best = (peak, k, {d: v.copy() for d, v in learned.items()}, applied,
                        outcome.error)
            if stale >= patience:
                message = (f"converged: {patience} trial(s) improved the peak error by less "
                           f"than {tolerance:g} m")
                converged = True
                break
            learned = {d: self.filters[d].update(learned[d], outcome.error[d])
                       for d in self.references}
        if best is None:
            return LearnResult({}, {}, {}, -1, len(history), False, history,
                               self.certificates, self.mode, message, failed=True,
                               failure=failure)
        _, k_best, f_best, applied_best, error_best = best
        return LearnResult(f_best, applied_best, error_best, k_best, len(history), converged,
                           history, self.certificates, self.mode, message, failed, failure)
