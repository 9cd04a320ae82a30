"""Every student behind one interface, and the one registry of students.

A student maps the references of every planar axis of a task to the feedforward of its
model's axis::

    predict(refs: {axis: {position..snap: (n_t, n)}}, axis) -> (n_t, n) [N]
    n_samples: int | None      # the length it serves at most (None: any length)
    spec() -> dict             # what ``load`` needs to rebuild it (JSON, in model.json)
    tensors(prefix) / load_tensors(tensors, prefix)

A ``StudentKind`` says how to train one from the expert dataset (``fit(ctx)``) and how
to rebuild it from its spec (``load(spec, dpca_r, n_l_r, dpca_f, n_l_f)``). The model,
the trainer, the report and the demo read ``REGISTRY``. Adding a student (docs/develop.md):
its class in a module of its own, then here its ``_fit_<name>``, its schema in ``SPECS``
and its line in ``REGISTRY``, and the settings it trains with declared in
``training_config.py``. The order is the training order (nn_planar and seq_ilc use the
pitch and wavevectors basis_ff found).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch

from tail_ilc_ff.basis_ff import BasisFF, BasisSettings
from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.lti_ilc import LtiIlc
from tail_ilc_ff.mlp import TrainConfig
from tail_ilc_ff.nn_ilc import NnIlc
from tail_ilc_ff.planar_nets import NnPlanar, SeqIlc
from tail_ilc_ff.tail_ilc import TailIlc, apply_ridge, ridge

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

    def train_config(self, epochs: int, batch: int) -> TrainConfig:
        return TrainConfig(epochs, batch, self.cfg.learning_rate, self.cfg.seed)

    def log(self, name: str, seconds: float, curves=None, **extra) -> None:
        self.report.setdefault("t_train_s", {})[name] = seconds
        if curves is not None:
            self.report.setdefault("curves", {})[name] = {"train": curves.train_loss,
                                                          "val": curves.val_loss}
        if extra:
            self.report[name] = extra


@dataclass(frozen=True)
class StudentKind:
    name: str
    summary: str
    fit: Callable[[FitContext], Student]
    load: Callable[..., Student]       # (spec, dpca_r, n_l_r, dpca_f, n_l_f) -> Student


# ---- the students' training ---------------------------------------------------------
def _fit_tail(ctx: FitContext, name: str = "tail_ilc") -> TailIlc:
    cfg = ctx.cfg
    R, F = ctx.own["position"], ctx.learned
    tail = TailIlc(ctx.dpca_r, ctx.n_l_r, ctx.dpca_f, ctx.n_l_f, cfg.tail_hidden)
    t0 = time.perf_counter()
    log = tail.fit(R[ctx.fit], F[ctx.fit], ctx.train_config(cfg.tail_epochs, cfg.tail_batch),
                   (R[ctx.val], F[ctx.val]) if len(ctx.val) else None,
                   ctx.progress(name, cfg.tail_epochs))
    ctx.log(name, time.perf_counter() - t0, log)
    return tail


def _fit_tail_lin(ctx: FitContext) -> TailIlc:
    """Ridge map between the latent spaces (alpha chosen on held-out data), then the MLP
    on its residual, kept only where it lowers the held-out eta."""
    cfg, name = ctx.cfg, "tail_ilc_lin"
    R, F, fit, sel = ctx.own["position"], ctx.learned, ctx.fit, ctx.sel
    lin = TailIlc(ctx.dpca_r, ctx.n_l_r, ctx.dpca_f, ctx.n_l_f, cfg.tail_hidden, linear=True)
    t0 = time.perf_counter()
    rl_fit, fl_fit = ctx.dpca_r.encode(R[fit], ctx.n_l_r), ctx.dpca_f.encode(F[fit], ctx.n_l_f)
    mean_r, std_r = rl_fit.mean(0), np.where(rl_fit.std(0) > 0, rl_fit.std(0), 1.0)
    mean_f, std_f = fl_fit.mean(0), np.where(fl_fit.std(0) > 0, fl_fit.std(0), 1.0)
    Xf, Yf = (rl_fit - mean_r) / std_r, (fl_fit - mean_f) / std_f
    Xv = (ctx.dpca_r.encode(R[sel], ctx.n_l_r) - mean_r) / std_r
    scores = {alpha: eta(F[sel], ctx.dpca_f.decode(apply_ridge(ridge(Xf, Yf, alpha), Xv)
                                                    * std_f + mean_f))
              for alpha in cfg.ridge_alphas}
    lin.ridge_alpha = min(scores, key=scores.get)
    log = lin.fit(R[fit], F[fit], ctx.train_config(cfg.tail_epochs, cfg.tail_batch),
                  (R[ctx.val], F[ctx.val]) if len(ctx.val) else None,
                  ctx.progress(name, cfg.tail_epochs))
    kept = {}
    for scale in (0.0, 1.0):  # keep the residual MLP only if it helps on held-out data
        lin.residual_scale = scale
        kept[scale] = eta(F[sel], lin.predict_signals(R[sel]))
    lin.residual_scale = min(kept, key=kept.get)
    ctx.log(name, time.perf_counter() - t0, log, ridge_alpha=lin.ridge_alpha,
            residual_mlp_kept=lin.residual_scale == 1.0,
            val_eta_by_residual_scale={str(k): v for k, v in kept.items()})
    return lin


def _fit_lti(ctx: FitContext) -> LtiIlc:
    t0 = time.perf_counter()
    lti = LtiIlc(ctx.cfg.lti_taps, ctx.cfg.lti_ridge).fit(ctx.own["velocity"][ctx.fit],
                                                          ctx.learned[ctx.fit])
    ctx.log("lti_ilc", time.perf_counter() - t0)
    return lti


def basis_settings(ctx: FitContext) -> BasisSettings:
    cfg, s = ctx.cfg, ctx.settings
    missing = [k for k in ("q_cutoff_hz", "q_order") if getattr(s, k) is None]
    if missing:
        raise ValueError(f"basis_ff: the dataset's manifest has no {', '.join(missing)} "
                         "(the expert's Q, which the basis signals pass as its signal did)")
    return BasisSettings(float(s.sample_time), int(s.delay_samples),
                         float(s.q_cutoff_hz), int(s.q_order),
                         pitch_min_m=float(cfg.basis_pitch_range_m[0]),
                         pitch_max_m=float(cfg.basis_pitch_range_m[1]),
                         max_harmonic=int(cfg.basis_max_harmonic),
                         candidates=int(cfg.basis_candidates),
                         min_gain=float(cfg.basis_min_gain))


def _fit_basis(ctx: FitContext) -> BasisFF:
    t0 = time.perf_counter()
    basis = BasisFF(basis_settings(ctx), ctx.axis).fit(*ctx.part(ctx.fit), ctx.held_out())
    ctx.log("basis_ff", time.perf_counter() - t0, **basis.report)
    return basis


def _positions(ctx: FitContext) -> tuple[float, list]:
    """The pitch and wavevectors basis_ff found (trained first if it was not)."""
    basis = ctx.trained.get("basis_ff") or _fit_basis(ctx)
    return basis.wavenumber, list(basis.waves)


def _fit_nn(ctx: FitContext) -> NnIlc:
    cfg = ctx.cfg
    nn = NnIlc(cfg.nn_hidden)
    t0 = time.perf_counter()
    held = ctx.held_out()
    own = ctx.axis
    log = nn.fit({k: v[ctx.fit] for k, v in ctx.own.items()}, ctx.learned[ctx.fit],
                 ctx.train_config(cfg.nn_epochs, cfg.nn_batch),
                 (held[0][own], held[1]) if held else None, ctx.progress("nn_ilc", cfg.nn_epochs))
    ctx.log("nn_ilc", time.perf_counter() - t0, log)
    return nn


def _fit_nn_planar(ctx: FitContext) -> NnPlanar:
    cfg = ctx.cfg
    k, waves = _positions(ctx)
    nn = NnPlanar(basis_settings(ctx).features(), k, waves, cfg.planar_hidden,
                  cfg.planar_stride)
    t0 = time.perf_counter()
    log = nn.fit(*ctx.part(ctx.fit), ctx.train_config(cfg.planar_epochs, cfg.planar_batch),
                 ctx.held_out(), ctx.progress("nn_planar", cfg.planar_epochs))
    ctx.log("nn_planar", time.perf_counter() - t0, log)
    return nn


def _fit_seq(ctx: FitContext) -> SeqIlc:
    cfg = ctx.cfg
    k, waves = _positions(ctx)
    seq = SeqIlc(basis_settings(ctx).features(), k, waves, cfg.seq_channels, cfg.seq_kernel,
                 cfg.seq_levels, cfg.seq_decimation, cfg.seq_window)
    t0 = time.perf_counter()
    log = seq.fit(*ctx.part(ctx.fit), ctx.train_config(cfg.seq_epochs, cfg.seq_batch),
                  ctx.held_out(), ctx.progress("seq_ilc", cfg.seq_epochs))
    ctx.log("seq_ilc", time.perf_counter() - t0, log)
    return seq


def _valid(value, rule: tuple) -> bool:
    kind = rule[0]
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "axis":
        from tail_ilc_core.trajectory import AXES
        return value in AXES
    if kind == "waves":
        return isinstance(value, list) and len(value) <= 10**4 and all(
            isinstance(w, list) and len(w) == 2 and all(
                isinstance(n, int) and not isinstance(n, bool) and abs(n) <= 1000 for n in w)
            for w in value)
    if kind == "layers":
        return isinstance(value, list) and 1 <= len(value) <= 16 and all(
            isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= 100_000
            for h in value)
    if kind.endswith("?") and value is None:
        return True
    number = int if kind.rstrip("?") == "int" else (int, float)
    return (isinstance(value, number) and not isinstance(value, bool)
            and math.isfinite(value) and rule[1] <= value <= rule[2])


def checked(name: str, spec, schema: dict) -> dict:
    """``spec`` if every field of ``schema`` is there with its kind and range: "int" or
    "float" (lo, hi; "float?" may be None), "bool", "layers" (hidden layer sizes);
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


