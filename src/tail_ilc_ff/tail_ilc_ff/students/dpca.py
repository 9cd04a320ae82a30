"""Dual principal component analysis (paper eqs. 23-27).

For a data matrix H (n_d x n_t, one signal per column, n_d >> n_t) the eigenproblem of
the small n_t x n_t matrix H^T H = V Lambda V^T gives the singular values
Sigma = Lambda^(1/2) and, for the first n_l components,

    encoder  T_E = Sigma^-1 V^T H^T   (n_l x n_d),   r_l = T_E r      (eqs. 23-24)
    decoder  T_D = H V Sigma^-1       (n_d x n_l),   r'  = T_D r_l    (eqs. 25-26)

(T_D = T_E^T: the left singular vectors). The reconstruction part of eta (eq. 22, first
term), mean_i ||h_i - T_D T_E h_i||_2, chooses n_l.
"""
from __future__ import annotations

import numpy as np


class DPCA:
    """Fitted on the columns of H; keeps up to ``max_components`` components."""

    def __init__(self, H: np.ndarray, max_components: int | None = None,
                 rank_tolerance: float = 1e-12):
        H = np.asarray(H, dtype=np.float64)
        if H.ndim != 2 or H.shape[1] < 1:
            raise ValueError(f"H must be (n_d, n_t) with n_t >= 1, got {H.shape}")
        gram = H.T @ H
        lam, V = np.linalg.eigh(gram)
        order = np.argsort(lam)[::-1]
        lam, V = lam[order], V[:, order]
        keep = lam > rank_tolerance * max(lam[0], np.finfo(float).tiny)
        if max_components is not None:
            keep[max_components:] = False
        self.singular_values = np.sqrt(lam[keep])
        self.basis = (H @ V[:, keep]) / self.singular_values   # T_D for all kept components
        self.n_components = int(keep.sum())
        self._encoders: dict = {}

    @classmethod
    def from_basis(cls, basis: np.ndarray, singular_values: np.ndarray) -> DPCA:
        """A DPCA restored from its saved basis (T_D) and singular values."""
        obj = cls.__new__(cls)
        obj.basis = np.asarray(basis, dtype=np.float64)
        obj.singular_values = np.asarray(singular_values, dtype=np.float64)
        obj.n_components = obj.basis.shape[1]
        obj._encoders = {}
        return obj

    def encoder(self, n_l: int) -> np.ndarray:
        """T_E (n_l x n_d)."""
        return self.basis[:, :n_l].T

    def operator(self, n_l: int, dtype=np.float64) -> np.ndarray:
        """T_E (n_l x n_d) as a C-contiguous array of ``dtype``, made once and kept:
        a prediction reads it once, row by row (the projections are memory-bound)."""
        key = (n_l, np.dtype(dtype).name)
        if key not in self._encoders:
            self._encoders[key] = np.ascontiguousarray(self.basis[:, :n_l].T, dtype=dtype)
        return self._encoders[key]

    def encode(self, X: np.ndarray, n_l: int, dtype=np.float64) -> np.ndarray:
        """Latents r_l = T_E x of signals X (n_t, n_d) -> (n_t, n_l) (eq. 24), computed
        in ``dtype`` (the result is float64)."""
        T_E = self.operator(n_l, dtype)
        return (np.asarray(X, dtype=dtype) @ T_E.T).astype(np.float64, copy=False)

    def decode(self, Z: np.ndarray, dtype=np.float64) -> np.ndarray:
        """Signals T_D z of latents Z (n_t, n_l) -> (n_t, n_d) (eq. 26), in ``dtype``."""
        Z = np.asarray(Z)
        T_E = self.operator(Z.shape[-1], dtype)
        return (Z.astype(dtype, copy=False) @ T_E).astype(np.float64, copy=False)

    def reconstruction_curve(self, X: np.ndarray) -> np.ndarray:
        """mean_i ||x_i - T_D T_E x_i||_2 for n_l = 0..n_components (eq. 22, first term),
        from ||x||^2 - sum_{j <= n_l} (u_j^T x)^2."""
        X = np.asarray(X, dtype=np.float64)
        coeff2 = (X @ self.basis) ** 2
        total = np.sum(X**2, axis=1)
        residual2 = total[:, None] - np.concatenate(
            [np.zeros((X.shape[0], 1)), np.cumsum(coeff2, axis=1)], axis=1)
        return np.mean(np.sqrt(np.maximum(residual2, 0.0)), axis=0)

    def choose_n_l(self, X: np.ndarray, relative_tolerance: float) -> int:
        """Smallest n_l whose reconstruction error is <= tolerance x mean ||x||."""
        curve = self.reconstruction_curve(X)
        target = relative_tolerance * float(np.mean(np.linalg.norm(X, axis=1)))
        ok = np.nonzero(curve <= target)[0]
        return max(1, int(ok[0])) if len(ok) else self.n_components
