"""Frequency-domain ILC for one DOF: f_{k+1} = Q (f_k + alpha L e_k)   (paper eq. 2).

With e = S r - J f and J = S P z^-d (P: ZOH plant, d samples of delay), the ideal
learning filter is L = J^-1 = z^d P^-1 + K. The ZOH double integrator has a zero at
z = -1, so P^-1 is not inverted exactly: it is approximated from the nominal model as

    P_hat^-1 ~ z^(1/2) (m_hat (z - 2 + z^-1) / Ts^2 - k_hat),

a central second difference advanced half a sample (the ZOH's average delay), i.e. the
nominal P^-1 part is advanced by d + 1/2 samples in total. K e is computed exactly (the
controller is known) by recursive filtering from rest. Q is the zero-phase square of a
digital Butterworth lowpass, |B(e^{jw})|^2 = 1 / (1 + (tan(w Ts/2) / tan(w_c Ts/2))^2N),
i.e. forward-backward filtering, applied on an FFT grid. Signals are padded with their
edge values to a length >= n + 2 pad before every FFT, so nothing wraps around.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from mmpa_sim.controller import design_controller
from mmpa_sim.parameters import MMPAParameters
from scipy.fft import irfft, next_fast_len, rfft
from scipy.signal import lfilter


def q_magnitude(freqs_hz: np.ndarray, cutoff_hz: float, order: int,
                sample_time: float) -> np.ndarray:
    """|B(e^{jw})|^2 of an order-N digital (bilinear) Butterworth lowpass: the zero-phase
    robustness filter Q of forward-backward filtering."""
    warp = np.tan(np.pi * np.asarray(freqs_hz, dtype=float) * sample_time)
    return 1.0 / (1.0 + (warp / np.tan(np.pi * cutoff_hz * sample_time)) ** (2 * order))


def inverse_plant_response(freqs_hz: np.ndarray, params: MMPAParameters, dof: int) -> np.ndarray:
    """z^d P_hat^-1 at e^{jw Ts}: the non-causal nominal-plant part of L."""
    ts = params.sample_time
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    inertia = params.nominal_inertia()[dof]
    stiffness = params.negative_stiffness[dof]
    second_difference = (2 * np.cos(w * ts) - 2) / ts**2
    advance = np.exp(1j * w * ts * (params.delay_samples + 0.5))
    return advance * (inertia * second_difference - stiffness)


def learning_filter_response(freqs_hz: np.ndarray, params: MMPAParameters, dof: int,
                             gain: float = 1.0) -> np.ndarray:
    """alpha L(e^{jw Ts}) = alpha (z^d P_hat^-1 + K): for certificates and plots."""
    z = np.exp(1j * 2 * np.pi * np.asarray(freqs_hz, dtype=float) * params.sample_time)
    K = design_controller(params).frequency_response(z)[dof]
    return gain * (inverse_plant_response(freqs_hz, params, dof) + K)


@dataclass(frozen=True)
class ILCSettings:
    q_cutoff_hz: float = 300.0     # robustness filter cutoff [Hz]
    q_order: int = 4               # Butterworth order (Q has order 2N, zero phase)
    learning_gain: float = 1.0     # alpha in (0, 2)
    pad_samples: int = 4096        # edge padding against wrap-around [samples]

    def validate(self, sample_time: float) -> None:
        nyquist = 0.5 / sample_time
        if not (np.isfinite(self.q_cutoff_hz) and 0 < self.q_cutoff_hz < nyquist):
            raise ValueError(f"q_cutoff_hz {self.q_cutoff_hz!r} must be in (0, {nyquist:g}) Hz")
        if not 1 <= int(self.q_order) <= 12:
            raise ValueError(f"q_order {self.q_order!r} must be in 1..12")
        if not (np.isfinite(self.learning_gain) and 0 < self.learning_gain < 2):
            raise ValueError(f"learning_gain {self.learning_gain!r} must be in (0, 2)")
        if int(self.pad_samples) < 64:
            raise ValueError(f"pad_samples {self.pad_samples!r} must be >= 64")


class FrequencyILC:
    """The ILC update of one DOF for signals of ``n_samples`` samples."""

    def __init__(self, params: MMPAParameters, dof: int, n_samples: int,
                 settings: ILCSettings = ILCSettings()):
        settings.validate(params.sample_time)
        self.params, self.dof, self.n, self.settings = params, dof, n_samples, settings
        self.pad = int(settings.pad_samples)
        self.n_fft = next_fast_len(n_samples + 2 * self.pad, real=True)
        freqs = np.fft.rfftfreq(self.n_fft, params.sample_time)
        self.Q = q_magnitude(freqs, settings.q_cutoff_hz, settings.q_order, params.sample_time)
        self.P_inv = inverse_plant_response(freqs, params, dof)
        controller = design_controller(params)
        self.k_num, self.k_den = controller.num[dof], controller.den[dof]

    def _padded(self, x: np.ndarray) -> np.ndarray:
        """x in the middle of n_fft samples, held at its edge values on both sides."""
        out = np.empty(self.n_fft)
        out[: self.pad] = x[0]
        out[self.pad: self.pad + self.n] = x
        out[self.pad + self.n:] = x[-1]
        return out

    def _filter(self, x: np.ndarray, response: np.ndarray) -> np.ndarray:
        y = irfft(rfft(self._padded(x)) * response, n=self.n_fft)
        return y[self.pad: self.pad + self.n]

    def learning_step(self, error: np.ndarray) -> np.ndarray:
        """L e = z^d P_hat^-1 e + K e [N | N m] for a measured error e [m | rad]."""
        e = np.asarray(error, dtype=float)
        return self._filter(e, self.P_inv) + lfilter(self.k_num, self.k_den, e)

    def update(self, feedforward: np.ndarray, error: np.ndarray) -> np.ndarray:
        """f_{k+1} = Q (f_k + alpha L e_k)."""
        step = np.asarray(feedforward, dtype=float) + self.settings.learning_gain * \
            self.learning_step(error)
        return self._filter(step, self.Q)
