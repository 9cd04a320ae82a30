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

import numpy as np
import torch

from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.mlp import (
    Standardizer,
    TrainConfig,
    TrainLog,
    load_net,
    mlp,
    net_tensors,
    predict,
    train,
)


class LengthError(ValueError):
    """A reference longer than the trained length of a whole-signal student."""


def ridge(X: np.ndarray, Y: np.ndarray, alpha: float) -> np.ndarray:
    """W (n_x + 1, n_y) minimizing ||[X 1] W - Y||^2 + alpha ||W||^2 (intercept free)."""
    Xa = np.hstack([X, np.ones((len(X), 1))])
    reg = alpha * np.eye(Xa.shape[1])
    reg[-1, -1] = 0.0
    return np.linalg.solve(Xa.T @ Xa + reg, Xa.T @ Y)


def apply_ridge(W: np.ndarray, X: np.ndarray) -> np.ndarray:
    return X @ W[:-1] + W[-1]


class TailIlc:
    """The student policy in latent space; ``linear`` selects the variant."""

    def __init__(self, dpca_r: DPCA, n_l_r: int, dpca_f: DPCA, n_l_f: int,
                 hidden: tuple[int, ...] = (800, 800, 800), linear: bool = False,
                 ridge_alpha: float = 1e-6):
        self.dpca_r, self.n_l_r, self.dpca_f, self.n_l_f = dpca_r, n_l_r, dpca_f, n_l_f
        self.hidden, self.linear, self.ridge_alpha = hidden, linear, ridge_alpha
        self.net = mlp(n_l_r, hidden, n_l_f)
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
        return {"hidden": list(self.hidden), "linear": self.linear,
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
