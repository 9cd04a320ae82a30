"""Frequency-domain ILC for one DOF: f_{k+1} = Q (f_k + alpha L e_k)   (paper eq. 2).

With e = S r - J f and J = S P z^-d (P: ZOH plant, d samples of delay), the ideal
learning filter is L = J^-1 = z^d P^-1 + K. The ZOH double integrator has a zero at
z = -1, so P^-1 is not inverted exactly: it is approximated from the nominal model as

    P_hat^-1 ~ z^(1/2) (m_hat (z - 2 + z^-1) / Ts^2 - k_hat),

a central second difference advanced half a sample (the ZOH's average delay), i.e. the
nominal P^-1 part is advanced by d + 1/2 samples in total. K e is computed exactly (the
controller is known) by recursive filtering from rest. Q is the zero-phase square of a
digital Butterworth lowpass, |B(e^{jw})|^2 = 1 / (1 + (tan(w Ts/2) / tan(w_c Ts/2))^2N),
i.e. forward-backward filtering, applied on an FFT grid. Signals are padded to a length
>= n + 2 pad before every FFT, so nothing wraps around: f_k with its edge values, the
error e and the learning step alpha L e with zeros (the stage rests before and after a
trial: its error there is zero-mean noise). Padding them with their edge values would
hold one noise sample over the whole pad, and Q (a lowpass: it keeps a constant) would
add it to both ends of f at every trial, a random walk of noise transients at the edges.
And L e (noise of ~0.2 N per sample above Q's cutoff) is tapered over its first and last
``edge_taper_samples`` to its own mean there and held at that level over the pad: cut
off abruptly, its high-frequency noise would leak through Q into a transient at both
ends, and tapered to zero it would keep the stage from learning a force it holds at an
end (the cable slab pulls at the end of a move with a force it did not pull at the
start).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.signal import lfilter

from mmpa_model.controller import design_controller
from mmpa_model.parameters import MMPAParameters
from tail_ilc_core.config import config_file, load_defaults
from tail_ilc_core.signals import ZeroPhaseFilter, q_filter, q_magnitude

__all__ = ["FrequencyILC", "ILCSettings", "inverse_plant_response",
           "learning_filter_response", "q_magnitude"]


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
    """The ILC's filter settings; their values live in config/expert.yaml (``defaults``)."""

    q_cutoff_hz: float             # robustness filter cutoff [Hz]
    q_order: int                   # Butterworth order (Q has order 2N, zero phase)
    learning_gain: float           # alpha in (0, 2)
    pad_samples: int               # edge padding against wrap-around [samples]
    edge_taper_samples: int        # L e tapered to 0 over this at both ends [samples]

    @classmethod
    def defaults(cls, **overrides) -> ILCSettings:
        """The settings of config/expert.yaml, with ``overrides``."""
        values = load_defaults(config_file("ilc_expert", "expert.yaml", __file__))
        values.update(overrides)
        kinds = {"float": float, "int": int}
        return cls(**{f.name: kinds[f.type](values[f.name]) for f in fields(cls)})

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
        if not 0 <= int(self.edge_taper_samples) <= 10**5:
            raise ValueError(f"edge_taper_samples {self.edge_taper_samples!r} must be in "
                             "0..100000")


def edge_taper(n: int, m: int) -> np.ndarray:
    """w: 1 inside, a raised cosine from 0 to 1 over the first and last m samples."""
    w = np.ones(n)
    m = min(int(m), n // 2)
    if m > 0:
        ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(m) + 0.5) / m)
        w[:m], w[n - m:] = ramp, ramp[::-1]
    return w


class FrequencyILC:
    """The ILC update of one DOF for signals of ``n_samples`` samples."""

    def __init__(self, params: MMPAParameters, dof: int, n_samples: int,
                 settings: ILCSettings | None = None):
        settings = settings or ILCSettings.defaults()
        settings.validate(params.sample_time)
        self.params, self.dof, self.n, self.settings = params, dof, n_samples, settings
        pad = int(settings.pad_samples)
        self.Q = q_filter(settings.q_cutoff_hz, settings.q_order, params.sample_time, pad)
        self.P_inv = ZeroPhaseFilter(lambda f: inverse_plant_response(f, params, dof),
                                     params.sample_time, pad)
        controller = design_controller(params)
        self.k_num, self.k_den = controller.num[dof], controller.den[dof]
        self.taper = edge_taper(n_samples, int(settings.edge_taper_samples))

    def learning_step(self, error: np.ndarray) -> np.ndarray:
        """L e = z^d P_hat^-1 e + K e [N | N m] for a measured error e [m | rad] (e taken
        as zero outside the trial)."""
        e = np.asarray(error, dtype=float)
        return self.P_inv(e, edges=False) + lfilter(self.k_num, self.k_den, e)

    def update(self, feedforward: np.ndarray, error: np.ndarray) -> np.ndarray:
        """f_{k+1} = Q (f_k + alpha (w L e_k + (1 - w) l_k)); f_k and the step padded
        with their edge values; l_k: L e_k's mean over the first and the last
        ``edge_taper_samples`` there (w, the taper, is 1 in between)."""
        f = np.asarray(feedforward, dtype=float)
        step = self.learning_step(error)
        m = min(int(self.settings.edge_taper_samples), self.n // 2)
        if m:
            level = np.zeros(self.n)
            level[:m], level[self.n - m:] = step[:m].mean(), step[self.n - m:].mean()
            step = self.taper * step + (1.0 - self.taper) * level
        padded = self.Q.padded(f) + self.settings.learning_gain * self.Q.padded(step)
        return self.Q.apply_padded(padded, self.n)
