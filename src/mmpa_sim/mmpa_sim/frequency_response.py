"""Frequency responses of the loop, for the ILC filters and for convergence checks.

With u = K e + f applied after d samples of delay, e = S r - J f where

    S = (I + P z^-d K)^-1,   J = S P z^-d        (P: ZOH-discretized plant)

``nominal_frf`` gives them per DOF from the nominal rigid body (what the ILC designer
knows); ``true_frf`` gives the MIMO ones of the true plant (modes, coupling, mass
error) for robust-convergence certificates. Also the margins of each loop.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmpa_sim.controller import design_controller, nominal_plant_tf
from mmpa_sim.parameters import N_DOF, MMPAParameters
from mmpa_sim.plant import true_plant


def unit_circle(freqs_hz: np.ndarray, sample_time: float) -> np.ndarray:
    return np.exp(1j * 2 * np.pi * np.asarray(freqs_hz, dtype=float) * sample_time)


@dataclass(frozen=True)
class LoopFRF:
    """Per-DOF frequency responses, arrays of shape (6, n_freq)."""

    freqs_hz: np.ndarray
    P: np.ndarray      # plant (ZOH)
    K: np.ndarray      # controller
    delay: np.ndarray  # z^-d
    S: np.ndarray      # sensitivity
    J: np.ndarray      # process sensitivity, from f to -e

    @property
    def loop(self) -> np.ndarray:
        return self.P * self.delay * self.K


def nominal_frf(params: MMPAParameters, freqs_hz: np.ndarray) -> LoopFRF:
    """S, J of the nominal rigid body under the designed controller, per DOF."""
    z = unit_circle(freqs_hz, params.sample_time)
    K = design_controller(params).frequency_response(z)
    P = np.array([np.polyval(n, z) / np.polyval(d, z)
                  for n, d in (nominal_plant_tf(params, i) for i in range(N_DOF))])
    delay = np.broadcast_to(z ** (-params.delay_samples), P.shape)
    S = 1.0 / (1.0 + P * delay * K)
    return LoopFRF(np.asarray(freqs_hz, float), P, K, delay, S, S * P * delay)


def true_frf(params: MMPAParameters, freqs_hz: np.ndarray) -> dict[str, np.ndarray]:
    """MIMO P, S, J of the true plant, shape (n_freq, 6, 6); J = (I + P z^-d K)^-1 P z^-d."""
    z = unit_circle(freqs_hz, params.sample_time)
    P = true_plant(params).discretize(params.sample_time).frequency_response(z)
    K = design_controller(params).frequency_response(z)   # (6, nf)
    delay = z ** (-params.delay_samples)
    eye = np.eye(N_DOF)
    S = np.empty_like(P)
    J = np.empty_like(P)
    for k in range(len(z)):
        Pd = P[k] * delay[k]
        S[k] = np.linalg.inv(eye + Pd @ np.diag(K[:, k]))
        J[k] = S[k] @ Pd
    return {"freqs_hz": np.asarray(freqs_hz, float), "P": P, "S": S, "J": J}


@dataclass(frozen=True)
class Margins:
    crossover_hz: float        # first frequency where |L| falls through 1
    phase_margin_deg: float
    modulus_margin: float      # 1 / max |S|  (distance of L to -1)
    peak_sensitivity_db: float


def loop_margins(loop: np.ndarray, freqs_hz: np.ndarray) -> Margins:
    """Margins of one SISO loop from its frequency response on a dense grid."""
    mag = np.abs(loop)
    idx = np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]
    if len(idx) == 0:
        return Margins(float("nan"), float("nan"), float(np.min(np.abs(1 + loop))),
                       float(20 * np.log10(np.max(1 / np.abs(1 + loop)))))
    k = idx[0]
    frac = (0.0 - np.log(mag[k])) / (np.log(mag[k + 1]) - np.log(mag[k]))
    fc = float(np.exp(np.log(freqs_hz[k]) + frac * (np.log(freqs_hz[k + 1]) - np.log(freqs_hz[k]))))
    phase = np.angle(loop[k] + frac * (loop[k + 1] - loop[k]), deg=True)
    pm = float((phase % 360.0) - 180.0)
    ms = float(np.max(1 / np.abs(1 + loop)))
    return Margins(fc, pm, 1.0 / ms, float(20 * np.log10(ms)))


def margin_grid(params: MMPAParameters, n: int = 4000) -> np.ndarray:
    """Log-spaced frequencies from 0.1 Hz to just below Nyquist."""
    return np.logspace(-1, np.log10(0.499 / params.sample_time), n)


def nominal_margins(params: MMPAParameters) -> list[Margins]:
    freqs = margin_grid(params)
    frf = nominal_frf(params, freqs)
    return [loop_margins(frf.loop[i], freqs) for i in range(N_DOF)]


def true_margins(params: MMPAParameters) -> list[Margins]:
    """Per-DOF margins of the true plant's diagonal loops P_ii z^-d K_i."""
    freqs = margin_grid(params)
    frf = true_frf(params, freqs)
    K = design_controller(params).frequency_response(unit_circle(freqs, params.sample_time))
    delay = unit_circle(freqs, params.sample_time) ** (-params.delay_samples)
    return [loop_margins(frf["P"][:, i, i] * delay * K[i], freqs) for i in range(N_DOF)]
