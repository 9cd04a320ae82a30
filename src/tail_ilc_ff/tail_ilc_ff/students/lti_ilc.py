"""LTI-ILC: the expert's converged feedforward as one non-causal linear time-invariant
filter of the reference, fitted over the whole training set in the frequency domain.

For the linear part of the plant the converged ILC signal is f = G r with
G = (I - Q(I - LJ))^-1 Q L S (paper eq. 5): time-invariant, the same for every task.
With the velocity setpoint v = s r as input (zero at both ends of a rest-to-rest move,
so zero padding is exact), per FFT bin k

    G_v(k) = sum_i F_i(k) conj(V_i(k)) / (sum_i |V_i(k)|^2 + lambda max_k sum_i |V_i(k)|^2),

the least-squares LTI fit (ridge lambda). Its impulse response g, kept for lags
|m| <= ``taps`` (a Tukey taper over the outer half), is the filter: f = g * v, by FFT
convolution, for a reference of any length. It generalizes to any reference the expert
never saw, where the latent maps only span the training references.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import torch
from scipy.fft import irfft, next_fast_len, rfft

from tail_ilc_core.declared import declare, finite
from tail_ilc_ff.students.student_api import POSITIVE, FitContext, StudentKind, loader, positive


@dataclass(frozen=True)
class LtiSettings:
    """The one declaration of each setting (``train --set lti_ilc.NAME=VALUE``)."""

    taps: int = declare(4096, "impulse response kept for lags |m| <= this", "samples",
                        POSITIVE, positive)
    ridge: float = declare(1.0e-9, "ridge, relative to the largest bin power", "", ">= 0",
                           lambda v, p: finite(v) and v >= 0)


class LtiIlc:
    n_samples = None  # any length

    def __init__(self, settings: LtiSettings = LtiSettings()):
        self.settings = settings
        self.taps, self.ridge = int(settings.taps), float(settings.ridge)
        self.g = np.zeros(2 * self.taps + 1)   # impulse response at lags -taps..taps

    def fit(self, velocity: np.ndarray, feedforward: np.ndarray) -> LtiIlc:
        n = velocity.shape[1]
        n_fft = next_fast_len(n + 2 * self.taps, real=True)
        V, F = rfft(velocity, n=n_fft, axis=1), rfft(feedforward, n=n_fft, axis=1)
        power = np.sum(np.abs(V) ** 2, axis=0)
        G = np.sum(F * np.conj(V), axis=0) / (power + self.ridge * power.max())
        g = irfft(G, n=n_fft)
        lags = np.arange(-self.taps, self.taps + 1)
        outer = np.clip((np.abs(lags) - self.taps / 2) / (self.taps / 2), 0.0, 1.0)
        self.g = g[lags % n_fft] * (0.5 + 0.5 * np.cos(np.pi * outer))
        return self

    def predict(self, refs: dict, axis: str) -> np.ndarray:
        """f = g * v for the velocities (n_t, n) of ``axis``, any length -> (n_t, n) [N]."""
        v = np.atleast_2d(refs[axis]["velocity"])
        n = v.shape[1]
        n_fft = next_fast_len(n + 2 * self.taps + 1, real=True)
        kernel = np.zeros(n_fft)
        kernel[:self.taps + 1] = self.g[self.taps:]          # lags 0..taps
        kernel[n_fft - self.taps:] = self.g[:self.taps]      # lags -taps..-1
        y = irfft(rfft(v, n=n_fft, axis=1) * rfft(kernel), n=n_fft, axis=1)
        return y[:, :n]

    def spec(self) -> dict:
        return {"settings": asdict(self.settings)}

    @classmethod
    def from_spec(cls, spec: dict) -> LtiIlc:
        return cls(spec["settings"])

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.g": torch.as_tensor(self.g)}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        g = tensors[f"{prefix}.g"].numpy()
        if g.shape != (2 * self.taps + 1,):
            raise ValueError(f"{prefix}.g: shape {tuple(g.shape)}, expected "
                             f"({2 * self.taps + 1},)")
        self.g = g


# ---- training (registered in registry.py) -------------------------------------------
def fit_lti(ctx: FitContext) -> LtiIlc:
    t0 = time.perf_counter()
    lti = LtiIlc(ctx.cfg.lti_ilc).fit(ctx.own["velocity"][ctx.fit], ctx.learned[ctx.fit])
    ctx.log("lti_ilc", time.perf_counter() - t0)
    return lti


KIND = StudentKind("lti_ilc", "one non-causal LTI filter of the velocity setpoint", fit_lti,
                   loader("lti_ilc", LtiIlc, {}, LtiSettings), LtiSettings)
