"""LTI-ILC: the expert's converged feedforward as one non-causal linear time-invariant
filter of the reference, fitted over the whole training set in the frequency domain.

For the linear part of the plant the converged ILC signal is f = G r with
G = (I - Q(I - LJ))^-1 Q L S (paper eq. 5): time-invariant, the same for every task.
With the velocity setpoint v = s r as input (zero at both ends of a rest-to-rest move,
so zero padding is exact), per FFT bin k

    G_v(k) = sum_i F_i(k) conj(V_i(k)) / (sum_i |V_i(k)|^2 + lambda max_k sum_i |V_i(k)|^2),

the least-squares LTI fit (ridge lambda). It generalizes to any reference the expert
never saw, where the latent maps only span the training references.
"""
from __future__ import annotations

import numpy as np
import torch
from scipy.fft import irfft, next_fast_len, rfft


class LtiIlc:
    def __init__(self, pad: int = 4096, ridge: float = 1e-9):
        self.pad, self.ridge = int(pad), float(ridge)
        self.G = None
        self.n = 0

    def _spectrum(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        n_fft = next_fast_len(self.n + 2 * self.pad, real=True)
        padded = np.zeros((X.shape[0], n_fft))
        padded[:, self.pad:self.pad + self.n] = X
        return rfft(padded, axis=1)

    def fit(self, velocity: np.ndarray, feedforward: np.ndarray) -> LtiIlc:
        self.n = velocity.shape[1]
        V, F = self._spectrum(velocity), self._spectrum(feedforward)
        power = np.sum(np.abs(V) ** 2, axis=0)
        self.G = np.sum(F * np.conj(V), axis=0) / (power + self.ridge * power.max())
        return self

    def predict(self, velocity: np.ndarray) -> np.ndarray:
        V = self._spectrum(velocity)
        n_fft = next_fast_len(self.n + 2 * self.pad, real=True)
        return irfft(V * self.G, n=n_fft, axis=1)[:, self.pad:self.pad + self.n]

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.G_real": torch.as_tensor(self.G.real),
                f"{prefix}.G_imag": torch.as_tensor(self.G.imag),
                f"{prefix}.shape": torch.tensor([self.n, self.pad], dtype=torch.int64),
                f"{prefix}.ridge": torch.tensor([self.ridge], dtype=torch.float64)}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        self.G = tensors[f"{prefix}.G_real"].numpy() + 1j * tensors[f"{prefix}.G_imag"].numpy()
        self.n, self.pad = (int(x) for x in tensors[f"{prefix}.shape"])
        self.ridge = float(tensors[f"{prefix}.ridge"][0])
