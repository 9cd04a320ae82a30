"""TAIL-ILC (paper eq. 10): pi_s = pi_D o pi_C o pi_E, and its linear-latent variant.

pi_E: r -> r_l = T_E,r r (DPCA of the references), pi_C: r_l -> f_l, pi_D: f_l ->
T_D,f f_l (DPCA of the expert's feedforward signals). Latents are standardized with the
training mean and spread before and after pi_C.

* ``tail_ilc``: pi_C an MLP n_l -> 3 x 800 ReLU -> n_l (Table I), the paper's student.
* ``tail_ilc_lin``: pi_C = a ridge-regression linear map between the latent spaces
  (closed form; exact for the linear part of the plant, where the converged ILC signal
  is a linear operator applied to r, paper eq. 5) plus the same MLP on the residual.

Both map whole signals of the trained length n_d (the paper's main limitation). A
shorter reference is served by holding it at rest (its last position) up to n_d and
cutting the prediction back; a longer one is refused (``LengthError``).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import torch

from tail_ilc_core.declared import declare, finite
from tail_ilc_ff.errors import LengthError
from tail_ilc_ff.students.dpca import DPCA
from tail_ilc_ff.students.mlp import (
    Standardizer,
    TrainConfig,
    TrainLog,
    load_net,
    mlp,
    net_tensors,
    predict,
    train,
)
from tail_ilc_ff.students.student_api import (
    LAYERS,
    POSITIVE,
    FitContext,
    StudentKind,
    checked_spec,
    eta,
    layers,
    non_negative,
    positive,
)


def ridge(X: np.ndarray, Y: np.ndarray, alpha: float) -> np.ndarray:
    """W (n_x + 1, n_y) minimizing ||[X 1] W - Y||^2 + alpha ||W||^2 (intercept free)."""
    Xa = np.hstack([X, np.ones((len(X), 1))])
    reg = alpha * np.eye(Xa.shape[1])
    reg[-1, -1] = 0.0
    return np.linalg.solve(Xa.T @ Xa + reg, Xa.T @ Y)


def apply_ridge(W: np.ndarray, X: np.ndarray) -> np.ndarray:
    return X @ W[:-1] + W[-1]


@dataclass(frozen=True)
class TailSettings:
    """The one declaration of each setting of tail_ilc and tail_ilc_lin (``train --set
    tail_ilc.NAME=VALUE``)."""

    hidden: tuple = declare((800, 800, 800), "hidden layers", "", LAYERS, layers)
    epochs: int = declare(5000, "epochs", "", POSITIVE, positive)
    patience: int = declare(
        300, "stop once the held-out loss has not fallen for this many epochs, keeping "
        "the weights of its best epoch; 0 = train every epoch", "", "an integer >= 0",
        non_negative)
    batch: int = declare(128, "minibatch", "", POSITIVE, positive)
    ridge_alphas: tuple = declare(
        (1.0e-6, 1.0e-4, 1.0e-2, 1.0), "tail_ilc_lin: ridges tried, chosen on held-out "
        "trajectories", "", "one or more values > 0", lambda v, p: len(v) > 0 and finite(v)
        and min(v) > 0)


class TailIlc:
    """The student policy in latent space; ``linear`` selects the variant."""

    def __init__(self, dpca_r: DPCA, n_l_r: int, dpca_f: DPCA, n_l_f: int,
                 settings: TailSettings = TailSettings(), linear: bool = False,
                 ridge_alpha: float = 1e-6):
        self.dpca_r, self.n_l_r, self.dpca_f, self.n_l_f = dpca_r, n_l_r, dpca_f, n_l_f
        self.settings, self.linear, self.ridge_alpha = settings, linear, ridge_alpha
        self.hidden = tuple(int(h) for h in settings.hidden)
        self.net = mlp(n_l_r, self.hidden, n_l_f)
        self.W = np.zeros((n_l_r + 1, n_l_f))
        self.residual_scale = 1.0
        self.norm_r = self.norm_f = None

    @property
    def n_samples(self) -> int:
        """The trained length n_d [samples]."""
        return int(self.dpca_r.basis.shape[0])

    def held_to_length(self, references: np.ndarray) -> np.ndarray:
        """References (n_t, n <= n_d) held at their last value up to n_d samples."""
        references = np.atleast_2d(references)
        n, n_d = references.shape[1], self.n_samples
        if n > n_d:
            raise LengthError(f"reference.position: {n} samples, this model's whole-signal "
                              f"students serve at most their trained length {n_d}")
        if n == n_d:
            return references
        tail = np.repeat(references[:, -1:], n_d - n, axis=1)
        return np.concatenate([references, tail], axis=1)

    def latents(self, references: np.ndarray) -> np.ndarray:
        """Standardized r_l of references (n_t, n_d)."""
        return self.norm_r.apply(self.dpca_r.encode(references, self.n_l_r))

    def fit(self, references: np.ndarray, feedforward: np.ndarray, config: TrainConfig,
            val: tuple[np.ndarray, np.ndarray] | None = None, on_epoch=None) -> TrainLog:
        rl = self.dpca_r.encode(references, self.n_l_r)
        fl = self.dpca_f.encode(feedforward, self.n_l_f)
        self.norm_r, self.norm_f = Standardizer.fit(rl), Standardizer.fit(fl)
        X, Y = self.norm_r.apply(rl), self.norm_f.apply(fl)
        Xv = Yv = None
        if val is not None:
            Xv = self.latents(val[0])
            Yv = self.norm_f.apply(self.dpca_f.encode(val[1], self.n_l_f))
        if self.linear:
            self.W = ridge(X, Y, self.ridge_alpha)
            Y = Y - apply_ridge(self.W, X)
            if Yv is not None:
                Yv = Yv - apply_ridge(self.W, Xv)
        return train(self.net, X, Y, config, Xv, Yv, on_epoch, eval_every=10)

    def predict_latent(self, references: np.ndarray) -> np.ndarray:
        X = self.latents(np.atleast_2d(references))
        Z = predict(self.net, X)
        if self.linear:
            Z = apply_ridge(self.W, X) + self.residual_scale * Z
        return self.norm_f.invert(Z)

    def predict_signals(self, references: np.ndarray) -> np.ndarray:
        """f = T_D,f pi_C(T_E,r r) for references (n_t, n <= n_d) -> (n_t, n). The
        decoder runs in float32 (the net's output is float32 anyway): half the bytes of
        that memory-bound product, a relative error of about 1e-7. The encoder stays
        float64: latents of small variance are differences of large sums, and
        standardizing them would amplify float32 rounding."""
        n = np.atleast_2d(references).shape[1]
        held = self.held_to_length(references)
        return self.dpca_f.decode(self.predict_latent(held), np.float32)[:, :n]

    def predict(self, refs: dict, axis: str) -> np.ndarray:
        """The feedforward of ``axis`` from its reference positions (n_t, n)."""
        return self.predict_signals(refs[axis]["position"])

    def spec(self) -> dict:
        return {"settings": asdict(self.settings), "linear": self.linear,
                "ridge_alpha": self.ridge_alpha}

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {**net_tensors(self.net, f"{prefix}.net"), f"{prefix}.W": torch.as_tensor(self.W),
                f"{prefix}.residual_scale": torch.tensor([self.residual_scale],
                                                         dtype=torch.float64),
                **self.norm_r.tensors(f"{prefix}.norm_r"),
                **self.norm_f.tensors(f"{prefix}.norm_f")}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        load_net(self.net, tensors, f"{prefix}.net")
        self.W = tensors[f"{prefix}.W"].numpy()
        self.residual_scale = float(tensors[f"{prefix}.residual_scale"][0])
        self.norm_r = Standardizer.from_tensors(tensors, f"{prefix}.norm_r")
        self.norm_f = Standardizer.from_tensors(tensors, f"{prefix}.norm_f")


# ---- training: TAIL-ILC and its latent-linear variant (registered in registry.py) ----
def fit_tail(ctx: FitContext, name: str = "tail_ilc") -> TailIlc:
    s = ctx.cfg.tail_ilc
    R, F = ctx.own["position"], ctx.learned
    tail = TailIlc(ctx.dpca_r, ctx.n_l_r, ctx.dpca_f, ctx.n_l_f, s)
    t0 = time.perf_counter()
    config = ctx.train_config(s.epochs, s.batch, s.patience)
    log = tail.fit(R[ctx.fit], F[ctx.fit], config,
                   (R[ctx.val], F[ctx.val]) if len(ctx.val) else None,
                   ctx.progress(name, s.epochs))
    ctx.log(name, time.perf_counter() - t0, log)
    return tail


def fit_tail_lin(ctx: FitContext) -> TailIlc:
    """Ridge map between the latent spaces (alpha chosen on held-out data), then the MLP
    on its residual, kept only where it lowers the held-out eta."""
    s, name = ctx.cfg.tail_ilc, "tail_ilc_lin"
    R, F, fit, sel = ctx.own["position"], ctx.learned, ctx.fit, ctx.sel
    lin = TailIlc(ctx.dpca_r, ctx.n_l_r, ctx.dpca_f, ctx.n_l_f, s, linear=True)
    t0 = time.perf_counter()
    rl_fit, fl_fit = ctx.dpca_r.encode(R[fit], ctx.n_l_r), ctx.dpca_f.encode(F[fit], ctx.n_l_f)
    mean_r, std_r = rl_fit.mean(0), np.where(rl_fit.std(0) > 0, rl_fit.std(0), 1.0)
    mean_f, std_f = fl_fit.mean(0), np.where(fl_fit.std(0) > 0, fl_fit.std(0), 1.0)
    Xf, Yf = (rl_fit - mean_r) / std_r, (fl_fit - mean_f) / std_f
    Xv = (ctx.dpca_r.encode(R[sel], ctx.n_l_r) - mean_r) / std_r
    scores = {alpha: eta(F[sel], ctx.dpca_f.decode(apply_ridge(ridge(Xf, Yf, alpha), Xv)
                                                    * std_f + mean_f))
              for alpha in s.ridge_alphas}
    lin.ridge_alpha = min(scores, key=scores.get)
    config = ctx.train_config(s.epochs, s.batch, s.patience)
    log = lin.fit(R[fit], F[fit], config,
                  (R[ctx.val], F[ctx.val]) if len(ctx.val) else None,
                  ctx.progress(name, s.epochs))
    kept = {}
    for scale in (0.0, 1.0):  # keep the residual MLP only if it helps on held-out data
        lin.residual_scale = scale
        kept[scale] = eta(F[sel], lin.predict_signals(R[sel]))
    lin.residual_scale = min(kept, key=kept.get)
    ctx.log(name, time.perf_counter() - t0, log, ridge_alpha=lin.ridge_alpha,
            residual_mlp_kept=lin.residual_scale == 1.0,
            val_eta_by_residual_scale={str(k): v for k, v in kept.items()})
    return lin


def load_tail(linear: bool):
    def load(spec, dpca_r, n_l_r, dpca_f, n_l_f) -> TailIlc:
        spec = checked_spec("tail_ilc_lin" if linear else "tail_ilc", spec,
                            {"ridge_alpha": ("float", 0.0, 1e12)}, TailSettings)
        return TailIlc(dpca_r, n_l_r, dpca_f, n_l_f, spec["settings"], linear=linear,
                       ridge_alpha=float(spec["ridge_alpha"]))
    return load


TAIL_ILC = StudentKind("tail_ilc", "TAIL-ILC (paper eq. 10): DPCA encoder, MLP in latent "
                       "space, DPCA decoder", fit_tail, load_tail(False), TailSettings)
TAIL_ILC_LIN = StudentKind("tail_ilc_lin", "TAIL-ILC with a ridge map between the latent "
                           "spaces", fit_tail_lin, load_tail(True), TailSettings,
                           section="tail_ilc")
