"""Feedback: rigid-body decoupling and one PID with a 2nd-order lowpass per DOF.

Per DOF, designed on the nominal rigid body P_i(s) = 1 / (M_i s^2 - k_i) by the usual
loop-shaping rules for a bandwidth f_c (sequential loop closing; the loops are
decoupled, so each DOF is closed on its own):

    C(s) = k_p (s + w_i)/s * (1 + s/w_d) * w_lp^2 / (s^2 + 2 zeta_lp w_lp s + w_lp^2),
    w_i = 2 pi f_c / integrator_ratio,  w_d = 2 pi f_c / derivative_ratio,
    w_lp = 2 pi f_c lowpass_ratio,

discretized with the Tustin rule, k_p such that the discrete loop
L(z) = P_i(z) C(z) z^-delay has |L| = 1 at f_c.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal

from mmpa_sim.parameters import N_DOF, MMPAParameters


@dataclass(frozen=True)
class DiscreteController:
    """Per-DOF discrete controllers as stacked state-space matrices (3 states each)."""

    A: np.ndarray      # (6, 3, 3)
    B: np.ndarray      # (6, 3)
    C: np.ndarray      # (6, 3)
    D: np.ndarray      # (6,)
    num: np.ndarray    # (6, 4) transfer function numerators in z (descending powers)
    den: np.ndarray    # (6, 4)

    def frequency_response(self, z: np.ndarray) -> np.ndarray:
        """C_i(z) for every DOF i at the points z: shape (6, len(z))."""
        return np.array([np.polyval(self.num[i], z) / np.polyval(self.den[i], z)
                         for i in range(N_DOF)])


def _pid_lowpass(fc: float, params: MMPAParameters) -> tuple[np.ndarray, np.ndarray]:
    """Continuous C(s)/k_p as (num, den) polynomials in s."""
    wc = 2 * np.pi * fc
    wi = wc / params.integrator_ratio
    wd = wc / params.derivative_ratio
    wlp = wc * params.lowpass_ratio
    num = np.polymul([1.0, wi], [1.0 / wd, 1.0]) * wlp**2
    den = np.polymul([1.0, 0.0], [1.0, 2 * params.lowpass_damping * wlp, wlp**2])
    return num, den


def nominal_plant_tf(params: MMPAParameters, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """ZOH-discretized nominal P_i(z) as (num, den) in z."""
    inertia = params.nominal_inertia()[dof]
    k = params.negative_stiffness[dof]
    num, den, _ = signal.cont2discrete(([1.0 / inertia], [1.0, 0.0, -k / inertia]),
                                       params.sample_time, method="zoh")
    return np.ravel(num), np.ravel(den)


@lru_cache(maxsize=16)
def design_controller(params: MMPAParameters) -> DiscreteController:
    """The six decoupled PID + lowpass controllers, tuned for their crossovers.

    Cached per parameter set (the ILC builds its filters from it for every trajectory):
    callers share the returned arrays and must not write to them."""
    ts = params.sample_time
    A, B, C, D, nums, dens = [], [], [], [], [], []
    for dof in range(N_DOF):
        fc = params.crossover[dof]
        num_c, den_c = _pid_lowpass(fc, params)
        num_d, den_d, _ = signal.cont2discrete((num_c, den_c), ts, method="bilinear")
        num_d, den_d = np.ravel(num_d), np.ravel(den_d)
        pn, pd = nominal_plant_tf(params, dof)
        zc = np.exp(1j * 2 * np.pi * fc * ts)
        loop = (np.polyval(pn, zc) / np.polyval(pd, zc) * np.polyval(num_d, zc)
                / np.polyval(den_d, zc) * zc ** (-params.delay_samples))
        num_d = num_d / abs(loop)
        a, b, c, d = signal.tf2ss(num_d, den_d)
        A.append(a)
        B.append(b[:, 0])
        C.append(c[0])
        D.append(d[0, 0])
        nums.append(num_d)
        dens.append(den_d)
    return DiscreteController(np.array(A), np.array(B), np.array(C), np.array(D),
                              np.array(nums), np.array(dens))
