"""Feedback: rigid-body decoupling and one PID with a 2nd-order lowpass per DOF
(python-control transfer functions), optionally with notches for the flexible modes.

Per DOF, designed on the nominal rigid body P_i(s) = 1 / (M_i s^2 - k_i) by the usual
loop-shaping rules for a bandwidth f_c (sequential loop closing; the loops are
decoupled, so each DOF is closed on its own):

    C(s) = k_p (s + w_i)/s * (1 + s/w_d) * w_lp^2 / (s^2 + 2 zeta_lp w_lp s + w_lp^2),
    w_i = 2 pi f_c / integrator_ratio,  w_d = 2 pi f_c / derivative_ratio,
    w_lp = 2 pi f_c lowpass_ratio,

discretized with the Tustin rule (``control.sample_system``), k_p such that the
discrete loop L(z) = P_i(z) C(z) z^-delay (P_i: the zero-order-hold equivalent) has
|L| = 1 at f_c. With ``notch`` on, each of ``notch_frequencies`` f_n adds

    N(s) = (s^2 + 2 depth width w_n s + w_n^2) / (s^2 + 2 width w_n s + w_n^2),

|N(j w_n)| = depth, discretized by Tustin prewarped at f_n (the notch stays at f_n),
before k_p is set.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control as ct
import numpy as np

from mmpa_model.parameters import N_DOF, MMPAParameters
from mmpa_model.plant import nominal_plant


@dataclass(frozen=True)
class DiscreteController:
    """Per-DOF discrete controllers: python-control transfer functions, and the same as
    stacked state-space matrices (for the trial kernel) and polynomials (for filtering)."""

    loops: tuple                 # K_i(z), ct.TransferFunction with dt = Ts, per DOF
    A: np.ndarray                # (6, n_c, n_c)
    B: np.ndarray                # (6, n_c)
    C: np.ndarray                # (6, n_c)
    D: np.ndarray                # (6,)
    num: np.ndarray              # (6, n_c + 1) numerators in z (descending powers)
    den: np.ndarray              # (6, n_c + 1) denominators, den[:, 0] = 1

    def frequency_response(self, z: np.ndarray) -> np.ndarray:
        """C_i(z) for every DOF i at the points z: shape (6, len(z))."""
        z = np.asarray(z)
        return np.array([np.polyval(self.num[i], z) / np.polyval(self.den[i], z)
                         for i in range(N_DOF)])


def pid_lowpass(fc: float, params: MMPAParameters) -> ct.TransferFunction:
    """Continuous C(s) / k_p."""
    s = ct.tf("s")
    wc = 2 * np.pi * fc
    wi, wd, wlp = wc / params.integrator_ratio, wc / params.derivative_ratio, \
        wc * params.lowpass_ratio
    return (s + wi) / s * (1 + s / wd) * wlp**2 / (s**2 + 2 * params.lowpass_damping * wlp * s
                                                   + wlp**2)


def notch(f_hz: float, depth: float, width: float, sample_time: float) -> ct.TransferFunction:
    """The discrete notch N(z) at f_hz: |N| = depth there, poles of relative damping
    ``width``; Tustin prewarped at f_hz."""
    s, wn = ct.tf("s"), 2 * np.pi * f_hz
    cont = (s**2 + 2 * depth * width * wn * s + wn**2) / (s**2 + 2 * width * wn * s + wn**2)
    return ct.sample_system(cont, sample_time, method="tustin", prewarp_frequency=wn)


def nominal_plant_discrete(params: MMPAParameters, dof: int) -> ct.TransferFunction:
    """The nominal P_i(z): the zero-order-hold equivalent of 1 / (M_i s^2 - k_i)."""
    return ct.sample_system(nominal_plant(params, dof), params.sample_time, method="zoh")


def delay(params: MMPAParameters) -> ct.TransferFunction:
    """z^-d: the computation delay."""
    d = int(params.delay_samples)
    return ct.tf([1.0], [1.0] + [0.0] * d, params.sample_time)


def evaluate(sys, freqs_hz, sample_time: float) -> np.ndarray:
    """A discrete system's response at e^{j 2 pi f Ts}."""
    return np.asarray(sys(np.exp(2j * np.pi * np.asarray(freqs_hz, float) * sample_time)))


def controller_tf(params: MMPAParameters, dof: int, with_notch: bool | None = None
                  ) -> ct.TransferFunction:
    """K_i(z), tuned for |P_i z^-d K_i| = 1 at the crossover; ``with_notch`` None = as
    the parameters say."""
    ts, fc = params.sample_time, params.crossover[dof]
    K = ct.sample_system(pid_lowpass(fc, params), ts, method="tustin")
    if params.notch if with_notch is None else with_notch:
        for f in params.notch_frequencies:
            K = K * notch(f, params.notch_depth, params.notch_width, ts)
    loop = nominal_plant_discrete(params, dof) * delay(params) * K
    return K / abs(complex(evaluate(loop, fc, ts)))


@lru_cache(maxsize=16)
def design_controller(params: MMPAParameters) -> DiscreteController:
    """The six decoupled controllers, tuned for their crossovers.

    Cached per parameter set (the ILC builds its filters from it for every trajectory):
    callers share the returned arrays and must not write to them."""
    loops = tuple(controller_tf(params, dof) for dof in range(N_DOF))
    A, B, C, D, nums, dens = [], [], [], [], [], []
    for K in loops:
        num, den = np.ravel(K.num[0][0]), np.ravel(K.den[0][0])
        num, den = np.concatenate([np.zeros(len(den) - len(num)), num]) / den[0], den / den[0]
        realization = ct.tf2ss(K)
        A.append(realization.A)
        B.append(realization.B[:, 0])
        C.append(realization.C[0])
        D.append(realization.D[0, 0])
        nums.append(num)
        dens.append(den)
    return DiscreteController(loops, np.array(A), np.array(B), np.array(C), np.array(D),
                              np.array(nums), np.array(dens))