def _load_tail(linear: bool):
    def load(spec, dpca_r, n_l_r, dpca_f, n_l_f) -> TailIlc:
        spec = checked("tail_ilc", spec, {"hidden": ("layers",),
                                          "ridge_alpha": ("float", 0.0, 1e12)})
        return TailIlc(dpca_r, n_l_r, dpca_f, n_l_f, tuple(spec["hidden"]), linear=linear,
                       ridge_alpha=float(spec["ridge_alpha"]))
    return load


FEATURES = {"sample_time": ("float", 1e-7, 1.0), "delay_samples": ("int", 0, 10),
            "q_cutoff_hz": ("float", 1e-3, 1e6), "q_order": ("int", 1, 12),
            "q_pad_samples": ("int", 0, 10**6), "wavenumber": ("float", 0.0, 1e9),
            "waves": ("waves",)}
SPECS = {
    "lti_ilc": {"taps": ("int", 1, 10**6), "ridge": ("float", 0.0, 1.0)},
    "basis_ff": {**FEATURES, "pitch_min_m": ("float", 1e-6, 1e3),
                 "pitch_max_m": ("float", 1e-6, 1e3), "max_harmonic": ("int", 0, 50),
                 "score_harmonic": ("int", 0, 50), "refined_peaks": ("int", 0, 100),
                 "candidates": ("int", 0, 100), "max_waves": ("int", 0, 10**4),
                 "min_gain": ("float", 0.0, 1.0), "select_stride": ("int", 1, 10**6),
                 "fit_stride": ("int", 1, 10**6), "axis": ("axis",)},
    "nn_ilc": {"hidden": ("layers",)},
    "nn_planar": {**FEATURES, "hidden": ("layers",), "stride": ("int", 1, 10**6)},
    "seq_ilc": {**FEATURES, "channels": ("int", 1, 4096), "kernel": ("int", 1, 1025),
                "levels": ("int", 1, 24), "decimation": ("int", 1, 1024),
                "window": ("int", 1, 10**7)},
}


