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
* coverage: the share of the task's scanning samples (moving at constant velocity) over
  cells of the stroke (``Coverage``: ``cell`` m squares) where no training task scanned
  nor passed its neighbours, over ``tolerance``: a scan where no training task went.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from tail_ilc_core.trajectory import DERIVATIVES, PLANAR_AXES

RANGE_FEATURES = DERIVATIVES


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


def scan_positions(refs: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per task, (x, y) of its samples where a planar axis moves at constant velocity."""
    out = []
    x, y = (_signals(refs, a, "position") for a in PLANAR_AXES)
    v = [_signals(refs, a, "velocity") for a in PLANAR_AXES]
    acc = [_signals(refs, a, "acceleration") for a in PLANAR_AXES]
    for t in range(x.shape[0]):
        scanning = np.zeros(x.shape[1], dtype=bool)
        for vi, ai in zip(v, acc, strict=True):
            scanning |= (np.abs(vi[t]) > 1e-6) & (np.abs(ai[t]) < 1e-9)
        out.append((x[t, scanning], y[t, scanning]))
    return out


@dataclass
class Coverage:
    """The cells of the stroke the training tasks scanned over: a grid of ``cell`` [m]
    from (x0, y0), n_x x n_y, and the flat indices of the cells with a scan."""

    cell: float
    x0: float
    y0: float
    n_x: int
    n_y: int
    cells: list

    @classmethod
    def fit(cls, refs: dict, cell: float) -> Coverage:
        scans = scan_positions(refs)
        xs = np.concatenate([s[0] for s in scans] + [np.zeros(0)])
        ys = np.concatenate([s[1] for s in scans] + [np.zeros(0)])
        if not len(xs):
            return cls(cell, 0.0, 0.0, 1, 1, [])
        x0, y0 = float(xs.min()) - cell, float(ys.min()) - cell
        n_x = int(np.ceil((xs.max() - x0) / cell)) + 2
        n_y = int(np.ceil((ys.max() - y0) / cell)) + 2
        out = cls(cell, x0, y0, n_x, n_y, [])
        out.cells = sorted({int(i) for i in out.index(xs, ys)})
        return out

    def index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat cell index of positions (-1 outside the grid)."""
        ix = np.floor((np.asarray(x) - self.x0) / self.cell).astype(np.int64)
        iy = np.floor((np.asarray(y) - self.y0) / self.cell).astype(np.int64)
        inside = (ix >= 0) & (ix < self.n_x) & (iy >= 0) & (iy < self.n_y)
        return np.where(inside, ix * self.n_y + iy, -1)

    def covered(self) -> np.ndarray:
        """(n_x, n_y) bool: a cell scanned over, or next to one."""
        grid = np.zeros(self.n_x * self.n_y, dtype=bool)
        grid[np.asarray(self.cells, dtype=np.int64)] = True
        grid = grid.reshape(self.n_x, self.n_y)
        near = grid.copy()
        near[1:] |= grid[:-1]
        near[:-1] |= grid[1:]
        near[:, 1:] |= near[:, :-1].copy()
        near[:, :-1] |= near[:, 1:].copy()
        return near

    def uncovered_share(self, refs: dict) -> np.ndarray:
        """(n_t,): the share of each task's scanning samples outside the covered cells."""
        near = self.covered().ravel()
        out = []
        for x, y in scan_positions(refs):
            if not len(x):
                out.append(0.0)
                continue
            i = self.index(x, y)
            out.append(float(np.mean((i < 0) | ~near[np.maximum(i, 0)])))
        return np.array(out)


@dataclass
class NoveltyModel:
    speeds: list            # per axis and sign (x+, x-, y+, y-): the class's top speed [m/s]
    planar: float           # the class's largest min(|v_x|, |v_y|) [m/s]
    box: list               # per axis: [least, largest] position of the class [m]
    range_high: list        # per RANGE_FEATURES: the class's largest
    margin: float = 1.25
    place_margin: float = 0.25
    place_floor: float = 0.01
    coverage: Coverage | None = None
    coverage_tolerance: float = 0.5

    @classmethod
    def fit(cls, refs: dict, margin: float = 1.25, place_margin: float = 0.25,
            place_floor: float = 0.01, coverage_cell: float = 0.04,
            coverage_tolerance: float = 0.5) -> NoveltyModel:
        """The envelope of the training tasks ``refs``."""
        box = position_box(refs)
        return cls(directional_speeds(refs).max(axis=0).tolist(),
                   float(planar_speed(refs).max()),
                   np.stack([box[:, :, 0].min(axis=0), box[:, :, 1].max(axis=0)], axis=1).tolist(),
                   range_features(refs).max(axis=0).tolist(), margin, place_margin, place_floor,
                   Coverage.fit(refs, coverage_cell), coverage_tolerance)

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
        out = {"direction": direction, "axes together": together, "place": place,
               "range": self.range_score(refs)}
        if self.coverage is not None:
            out["coverage"] = self.coverage.uncovered_share(refs) / self.coverage_tolerance
        return out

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
        coverage = spec.get("coverage")
        if coverage is not None:
            c = Coverage(float(coverage["cell"]), float(coverage["x0"]), float(coverage["y0"]),
                         int(coverage["n_x"]), int(coverage["n_y"]),
                         [int(i) for i in coverage["cells"]])
            if not (0 < c.cell < 10 and 0 < c.n_x <= 10**4 and 0 < c.n_y <= 10**4
                    and all(0 <= i < c.n_x * c.n_y for i in c.cells)):
                raise ValueError("novelty.coverage: not a grid of cells over the stroke")
            coverage = c
        return cls(speeds, float(spec["planar"]), box, high, float(spec["margin"]),
                   float(spec["place_margin"]), float(spec["place_floor"]), coverage,
                   float(spec.get("coverage_tolerance", 0.5)))
