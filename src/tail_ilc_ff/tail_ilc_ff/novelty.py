"""How far a reference is from the training class; <= 1 means like it, for any length.

Two views, the novelty is the larger:

* range: the reference's size in each derivative, |displacement|, max |position|,
  peak |velocity|, |acceleration|, |jerk|, |snap|, against the training class's span of
  the same quantity: ratio max(q / (margin_range q_max), q_min / (margin_range q)).
  A move that is larger, faster, harsher or much smaller than anything trained.
* shape: the DPCA reconstruction residual of its position r and of its velocity v, each
  relative to the signal's norm, in bases fitted on the training references, divided by
  ``margin`` x the residual's ``percentile`` over the training set. It catches moves
  whose timing or shape differs (a class move started late). A reference shorter than
  the trained length is held at rest up to it (as TAIL-ILC serves it); for a longer one
  only the range view applies.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tail_ilc_ff.dpca import DPCA

RANGE_FEATURES = ("displacement", "position", "velocity", "acceleration", "jerk", "snap")


def relative_residual(dpca: DPCA, n_l: int, R: np.ndarray) -> np.ndarray:
    R = np.atleast_2d(R)
    rec = dpca.decode(dpca.encode(R, n_l))
    return np.linalg.norm(R - rec, axis=1) / np.maximum(np.linalg.norm(R, axis=1), 1e-300)


def range_features(signals: dict[str, np.ndarray]) -> np.ndarray:
    """(n_t, 6): |p_end - p_start|, max |p|, peak |v|, |a|, |j|, |s| per reference."""
    p = np.atleast_2d(signals["position"])
    cols = [np.abs(p[:, -1] - p[:, 0]), np.max(np.abs(p), axis=1)]
    cols += [np.max(np.abs(np.atleast_2d(signals[k])), axis=1)
             for k in ("velocity", "acceleration", "jerk", "snap")]
    return np.stack(cols, axis=1)


def held(X: np.ndarray, n: int, rest: str) -> np.ndarray:
    """Signals (n_t, m <= n) continued to n samples at rest: the last value
    (``rest='hold'``, positions) or zero (velocities)."""
    X = np.atleast_2d(X)
    if X.shape[1] == n:
        return X
    fill = np.repeat(X[:, -1:], n - X.shape[1], axis=1) if rest == "hold" else \
        np.zeros((X.shape[0], n - X.shape[1]))
    return np.concatenate([X, fill], axis=1)


@dataclass
class NoveltyModel:
    velocity_basis: DPCA        # DPCA of the training velocities (n_l_v components kept)
    position_threshold: float
    velocity_threshold: float
    margin: float = 3.0
    range_low: list = field(default_factory=list)    # per RANGE_FEATURES: training min
    range_high: list = field(default_factory=list)   # and max
    range_margin: float = 1.25

    @classmethod
    def fit(cls, dpca_r: DPCA, n_l_r: int, signals: dict[str, np.ndarray], tolerance: float,
            margin: float = 3.0, percentile: float = 95.0,
            range_margin: float = 1.25, floor: float = 1e-3) -> NoveltyModel:
        """``floor``: the least residual threshold (relative): a small training set is
        reconstructed exactly, and a threshold of 0 would call everything new infinitely
        novel."""
        positions, velocities = signals["position"], signals["velocity"]
        dpca_v = DPCA(velocities.T)
        n_l_v = dpca_v.choose_n_l(velocities, tolerance)
        dpca_v = DPCA.from_basis(dpca_v.basis[:, :n_l_v], dpca_v.singular_values[:n_l_v])
        res_r = relative_residual(dpca_r, n_l_r, positions)
        res_v = relative_residual(dpca_v, n_l_v, velocities)
        q = range_features(signals)
        return cls(dpca_v, max(margin * float(np.percentile(res_r, percentile)), floor),
                   max(margin * float(np.percentile(res_v, percentile)), floor), margin,
                   q.min(axis=0).tolist(), q.max(axis=0).tolist(), range_margin)

    def range_score(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        q = range_features(signals)
        lo, hi = np.asarray(self.range_low), np.asarray(self.range_high)
        tiny = 1e-300
        above = q / np.maximum(self.range_margin * hi, tiny)
        below = np.where(lo > 0, lo / np.maximum(self.range_margin * q, tiny), 0.0)
        return np.max(np.maximum(above, below), axis=1)

    def shape_score(self, dpca_r: DPCA, n_l_r: int, signals: dict[str, np.ndarray]
                    ) -> np.ndarray:
        n_d = dpca_r.basis.shape[0]
        positions = np.atleast_2d(signals["position"])
        if positions.shape[1] > n_d:
            return np.zeros(len(positions))
        res_r = relative_residual(dpca_r, n_l_r, held(positions, n_d, "hold"))
        res_v = relative_residual(self.velocity_basis, self.velocity_basis.n_components,
                                  held(signals["velocity"], n_d, "zero"))
        return np.maximum(res_r / self.position_threshold, res_v / self.velocity_threshold)

    def score(self, dpca_r: DPCA, n_l_r: int, signals: dict[str, np.ndarray]) -> np.ndarray:
        """Novelty of references (n_t, n) per signal (position..snap)."""
        return np.maximum(self.range_score(signals), self.shape_score(dpca_r, n_l_r, signals))
