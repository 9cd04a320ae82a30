"""Closed-loop stability of the true plant under the controller (commutation gain 1).

The MIMO loop (python-control): the true plant's ZOH equivalent, the delay z^-d on
every command and the six controllers, closed with unit negative feedback (e = r - y);
it is stable iff every closed-loop pole lies inside the unit circle.
"""
from __future__ import annotations

import control as ct
import numpy as np

from mmpa_model.controller import DiscreteController
from mmpa_model.parameters import N_DOF


class UnstableLoopError(ValueError):
    """The feedback loop does not stabilize this plant."""


def closed_loop(plant: ct.StateSpace, controller: DiscreteController,
                delay: int) -> ct.StateSpace:
    """From r to y: (I + P z^-d K)^-1 P z^-d K with K = diag(K_i)."""
    K = ct.append(*(ct.tf2ss(k) for k in controller.loops))
    if delay:
        z_d = ct.tf2ss(ct.tf([1.0], [1.0] + [0.0] * delay, plant.dt))
        K = ct.append(*([z_d] * N_DOF)) * K
    return ct.feedback(plant * K, np.eye(N_DOF))


def spectral_radius(plant: ct.StateSpace, controller: DiscreteController, delay: int) -> float:
    """max |pole| of the closed loop."""
    return float(np.max(np.abs(closed_loop(plant, controller, delay).poles())))


def check_closed_loop_stable(plant: ct.StateSpace, controller: DiscreteController,
                             delay: int) -> float:
    """The spectral radius of the closed loop; UnstableLoopError when >= 1."""
    rho = spectral_radius(plant, controller, delay)
    if not rho < 1.0:
        raise UnstableLoopError(
            f"the closed loop is unstable (spectral radius {rho:.6f} >= 1): this parameter "
            "set (crossover, controller ratios, plant) cannot be stabilized by the design")
    return rho
