"""The cable slab: the bundle of hoses and cables the mover drags over the stroke.

It pulls the mover toward the point where it hangs free (a stiffness toward its neutral
point n) and drags against the motion, by an amount that depends on the direction:

    F_a = -k_a (q_a - n_a) - d_a tanh(v_a / v_d),     a = x, y

with v_d (``cable_drag_velocity``) the speed over which the drag turns round (a smooth
Coulomb drag: the slab rolls one way or the other). Sizes (typical: a few hundred mN over
the stroke, k = 0.5-2 N/m, d of tens of mN) after the cable-slab disturbance of
long-stroke stages; evaluated at the mover's true position and velocity every sample.
"""
from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def cable_force(q: float, v: float, stiffness: float, neutral: float, drag: float,
                drag_velocity: float) -> float:
    """F_a [N] of one axis at position q [m] and velocity v [m/s]."""
    return -stiffness * (q - neutral) - drag * math.tanh(v / drag_velocity)


def cable_forces(params, x, y, vx=0.0, vy=0.0) -> tuple[np.ndarray, np.ndarray]:
    """(F_x, F_y) [N] of the slab of ``params`` at positions and velocities (arrays)."""
    k, n, d, vd = (params.cable_stiffness, params.cable_neutral, params.cable_drag,
                   params.cable_drag_velocity)
    fx = -k[0] * (np.asarray(x) - n[0]) - d[0] * np.tanh(np.asarray(vx) / vd)
    fy = -k[1] * (np.asarray(y) - n[1]) - d[1] * np.tanh(np.asarray(vy) / vd)
    return fx, fy
