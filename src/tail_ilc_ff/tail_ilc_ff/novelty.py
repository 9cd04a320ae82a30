"""How far a task is from the training class; <= 1 means like it, the same rule for
every length.

Two views, the novelty is the larger:

* motion: every moving sample of the task is a point (v_x, v_y, a_x, a_y, x, y) of its
  planar axes, each coordinate scaled by its spread over the training samples. Its
  distance to the nearest training sample (a k-d tree over a subsample of the training
  class's moving samples) says whether the class ever moved like this: in this
  direction, with this combination of axes, this fast, here in the stroke. A task's
  score is the ``quantile`` of its samples' distances, divided by ``margin`` x the 95th
  percentile of the same score over held-out training tasks.
* range: the task's size in each derivative (max |position|, peak |velocity| ..
  |snap| of every axis) against the largest of the training class, 1 = ``range_margin``
  x the largest: a move larger, faster or harsher than anything trained. The server
  refuses a reference beyond ``max_novelty`` of it as absurd.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from tail_ilc_common.trajectory import PLANAR_AXES

RANGE_FEATURES = ("position", "velocity", "acceleration", "jerk", "snap")
MOTION = ("velocity", "acceleration", "position")


def motion_points(refs: dict, stride: int) -> list[np.ndarray]:
    """Per task, its moving samples (every ``stride``-th) as rows (v, a per axis, then
    the positions) (m, 6)."""
    cols = [np.atleast_2d(refs[a][k]) for k in MOTION for a in PLANAR_AXES]
    X = np.stack(cols, axis=-1)[:, ::stride]                      # (n_t, n', 6)
    moving = np.any(np.abs(X[..., :2 * len(PLANAR_AXES)]) > 1e-9, axis=-1)
    return [X[i][moving[i]] for i in range(len(X))]


def range_features(refs: dict) -> np.ndarray:
    """(n_t, 5): max over the planar axes of max |position|, peak |v|, |a|, |j|, |s|."""
    return np.stack([np.max([np.max(np.abs(np.atleast_2d(refs[a][k])), axis=1)
                             for a in PLANAR_AXES], axis=0) for k in RANGE_FEATURES], axis=1)


@dataclass
class NoveltyModel:
    points: np.ndarray          # (m, 6) training samples, scaled
    scale: np.ndarray           # (6,) the spread each coordinate is divided by
    threshold: float            # motion score 1 = this distance
    range_high: np.ndarray      # (5,) the training class's largest of RANGE_FEATURES
    margin: float = 1.5
    quantile: float = 0.99
    range_margin: float = 1.25
    stride: int = 8

    def __post_init__(self) -> None:
        self.tree = cKDTree(self.points)

    @classmethod
    def fit(cls, fit_refs: dict, val_refs: dict | None, margin: float = 1.5,
            quantile: float = 0.99, range_margin: float = 1.25, stride: int = 8,
            max_points: int = 60_000) -> NoveltyModel:
        """Tree from the fit tasks' moving samples, threshold from the held-out tasks
        (the fit tasks' own when there are none: each lies in the tree, so their
        distances are those of the subsample's spacing)."""
        tasks = motion_points(fit_refs, stride)
        X = np.concatenate([t for t in tasks if len(t)] or [np.zeros((1, 6))])
        scale = np.where(X.std(axis=0) > 0, X.std(axis=0), 1.0)
        keep = X[:: max(1, len(X) // max_points)] / scale
        model = cls(keep, scale, 1.0, range_features(fit_refs).max(axis=0), margin, quantile,
                    range_margin, stride)
        scores = model.motion_distance(val_refs if val_refs is not None else fit_refs)
        model.threshold = max(margin * float(np.percentile(scores, 95)), 1e-9)
        return model

    def motion_distance(self, refs: dict) -> np.ndarray:
        """Per task, the ``quantile`` of its moving samples' distances to the class."""
        out = []
        for pts in motion_points(refs, self.stride):
            if not len(pts):
                out.append(0.0)
                continue
            d, _ = self.tree.query(pts / self.scale, k=1)
            out.append(float(np.quantile(d, self.quantile)))
        return np.array(out)

    def range_score(self, refs: dict) -> np.ndarray:
        high = np.maximum(self.range_margin * np.asarray(self.range_high), 1e-300)
        return np.max(range_features(refs) / high, axis=1)

    def score(self, refs: dict) -> np.ndarray:
        """Novelty of tasks {axis: {signal: (n_t, n)}}: the larger of the two views."""
        return np.maximum(self.motion_distance(refs) / self.threshold, self.range_score(refs))

    def spec(self) -> dict:
        return {"threshold": self.threshold, "range_high": np.asarray(self.range_high).tolist(),
                "margin": self.margin, "quantile": self.quantile,
                "range_margin": self.range_margin, "stride": self.stride,
                "scale": self.scale.tolist()}

    @classmethod
    def from_spec(cls, spec: dict, points: np.ndarray) -> NoveltyModel:
        return cls(points, np.asarray(spec["scale"], dtype=float), float(spec["threshold"]),
                   np.asarray(spec["range_high"], dtype=float), float(spec["margin"]),
                   float(spec["quantile"]), float(spec["range_margin"]), int(spec["stride"]))
