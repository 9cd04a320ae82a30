"""The wrench the true stage exerts for a commanded one, at the mover's true state.

With u the command (after the computation delay) and w_c = u + w_lev the commanded wrench
with the levitation force m g in z,

    w = u + (E(q) + G(q) I + Lambda(q)) w_c + F_cable(q, v)

* E(q): the position-dependent terms of two lattices (wrench_error.py): the magnet
  array's (``magnet_pitch``, ``wrench_error_terms``, in the array's frame, offset by
  ``array_offset`` and rotated by ``array_rotation``) and the coil grid's commutation
  error (``coil_pitch``, ``coil_error_terms``, in the stator's frame); the rotated array
  also turns the commanded force: F_true = R(theta) F_cmd (constant entries of E);
* G(q) I and Lambda(q): the coils' own gains and placements (coil_array.py), G on every
  DOF and Lambda the torques of the force imbalance;
* F_cable: the cable slab (cable_slab.py).

The trial kernel evaluates the same at every sample; ``matrix`` and ``cable`` give it
for positions (the rest state, the maps of the report, the tests).
"""
from __future__ import annotations

import math

import numpy as np

from mmpa_model.cable_slab import cable_forces
from mmpa_model.coil_array import CoilArray
from mmpa_model.wrench_error import KernelTerms, TermLattice, WrenchErrorTerm, wrench_error_matrix


def rotation_terms(theta: float) -> tuple[WrenchErrorTerm, ...]:
    """R(theta) - I on (F_x, F_y) as constant terms (wavevector (0, 0))."""
    if theta == 0:
        return ()
    c, s = math.cos(theta) - 1.0, math.sin(theta)
    return (WrenchErrorTerm(0, 0, 0, 0, c, 0.0), WrenchErrorTerm(0, 1, 0, 0, -s, 0.0),
            WrenchErrorTerm(1, 0, 0, 0, s, 0.0), WrenchErrorTerm(1, 1, 0, 0, c, 0.0))


class TrueWrench:
    """The position- and velocity-dependent part of the true plant's actuation."""

    def __init__(self, params):
        p = params
        self.lattices = (
            TermLattice(p.magnet_terms() + rotation_terms(p.array_rotation), p.magnet_pitch,
                        p.array_rotation, tuple(p.array_offset)),
            TermLattice(p.coil_terms(), p.coil_pitch))
        self.coils = CoilArray.of(p.coil_pitch, p.plate_size[:2], p.stroke,
                                  p.coil_gain_tolerance, p.coil_position_tolerance,
                                  p.coil_seed)
        self.params = params

    def kernel_terms(self) -> KernelTerms:
        return KernelTerms.of(self.lattices)

    def matrix(self, x, y) -> np.ndarray:
        """E + G I + Lambda at positions x, y [m]: (6, 6) + x.shape."""
        M = wrench_error_matrix(self.lattices, x, y)
        if self.coils.perfect:
            return M
        g, lever_x, lever_y = self.coils.field(x, y)
        for i in range(6):
            M[i, i] += g
        M[3, 2] += lever_y
        M[4, 2] -= lever_x
        M[5, 1] += lever_x
        M[5, 0] -= lever_y
        return M

    def cable(self, x, y, vx=0.0, vy=0.0) -> np.ndarray:
        """F_cable (6,) + x.shape [N]: the slab's x and y forces, nothing else."""
        fx, fy = cable_forces(self.params, x, y, vx, vy)
        fx, fy = np.broadcast_arrays(fx, fy)
        out = np.zeros((6,) + fx.shape)
        out[0], out[1] = fx, fy
        return out
