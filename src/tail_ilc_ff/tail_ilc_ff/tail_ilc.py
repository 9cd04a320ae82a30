"""TAIL-ILC (paper eq. 10): pi_s = pi_D o pi_C o pi_E, and its linear-latent variant.

pi_E: r -> r_l = T_E,r r (DPCA of the references), pi_C: r_l -> f_l, pi_D: f_l ->
T_D,f f_l (DPCA of the expert's feedforward signals). Latents are standardized with the
training mean and spread before and after pi_C.

* ``tail_ilc``: pi_C an MLP n_l -> 3 x 800 ReLU -> n_l (Table I), the paper's student.
* ``tail_ilc_lin``: pi_C = a ridge-regression linear map between the latent spaces
  (closed form; exact for the linear part of the plant, where the converged ILC signal
  is a linear operator applied to r, paper eq. 5) plus the same MLP on the residual.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.mlp import TrainConfig, TrainLog, mlp, predict, train


@dataclass
class Standardizer:
    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, X: np.ndarray) -> Standardizer:
        std = X.std(axis=0)
        return cls(X.mean(axis=0), np.where(std > 0, std, 1.0))

    def apply(self, X: np.ndarray) -> np.ndarray:
        return (X - self.mean) / self.std

    def invert(self, Z: np.ndarray) -> np.ndarray:
        return Z * self.std + self.mean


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

    def predict(self, references: np.ndarray) -> np.ndarray:
        """f = T_D,f pi_C(T_E,r r) for references (n_t, n_d) -> (n_t, n_d). The decoder
        runs in float32 (the net's output is float32 anyway): half the bytes of that
        memory-bound product, a relative error of about 1e-7. The encoder stays float64:
        latents of small variance are differences of large sums, and standardizing them
        would amplify float32 rounding."""
        return self.dpca_f.decode(self.predict_latent(references), np.float32)

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        out = {f"{prefix}.net.{k}": v for k, v in self.net.state_dict().items()}
        out[f"{prefix}.W"] = torch.as_tensor(self.W)
        out[f"{prefix}.residual_scale"] = torch.tensor([self.residual_scale], dtype=torch.float64)
        for name, norm in (("norm_r", self.norm_r), ("norm_f", self.norm_f)):
            out[f"{prefix}.{name}.mean"] = torch.as_tensor(norm.mean)
            out[f"{prefix}.{name}.std"] = torch.as_tensor(norm.std)
        return out

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        state = {k[len(prefix) + 5:]: v for k, v in tensors.items()
                 if k.startswith(f"{prefix}.net.")}
        self.net.load_state_dict(state)
        self.W = tensors[f"{prefix}.W"].numpy()
        self.residual_scale = float(tensors[f"{prefix}.residual_scale"][0])
        self.norm_r = Standardizer(tensors[f"{prefix}.norm_r.mean"].numpy(),
                                   tensors[f"{prefix}.norm_r.std"].numpy())
        self.norm_f = Standardizer(tensors[f"{prefix}.norm_f.mean"].numpy(),
                                   tensors[f"{prefix}.norm_f.std"].numpy())