def _loader(name: str, cls):
    return lambda spec, *_: cls.from_spec(checked(name, spec, SPECS[name]))


REGISTRY: dict[str, StudentKind] = {k.name: k for k in (
    StudentKind("tail_ilc", "TAIL-ILC (paper eq. 10): DPCA encoder, MLP in latent space, "
                "DPCA decoder", _fit_tail, _load_tail(False)),
    StudentKind("tail_ilc_lin", "TAIL-ILC with a ridge map between the latent spaces",
                _fit_tail_lin, _load_tail(True)),
    StudentKind("lti_ilc", "one non-causal LTI filter of the velocity setpoint",
                _fit_lti, _loader("lti_ilc", LtiIlc)),
    StudentKind("basis_ff", "basis functions of every axis, modulated by a 2-D Fourier "
                "basis of the position (pitch and wavevectors found from the data)",
                _fit_basis, _loader("basis_ff", BasisFF)),
    StudentKind("nn_ilc", "NN-ILC (the paper's baseline): sample-wise MLP of (p, v, a, j)",
                _fit_nn, _loader("nn_ilc", NnIlc)),
    StudentKind("nn_planar", "sample-wise MLP of every axis' derivatives and the 2-D "
                "position features", _fit_nn_planar, _loader("nn_planar", NnPlanar)),
    StudentKind("seq_ilc", "temporal convolutional network over the whole reference, every "
                "axis and the 2-D position features", _fit_seq, _loader("seq_ilc", SeqIlc)),
)}
STUDENTS: tuple[str, ...] = tuple(REGISTRY)
