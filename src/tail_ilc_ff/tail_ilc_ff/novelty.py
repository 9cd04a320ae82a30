"""How far a reference is from the training class: the DPCA reconstruction residual of
its position r and of its velocity v, each relative to the signal's norm, in bases fitted
on the training references. Each residual is divided by a threshold fitted on the
training set (``margin`` x its 95th percentile); the novelty is the larger ratio, and a
reference is in distribution when the novelty is <= 1. The velocity view catches moves
whose timing or shape differs (the position is dominated by the held end value)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tail_ilc_ff.dpca import DPCA


def relative_residual(dpca: DPCA, n_l: int, R: np.ndarray) -> np.ndarray:
    R = np.atleast_2d(R)
    rec = dpca.decode(dpca.encode(R, n_l))
    return np.linalg.norm(R - rec, axis=1) / np.maximum(np.linalg.norm(R, axis=1), 1e-300)


@dataclass
class NoveltyModel:
    velocity_basis: DPCA        # DPCA of the training velocities (n_l_v components kept)
    position_threshold: float
    velocity_threshold: float
    margin: float = 3.0

    @classmethod
    def fit(cls, dpca_r: DPCA, n_l_r: int, positions: np.ndarray, velocities: np.ndarray,
            tolerance: float, margin: float = 3.0) -> NoveltyModel:
        dpca_v = DPCA(velocities.T)
        n_l_v = dpca_v.choose_n_l(velocities, tolerance)
        dpca_v = DPCA.from_basis(dpca_v.basis[:, :n_l_v], dpca_v.singular_values[:n_l_v])
        res_r = relative_residual(dpca_r, n_l_r, positions)
        res_v = relative_residual(dpca_v, n_l_v, velocities)
        return cls(dpca_v, margin * float(np.percentile(res_r, 95)) + 1e-12,
                   margin * float(np.percentile(res_v, 95)) + 1e-12, margin)

    def score(self, dpca_r: DPCA, n_l_r: int, positions: np.ndarray,
              velocities: np.ndarray) -> np.ndarray:
        res_r = relative_residual(dpca_r, n_l_r, positions) / self.position_threshold
        res_v = relative_residual(self.velocity_basis, self.velocity_basis.n_components,
                                  velocities) / self.velocity_threshold
        return np.maximum(res_r, res_v)
