"""The interface every student has, what its training gets, and how a student is
registered (``StudentKind``; the registry itself is registry.py).

A student maps the references of every planar axis of a task to the feedforward of its
model's axis::

    predict(refs: {axis: {position..snap: (n_t, n)}}, axis) -> (n_t, n) [N]
    n_samples: int | None      # the length it serves at most (None: any length)
    spec() -> dict             # what ``load`` needs to rebuild it (JSON, in model.json)
    tensors(prefix) / load_tensors(tensors, prefix)

A ``StudentKind`` says how to train one from the expert dataset (``fit(ctx)``), how to
rebuild it from its spec (``load(spec, dpca_r, n_l_r, dpca_f, n_l_f)``) and which
settings it has: one dataclass declared with ``tail_ilc_core.declared``, the only
declaration of each of them. It becomes a section of ``TrainingConfig`` (``cfg.<section>``,
``train --set <section>.NAME=VALUE``, a mapping in config/train.yaml) and is stored in
the student's spec (``"settings"``), where the loader checks it by the same declaration
(``settings_from``): a value ``train`` accepts is a value a model may hold. What a
student learned (wavevectors, grids, a ridge it chose) is checked by a schema of kinds
and ranges (``checked``).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

import numpy as np
import torch

from tail_ilc_core.declared import finite, settings_from
from tail_ilc_ff.students.dpca import DPCA
from tail_ilc_ff.students.mlp import TrainConfig

Refs = dict[str, dict[str, np.ndarray]]
"""References of a task's planar axes: {axis: {position..snap: (n_t, n)}}."""



class Student(Protocol):
    n_samples: int | None

    def predict(self, refs: Refs, axis: str) -> np.ndarray: ...
    def spec(self) -> dict: ...
    def tensors(self, prefix: str) -> dict[str, torch.Tensor]: ...
    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None: ...


def eta(F: np.ndarray, F_hat: np.ndarray) -> float:
    """Paper eq. 16: mean over trajectories of ||f_i - f_hat_i||_2 [N]."""
    return float(np.mean(np.linalg.norm(np.asarray(F) - np.asarray(F_hat), axis=1)))


def take(refs: Refs, idx) -> Refs:
    """The tasks ``idx`` of references."""
    return {a: {k: v[idx] for k, v in sig.items()} for a, sig in refs.items()}


@dataclass
class FitContext:
    """What every student's training may use."""

    cfg: Any                               # TrainingConfig
    settings: Any                          # ModelConfig: axis, sample_time, delay_samples, q_*
    refs: Refs                             # references of every record, (n_t, n_d) each
    learned: np.ndarray                    # the expert's signals of the axis (n_t, n_d) [N]
    fit: np.ndarray                        # indices the students fit on
    val: np.ndarray                        # held-out indices (may be empty)
    dpca_r: DPCA
    n_l_r: int
    dpca_f: DPCA
    n_l_f: int
    progress: Callable[[str, int], Callable | None] = lambda name, total: None
    trained: dict = field(default_factory=dict)     # name -> student, so far
    report: dict = field(default_factory=dict)      # curves, t_train_s, per student

    @property
    def axis(self) -> str:
        return self.settings.axis

    @property
    def own(self) -> dict[str, np.ndarray]:
        """The references of the model's own axis."""
        return self.refs[self.axis]

    @property
    def sel(self) -> np.ndarray:
        """Where choices are made: held-out trajectories, else the fit set."""
        return self.val if len(self.val) else self.fit

    def part(self, idx) -> tuple[Refs, np.ndarray]:
        return take(self.refs, idx), self.learned[idx]

    def held_out(self):
        return self.part(self.val) if len(self.val) else None

    def train_config(self, epochs: int, batch: int, patience: int = 0) -> TrainConfig:
        """Adam at the configured rate and seed; ``patience`` > 0 stops early on the
        held-out loss (mlp.train: only when it is given held-out tasks)."""
        return TrainConfig(epochs, batch, self.cfg.learning_rate, self.cfg.seed, patience)

    def train_net(self, name: str, student, settings, patience: int = 0):
        """``student.fit`` on the fit tasks with the held-out ones watched, ``settings``'
        epochs and batch, progress and the log under ``name``; the student."""
        t0 = time.perf_counter()
        log = student.fit(*self.part(self.fit), self.train_config(
            settings.epochs, settings.batch, patience), self.held_out(),
            self.progress(name, settings.epochs))
        self.log(name, time.perf_counter() - t0, log)
        return student

    def log(self, name: str, seconds: float, curves=None, **extra) -> None:
        self.report.setdefault("t_train_s", {})[name] = seconds
        if curves is not None:
            self.report.setdefault("curves", {})[name] = {"train": curves.train_loss,
                                                          "val": curves.val_loss}
            if curves.best_epoch is not None:   # early stopping watched the held-out loss
                extra = {"epochs_run": len(curves.train_loss),
                         "best_epoch": curves.best_epoch,
                         "stopped_early": curves.stopped_early, **extra}
        if extra:
            self.report[name] = extra


