"""Closed-loop stability of the true plant under the controller (commutation gain 1).

The loop is stacked into one discrete state-space matrix: plant states, controller
states, and d delayed commands; it is stable iff its spectral radius is below 1.
"""
from __future__ import annotations

import numpy as np

from mmpa_sim.controller import DiscreteController
from mmpa_sim.parameters import N_DOF
from mmpa_sim.plant import StateSpace


class UnstableLoopError(ValueError):
    """The feedback loop does not stabilize this plant."""


def closed_loop_matrix(plant: StateSpace, controller: DiscreteController,
                       delay: int) -> np.ndarray:
    """A_cl of x_{k+1} = A_cl x_k for r = f = n = 0; states (x, xc, u_{k-1}..u_{k-d})."""
    n_x = plant.A.shape[0]
    n_c = controller.A.shape[1]
    nxc = N_DOF * n_c
    n = n_x + nxc + delay * N_DOF
    Acl = np.zeros((n, n))
    # Controller with e = -C x: u_k = Cc xc + Dc e, xc+ = Ac xc + Bc e.
    Ac = np.zeros((nxc, nxc))
    Bc = np.zeros((nxc, N_DOF))
    Cc = np.zeros((N_DOF, nxc))
    for i in range(N_DOF):
        blk = slice(i * n_c, (i + 1) * n_c)
        Ac[blk, blk] = controller.A[i]
        Bc[blk, i] = controller.B[i]
        Cc[i, blk] = controller.C[i]
    Dc = np.diag(controller.D)
    ix, ic = slice(0, n_x), slice(n_x, n_x + nxc)
    u_x, u_c = -Dc @ plant.C, Cc   # u_k as a function of x_k, xc_k
    Acl[ic, ix] = -Bc @ plant.C
    Acl[ic, ic] = Ac
    Acl[ix, ix] = plant.A
    if delay == 0:
        Acl[ix, ix] += plant.B @ u_x
        Acl[ix, ic] = plant.B @ u_c
        return Acl
    # Delay line d_1 = u_{k-1}, ..., d_d = u_{k-d}; the plant gets u_{k-d}.
    first = n_x + nxc
    Acl[ix, first + (delay - 1) * N_DOF: first + delay * N_DOF] = plant.B
    Acl[first:first + N_DOF, ix] = u_x
    Acl[first:first + N_DOF, ic] = u_c
    for j in range(1, delay):
        rows = slice(first + j * N_DOF, first + (j + 1) * N_DOF)
        Acl[rows, first + (j - 1) * N_DOF: first + j * N_DOF] = np.eye(N_DOF)
    return Acl


def spectral_radius(plant: StateSpace, controller: DiscreteController, delay: int) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(plant, controller, delay)))))


def check_closed_loop_stable(plant: StateSpace, controller: DiscreteController,
                             delay: int) -> float:
    """The spectral radius of the closed loop; UnstableLoopError when >= 1."""
    rho = spectral_radius(plant, controller, delay)
    if not rho < 1.0:
        raise UnstableLoopError(
            f"the closed loop is unstable (spectral radius {rho:.6f} >= 1): this parameter "
            "set (crossover, controller ratios, plant) cannot be stabilized by the design")
    return rho
