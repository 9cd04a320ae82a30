"""The MMPA mover as linear models (python-control): the true plant and the nominal one.

Generalized coordinates q = (x, y, z, rx, ry, rz) [m, rad]; actuation w [N, N m]
(after the commutation gain, which the trial simulator applies). Per DOF i

    M_i q_i'' = (Gamma w)_i - c_i q_i' + k_i q_i           (k_i > 0: levitation, unstable)
    eta_j'' + 2 zeta_j omega_j eta_j' + omega_j^2 eta_j = b_j(x, y) sum_i in_ji (Gamma w)_i / M_i
    y_i = q_i + sum_j out_ji eta_j                          (non-collocated if out*in < 0)

Gamma = I + force-to-torque cross-coupling (Fx -> Ty, Fy -> -Tx through a lever arm).
The force acts where the active coils are, so the modes' input depends on where the
mover is: b_j(x, y) = 1 + g_jx x + g_jy y (``mode_input_gradient``; Rovers and others
on active deformation control of levitated planar-motor movers: the modal input changes
by tens of % over the stroke). The linear models here are those at (0, 0); the trial
simulator scales mode j's input rows at the mover's true position every sample
(``mode_input_rows``: ZOH keeps each mode's rows proportional to its input).
The nominal model is the rigid body alone with nominal inertias and no damping, modes
or coupling: what an engineer would have to design the controller and the ILC filters.
Discrete-time versions are python-control's zero-order-hold ``sample_system`` (exact
for the piecewise-constant force a digital controller applies).
"""
from __future__ import annotations

from functools import lru_cache

import control as ct
import numpy as np

from mmpa_model.parameters import N_DOF, MMPAParameters


def actuation_coupling(params: MMPAParameters) -> np.ndarray:
    """Gamma: generalized force from the commanded DOF forces (I + cross-coupling)."""
    gamma = np.eye(N_DOF)
    lever = params.force_to_torque_lever
    gamma[4, 0] = lever    # Fx at a height offset -> torque about y
    gamma[3, 1] = -lever   # Fy at a height offset -> torque about x
    return gamma


def true_plant(params: MMPAParameters) -> ct.StateSpace:
    """The true mover (continuous, 6 inputs w, 6 outputs y): rigid body with mass error,
    damping, levitation, modes, coupling."""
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
    return ct.ss(A, B, C, np.zeros((N_DOF, N_DOF)))


def mode_input_rows(params: MMPAParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mode of each state row, -1 for the rigid body's; g_x, g_y per mode [1/m]): the
    rows of B whose input scales by b_j(x, y) (both states of mode j, continuous or
    ZOH-discretized alike: the modes are decoupled in A)."""
    nm = params.n_modes
    rows = np.full(2 * N_DOF + 2 * nm, -1, dtype=np.int64)
    rows[2 * N_DOF:2 * N_DOF + nm] = np.arange(nm)
    rows[2 * N_DOF + nm:] = np.arange(nm)
    g = np.array(params.mode_input_gradient, dtype=float).reshape(nm, 2)
    return rows, np.ascontiguousarray(g[:, 0]), np.ascontiguousarray(g[:, 1])


def input_matrix_at(B: np.ndarray, params: MMPAParameters, x: float, y: float) -> np.ndarray:
    """B with each mode's rows scaled by b_j(x, y), the mover at (x, y) [m]."""
    rows, gx, gy = mode_input_rows(params)
    scale = np.ones(len(rows))
    modal = rows >= 0
    scale[modal] = 1.0 + gx[rows[modal]] * x + gy[rows[modal]] * y
    return B * scale[:, None]


@lru_cache(maxsize=16)
def true_plant_discrete(params: MMPAParameters) -> ct.StateSpace:
    """The true plant's zero-order-hold equivalent at the sample time (cached per
    parameter set: callers must not write to its matrices)."""
    return ct.sample_system(true_plant(params), params.sample_time, method="zoh")


def nominal_plant(params: MMPAParameters, dof: int) -> ct.TransferFunction:
    """The nominal rigid body of one DOF, 1 / (M_i s^2 - k_i): nominal inertia and the
    known levitation stiffness, no more."""
    inertia = params.nominal_inertia()[dof]
    return ct.tf([1.0], [inertia, 0.0, -params.negative_stiffness[dof]])