@dataclass(frozen=True)
class StudentKind:
    name: str
    summary: str
    fit: Callable[[FitContext], Student]
    load: Callable[..., Student]       # (spec, dpca_r, n_l_r, dpca_f, n_l_f) -> Student
    settings: type | None = None       # its declared settings (a section of TrainingConfig)
    section: str = ""                  # that section's name, when another student's
    #                                    (tail_ilc_lin trains with tail_ilc's); else name

    @property
    def settings_section(self) -> str:
        return self.section or self.name


def _valid(value, rule: tuple) -> bool:
    kind = rule[0]
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "axis":
        from tail_ilc_core.trajectory import AXES
        return value in AXES
    if kind == "wavevectors":     # [[k_x, k_y], ...] [rad/m]
        return isinstance(value, list) and len(value) <= 10**4 and all(
            isinstance(w, list) and len(w) == 2 and _numbers(w, 1e7) for w in value)
    if kind == "numbers":
        return isinstance(value, list) and 1 <= len(value) <= 100 and _numbers(value, 1e9)
    if kind == "pair":
        return isinstance(value, list) and len(value) == 2 and _numbers(value, 1e3)
    if kind == "grid":            # None or [x0, y0, h, n_x, n_y] of a SplineGrid
        return value is None or (
            isinstance(value, list) and len(value) == 5 and _numbers(value[:3], 1e3)
            and value[2] > 0 and all(isinstance(n, int) and not isinstance(n, bool)
                                     and 1 <= n <= 2000 for n in value[3:]))
    if kind == "layers":
        return isinstance(value, list) and 1 <= len(value) <= 16 and all(
            isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= 100_000
            for h in value)
    if kind.endswith("?") and value is None:
        return True
    number = int if kind.rstrip("?") == "int" else (int, float)
    return (isinstance(value, number) and not isinstance(value, bool)
            and math.isfinite(value) and rule[1] <= value <= rule[2])


def _numbers(values, bound: float) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
               and abs(v) <= bound for v in values)


def checked(name: str, spec, schema: dict) -> dict:
    """``spec`` if every field of ``schema`` is there with its kind and range: "int" or
    "float" (lo, hi; "float?" may be None), "bool", "layers" (hidden layer sizes),
    "wavevectors", "pair", "grid";
    ValueError naming the field otherwise (a model.json edited by hand or by someone else
    is refused at load, not half-used at the first request)."""
    if not isinstance(spec, dict):
        raise ValueError(f"student_specs.{name}: a mapping, got {type(spec).__name__}")
    for key, rule in schema.items():
        if not _valid(spec.get(key), rule):
            raise ValueError(f"student_specs.{name}.{key}: {spec.get(key)!r} is not a valid "
                             f"{rule[0]}" + (f" in [{rule[1]}, {rule[2]}]" if len(rule) > 1
                                             else ""))
    return spec


def checked_spec(name: str, spec, learned: dict, settings: type | None = None) -> dict:
    """``spec`` with what the student learned checked by the schema ``learned`` and its
    ``"settings"`` rebuilt by their declaration (every one of them there), or a
    ValueError naming the field (``student_specs.NAME.FIELD``)."""
    spec = checked(name, spec, learned)
    if settings is None:
        return spec
    where = f"student_specs.{name}.settings"
    given = spec.get("settings")
    missing = [f.name for f in fields(settings) if f.name not in (given or {})]
    if isinstance(given, dict) and missing:
        raise ValueError(f"{where}: missing {', '.join(missing)}")
    return {**spec, "settings": settings_from(settings, given, where)}


def loader(name: str, cls, learned: dict, settings: type | None = None):
    """``load`` of a student that rebuilds itself from its checked spec alone."""
    return lambda spec, *_: cls.from_spec(checked_spec(name, spec, learned, settings))


# the planar features' settings in a spec (basis_ff, nn_planar, seq_ilc)
FEATURES = {"sample_time": ("float", 1e-7, 1.0), "delay_samples": ("int", 0, 10),
            "q_cutoff_hz": ("float", 1e-3, 1e6), "q_order": ("int", 1, 12),
            "q_pad_samples": ("int", 0, 10**6)}


# ---- checks of declared training settings -------------------------------------------
POSITIVE, LAYERS = "an integer > 0", "one or more layer widths > 0"


def positive(v, _p) -> bool:
    return not isinstance(v, bool) and int(v) == v and v > 0


def layers(v, p) -> bool:
    return len(v) > 0 and all(positive(n, p) for n in v)


def non_negative(v, _p) -> bool:
    return not isinstance(v, bool) and int(v) == v and v >= 0


def fraction(v, _p) -> bool:
    return finite(v) and 0 <= v < 1
