"""Rigid-body (mass) feedforward: the paper's classical baseline C_FF = m r''.

The force is applied d samples late (computation delay) and held over a sample (ZOH),
i.e. on average (d + 1/2) Ts late; the feedforward therefore uses the acceleration
setpoint advanced by that much, as a practising engineer would. Without the advance the
delay alone leaves an error that no model error explains.
"""
from __future__ import annotations

import numpy as np

from mmpa_model.parameters import MMPAParameters
from tail_ilc_core.signals import advance


def advanced_acceleration(acceleration: np.ndarray, jerk: np.ndarray, snap: np.ndarray,
                          sample_time: float, delay_samples: int) -> np.ndarray:
    """a(t_k + (d + 1/2) Ts): d whole samples ahead, then half a sample by Taylor
    (exact inside a constant-snap segment). The end is held."""
    return advance({"acceleration": acceleration, "jerk": jerk, "snap": snap}, sample_time,
                   delay_samples)["acceleration"]


def mass_feedforward(params: MMPAParameters, dof: int, acceleration: np.ndarray,
                     jerk: np.ndarray, snap: np.ndarray) -> np.ndarray:
    """m_hat a (translations, N) or I_hat alpha (rotations, N m) for DOF ``dof``,
    with the nominal mass/inertia and the delay-advanced acceleration setpoint."""
    inertia = params.nominal_inertia()[dof]
    return inertia * advanced_acceleration(acceleration, jerk, snap, params.sample_time,
                                           params.delay_samples)
