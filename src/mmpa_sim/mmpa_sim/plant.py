"""The MMPA mover as a linear state-space model: the true plant and the nominal one.

Generalized coordinates q = (x, y, z, rx, ry, rz) [m, rad]; actuation w [N, N m]
(after the commutation gain, which the trial simulator applies). Per DOF i

    M_i q_i'' = (Gamma w)_i - c_i q_i' + k_i q_i           (k_i > 0: levitation, unstable)
    eta_j'' + 2 zeta_j omega_j eta_j' + omega_j^2 eta_j = sum_i in_ji (Gamma w)_i / M_i
    y_i = q_i + sum_j out_ji eta_j                          (non-collocated if out*in < 0)

Gamma = I + force-to-torque cross-coupling (Fx -> Ty, Fy -> -Tx through a lever arm).
The nominal model is the rigid body alone with nominal inertias and no damping, modes
or coupling: what an engineer would have to design the controller and the ILC filters.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from mmpa_sim.parameters import N_DOF, MMPAParameters


@dataclass(frozen=True)
class StateSpace:
    """Continuous x' = A x + B w, y = C x (no feedthrough)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def discretize(self, sample_time: float) -> StateSpace:
        """Zero-order-hold equivalent (exact for piecewise-constant w)."""
        n, m = self.B.shape
        big = np.zeros((n + m, n + m))
        big[:n, :n], big[:n, n:] = self.A, self.B
        phi = expm(big * sample_time)
        return StateSpace(phi[:n, :n], phi[:n, n:], self.C.copy())

    def frequency_response(self, z: np.ndarray) -> np.ndarray:
        """C (z I - A)^-1 B at each complex point of ``z`` (discrete: z = e^{j w Ts})."""
        n = self.A.shape[0]
        out = np.empty((len(z), self.C.shape[0], self.B.shape[1]), dtype=complex)
        for k, zk in enumerate(z):
            out[k] = self.C @ np.linalg.solve(zk * np.eye(n) - self.A, self.B)
        return out


def actuation_coupling(params: MMPAParameters) -> np.ndarray:
    """Gamma: generalized force from the commanded DOF forces (I + cross-coupling)."""
    gamma = np.eye(N_DOF)
    lever = params.force_to_torque_lever
    gamma[4, 0] = lever    # Fx at a height offset -> torque about y
    gamma[3, 1] = -lever   # Fy at a height offset -> torque about x
    return gamma


def true_plant(params: MMPAParameters) -> StateSpace:
    """The true mover: rigid body with mass error, damping, levitation, modes, coupling."""
    nm = params.n_modes
    inertia = params.true_inertia()
    gamma = actuation_coupling(params)
    k_neg = np.array(params.negative_stiffness)
    c = np.array(params.damping)
    omega = 2 * np.pi * np.array(params.mode_frequencies)
    zeta = np.array(params.mode_damping)
    phi_in = np.array(params.mode_input).reshape(nm, N_DOF)
    phi_out = np.array(params.mode_output).reshape(nm, N_DOF)
    n = 2 * N_DOF + 2 * nm
    A = np.zeros((n, n))
    B = np.zeros((n, N_DOF))
    iq, iv = slice(0, N_DOF), slice(N_DOF, 2 * N_DOF)
    ie, ied = slice(2 * N_DOF, 2 * N_DOF + nm), slice(2 * N_DOF + nm, n)
    A[iq, iv] = np.eye(N_DOF)
    A[iv, iq] = np.diag(k_neg / inertia)
    A[iv, iv] = np.diag(-c / inertia)
    B[iv, :] = gamma / inertia[:, None]
    A[ie, ied] = np.eye(nm)
    A[ied, ie] = np.diag(-omega**2)
    A[ied, ied] = np.diag(-2 * zeta * omega)
    B[ied, :] = phi_in @ (gamma / inertia[:, None])
    C = np.zeros((N_DOF, n))
    C[:, iq] = np.eye(N_DOF)
    C[:, ie] = phi_out.T
    return StateSpace(A, B, C)


def nominal_plant(params: MMPAParameters) -> StateSpace:
    """The nominal rigid body: nominal inertias, the known levitation stiffness, no more."""
    inertia = params.nominal_inertia()
    k_neg = np.array(params.negative_stiffness)
    A = np.zeros((2 * N_DOF, 2 * N_DOF))
    A[:N_DOF, N_DOF:] = np.eye(N_DOF)
    A[N_DOF:, :N_DOF] = np.diag(k_neg / inertia)
    B = np.vstack([np.zeros((N_DOF, N_DOF)), np.diag(1 / inertia)])
    C = np.hstack([np.eye(N_DOF), np.zeros((N_DOF, N_DOF))])
    return StateSpace(A, B, C)
