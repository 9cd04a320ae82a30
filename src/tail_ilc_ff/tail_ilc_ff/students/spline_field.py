"""A smooth field over the stroke: tensor-product cubic B-splines on a uniform grid.

    phi(x, y) = sum_ij c_ij B_i((x - x_0) / h) B_j((y - y_0) / h)

with B the uniform cubic B-spline: at any point 4 x 4 basis functions are nonzero, so a
field of any resolution costs 16 terms per sample. The grid covers a box (the training
positions' with a margin); outside it the edge cells' polynomials continue. What
resolution h a stage needs is chosen on held-out tasks (basis_ff.py): fields with no
period (a coil array's tolerances, a cable slab's pull) are learned where the data went.
Between the lines the tasks scanned, a roughness penalty (``roughness``: the squared
second differences of the coefficients along x and along y, Eilers and Marx's
P-splines) carries the field over from its neighbours instead of shrinking it to zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class SplineGrid:
    """A uniform cubic B-spline grid: cells of h [m] from (x_0, y_0), n_x x n_y cells."""

    x0: float
    y0: float
    h: float
    n_x: int
    n_y: int

    @classmethod
    def covering(cls, box: tuple[float, float, float, float], h: float) -> SplineGrid:
        """The grid of cells of about h [m] that covers ``box`` (x_min, x_max, y_min,
        y_max), its cells fitted exactly to it."""
        sx, sy = box[1] - box[0], box[3] - box[2]
        n_x, n_y = max(1, math.ceil(sx / h - 1e-9)), max(1, math.ceil(sy / h - 1e-9))
        h = max(sx / n_x, sy / n_y, 1e-6)
        return cls(float(box[0]), float(box[2]), float(h), int(n_x), int(n_y))

    @property
    def n_nodes(self) -> int:
        return (self.n_x + 3) * (self.n_y + 3)

    def spec(self) -> list[float]:
        return [self.x0, self.y0, self.h, self.n_x, self.n_y]

    @classmethod
    def from_spec(cls, spec) -> SplineGrid:
        x0, y0, h, n_x, n_y = spec
        return cls(float(x0), float(y0), float(h), int(n_x), int(n_y))

    def sparse(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(node index (n, 16) int64, value (n, 16)) of the basis at positions (n,)."""
        x = np.ascontiguousarray(np.ravel(x), dtype=np.float64)
        y = np.ascontiguousarray(np.ravel(y), dtype=np.float64)
        idx = np.empty((x.size, 16), dtype=np.int64)
        val = np.empty((x.size, 16))
        _sparse(x, y, self.x0, self.y0, self.h, self.n_x, self.n_y, idx, val)
        return idx, val

    def evaluate(self, coefficients: np.ndarray, x, y) -> np.ndarray:
        """phi(x, y) for node coefficients (n_nodes,)."""
        shape = np.broadcast(x, y).shape
        x, y = (np.broadcast_to(np.asarray(a, dtype=float), shape) for a in (x, y))
        idx, val = self.sparse(x, y)
        return np.sum(np.asarray(coefficients)[idx] * val, axis=1).reshape(shape)


@numba.njit(cache=True, nogil=True, inline="always")
def cubic_weights(t: float, n: int) -> tuple[int, float, float, float, float]:
    """(first basis index, the 4 nonzero cubic B-spline values) at grid coordinate t."""
    c = int(math.floor(t))
    c = min(max(c, 0), n - 1)
    u = t - c
    v = 1.0 - u
    u2 = u * u
    u3 = u2 * u
    return (c, v * v * v / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
            (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0)


@numba.njit(cache=True, nogil=True)
def _sparse(x, y, x0, y0, h, n_x, n_y, idx, val):
    stride = n_y + 3
    for k in range(x.shape[0]):
        cx, a0, a1, a2, a3 = cubic_weights((x[k] - x0) / h, n_x)
        cy, b0, b1, b2, b3 = cubic_weights((y[k] - y0) / h, n_y)
        wx = (a0, a1, a2, a3)
        wy = (b0, b1, b2, b3)
        m = 0
        for i in range(4):
            for j in range(4):
                idx[k, m] = (cx + i) * stride + cy + j
                val[k, m] = wx[i] * wy[j]
                m += 1


TWO_SCALE = np.array([1.0, 4.0, 6.0, 4.0, 1.0]) / 8.0   # B_2h = sum_j c_j B_h(. - j)


def refinement(coarse: SplineGrid) -> tuple[SplineGrid, np.ndarray]:
    """The grid of half the cell on the same box, and R (fine nodes, coarse nodes) with
    every coarse basis function = R's column of fine ones (exact inside the box)."""
    fine = SplineGrid(coarse.x0, coarse.y0, coarse.h / 2, 2 * coarse.n_x, 2 * coarse.n_y)

    def one_d(n_coarse: int) -> np.ndarray:
        n_c, n_f = n_coarse + 3, 2 * n_coarse + 3
        R = np.zeros((n_f, n_c))
        for i in range(n_c):
            for j, c in enumerate(TWO_SCALE):
                k = 2 * i - 3 + j
                if 0 <= k < n_f:
                    R[k, i] = c
        return R

    return fine, np.kron(one_d(coarse.n_x), one_d(coarse.n_y))


def _second_differences(n: int) -> np.ndarray:
    """D (n - 2, n): (D c)_i = c_i - 2 c_{i+1} + c_{i+2}."""
    D = np.zeros((max(n - 2, 0), n))
    for i in range(n - 2):
        D[i, i:i + 3] = (1.0, -2.0, 1.0)
    return D


def roughness(grid: SplineGrid) -> np.ndarray:
    """R (n_nodes, n_nodes) with c^T R c = sum of the squared second differences of the
    node coefficients c along x and along y (node index = i_x (n_y + 3) + i_y, as
    ``sparse``); zero on fields linear in x and in y."""
    nx, ny = grid.n_x + 3, grid.n_y + 3
    Dx, Dy = _second_differences(nx), _second_differences(ny)
    return np.kron(Dx.T @ Dx, np.eye(ny)) + np.kron(np.eye(nx), Dy.T @ Dy)
