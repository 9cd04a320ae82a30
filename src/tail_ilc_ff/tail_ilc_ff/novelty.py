"""How far a task is from the training class; <= 1 means like it, the same rule for
every length (a property of the motion, not of the trial's length or timing).

The largest of four views of the training class's envelope, each 1 at its margin:

* direction: per planar axis and sign of its velocity, the task's top speed against the
  class's in that direction (1 = ``margin`` x it). A direction the class never moved in
  scores 1 + the task's speed there over ``margin`` x the class's top speed: a reversed
  move is flagged in proportion to how fast it goes.
* axes together: the largest min(|v_x|, |v_y|) of the task (both axes moving at once)
  against the class's, the same way: a planar move after a class of one-axis moves is
  flagged.
* place: how far the task's positions reach beyond the box the class's positions
  covered, over ``place_margin`` x the box's size (at least ``place_floor`` m).
* range: max |position| and peak |velocity| .. |snap| over the planar axes against the
  class's largest (1 = ``margin`` x it): a move larger, faster or harsher than anything
  trained. The server refuses a task beyond ``max_novelty`` of this view as absurd.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tail_ilc_core.trajectory import PLANAR_AXES

RANGE_FEATURES = ("position", "velocity", "acceleration", "jerk", "snap")
SIGNS = ("+", "-")


def _signals(refs: dict, axis: str, name: str) -> np.ndarray:
    return np.atleast_2d(refs[axis][name])


def directional_speeds(refs: dict) -> np.ndarray:
    """(n_t, axes x signs): the top speed of every axis in each direction [m/s]."""
    cols = []
    for a in PLANAR_AXES:
        v = _signals(refs, a, "velocity")
        cols += [np.max(np.maximum(v, 0), axis=1), np.max(np.maximum(-v, 0), axis=1)]
    return np.stack(cols, axis=1)


def planar_speed(refs: dict) -> np.ndarray:
    """(n_t,): the largest min(|v_x|, |v_y|) of each task [m/s]."""
    vx, vy = (np.abs(_signals(refs, a, "velocity")) for a in PLANAR_AXES)
    return np.max(np.minimum(vx, vy), axis=1)


def position_box(refs: dict) -> np.ndarray:
    """(n_t, axes, 2): the least and largest position of every axis of each task [m]."""
    return np.stack([np.stack([_signals(refs, a, "position").min(axis=1),
                               _signals(refs, a, "position").max(axis=1)], axis=1)
                     for a in PLANAR_AXES], axis=1)


def range_features(refs: dict) -> np.ndarray:
    """(n_t, 5): max over the planar axes of max |position|, peak |v|, |a|, |j|, |s|."""
    return np.stack([np.max([np.max(np.abs(_signals(refs, a, k)), axis=1)
                             for a in PLANAR_AXES], axis=0) for k in RANGE_FEATURES], axis=1)


@dataclass
class NoveltyModel:
    speeds: list            # per axis and sign (x+, x-, y+, y-): the class's top speed [m/s]
    planar: float           # the class's largest min(|v_x|, |v_y|) [m/s]
    box: list               # per axis: [least, largest] position of the class [m]
    range_high: list        # per RANGE_FEATURES: the class's largest
    margin: float = 1.25
    place_margin: float = 0.25
    place_floor: float = 0.01

    @classmethod
    def fit(cls, refs: dict, margin: float = 1.25, place_margin: float = 0.25,
            place_floor: float = 0.01) -> NoveltyModel:
        """The envelope of the training tasks ``refs``."""
        box = position_box(refs)
        return cls(directional_speeds(refs).max(axis=0).tolist(),
                   float(planar_speed(refs).max()),
                   np.stack([box[:, :, 0].min(axis=0), box[:, :, 1].max(axis=0)], axis=1).tolist(),
                   range_features(refs).max(axis=0).tolist(), margin, place_margin, place_floor)

    def _against(self, values: np.ndarray, limit: float, top: float) -> np.ndarray:
        """values / (margin x limit); where the class never moved so (limit 0), 1 +
        values / (margin x top) for any motion at all."""
        if limit > 0:
            return values / (self.margin * limit)
        return np.where(values > 1e-12, 1.0 + values / (self.margin * max(top, 1e-12)), 0.0)

    def views(self, refs: dict) -> dict[str, np.ndarray]:
        """Per view, the score of each task."""
        top = max(self.speeds)
        speeds = directional_speeds(refs)
        direction = np.max([self._against(speeds[:, i], s, top)
                            for i, s in enumerate(self.speeds)], axis=0)
        together = self._against(planar_speed(refs), self.planar, top)
        box, own = np.asarray(self.box), position_box(refs)
        size = np.maximum(box[:, 1] - box[:, 0], self.place_floor)
        beyond = np.maximum(box[:, 0] - own[:, :, 0], own[:, :, 1] - box[:, 1])
        place = np.max(np.maximum(beyond, 0) / (self.place_margin * size), axis=1)
        return {"direction": direction, "axes together": together, "place": place,
                "range": self.range_score(refs)}

    def range_score(self, refs: dict) -> np.ndarray:
        high = np.maximum(self.margin * np.asarray(self.range_high), 1e-300)
        return np.max(range_features(refs) / high, axis=1)

    def score(self, refs: dict) -> np.ndarray:
        """Novelty of tasks {axis: {signal: (n_t, n)}}: the largest view."""
        return self.largest(self.views(refs))

    @staticmethod
    def largest(views: dict[str, np.ndarray]) -> np.ndarray:
        """The novelty of each task from its ``views``: the largest."""
        return np.max(list(views.values()), axis=0)

    def spec(self) -> dict:
        return asdict(self)

    @classmethod
    def from_spec(cls, spec: dict) -> NoveltyModel:
        speeds = [float(v) for v in spec["speeds"]]
        box = [[float(lo), float(hi)] for lo, hi in spec["box"]]
        high = [float(v) for v in spec["range_high"]]
        if len(speeds) != 2 * len(PLANAR_AXES) or len(box) != len(PLANAR_AXES) \
                or len(high) != len(RANGE_FEATURES):
            raise ValueError(f"novelty: {len(speeds)} speeds, {len(box)} boxes, {len(high)} "
                             "ranges: not this model's novelty")
        return cls(speeds, float(spec["planar"]), box, high, float(spec["margin"]),
                   float(spec["place_margin"]), float(spec["place_floor"]))
