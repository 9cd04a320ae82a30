"""The normal equations of a ``FieldDesign`` over a set of tasks: X^T X, X^T f, f^T f.

The dense columns (base, dynamics, waves) enter through BLAS, the spline's sparse ones
(16 nodes a sample) by a kernel that adds only their nonzero products, so a grid of a
few hundred nodes costs the Gram a few seconds, not the hours of a dense design. Least
squares from the Gram, with a ridge relative to each column's norm:

    theta = argmin ||X theta - f||^2 + sum_c lambda_c G_cc theta_c^2
"""
from __future__ import annotations

import numba
import numpy as np

from tail_ilc_ff.students.planar_features import FieldDesign


class Gram:
    """X^T X, X^T f, f^T f and the number of samples of a design over tasks."""

    def __init__(self, design: FieldDesign, stride: int):
        self.design, self.stride = design, int(stride)
        m = design.n_columns
        self.G = np.zeros((m, m))
        self.b = np.zeros(m)
        self.yy = 0.0
        self.n = 0

    def add(self, base, x, y, target, group: int = 8) -> Gram:
        """Tasks: base (n_t, n, n_base), x, y (n_t, n), their feedforward (n_t, n) [N],
        every ``stride``-th sample, ``group`` tasks at a time."""
        d = self.design
        sub = slice(None, None, self.stride)
        nd = d.n_dense
        for i in range(0, len(target), group):
            part = slice(i, i + group)
            b = base[part, sub].reshape(-1, base.shape[-1])
            xs, ys = x[part, sub].reshape(-1), y[part, sub].reshape(-1)
            m = x[part, sub].shape[1]
            x0, y0 = np.repeat(x[part, 0], m), np.repeat(y[part, 0], m)
            t = target[part, sub].reshape(-1)
            D = d.dense(b, xs, ys, x0, y0)
            self.G[:nd, :nd] += D.T @ D
            self.b[:nd] += D.T @ t
            if d.n_sparse:
                cols, vals = d.sparse(b, xs, ys, x0, y0)
                _add_sparse(self.G, self.b, nd, D, cols, vals, t)
            self.yy += float(t @ t)
            self.n += len(t)
        return self

    @staticmethod
    def weighted_sum(grams: list[Gram], weights) -> Gram:
        """sum_i w_i Gram_i (the Gram of the tasks' weighted least squares)."""
        out = Gram(grams[0].design, grams[0].stride)
        for w, g in zip(weights, grams, strict=True):
            out.G += w * g.G
            out.b += w * g.b
            out.yy += w * g.yy
            out.n += g.n
        return out

    def solve(self, cols: np.ndarray, ridge=1e-10, penalty: np.ndarray | None = None
              ) -> np.ndarray:
        """theta of the columns ``cols``; ``ridge``: lambda, one or per column;
        ``penalty``: a matrix (the last columns of ``cols``) added to X^T X as it is,
        argmin ||X theta - f||^2 + theta^T P theta (a roughness penalty)."""
        G = self.G[np.ix_(cols, cols)]     # a copy (fancy indexing)
        if penalty is not None and len(penalty):
            G[-len(penalty):, -len(penalty):] += penalty
        diag = np.diag(G)
        floor = max(float(np.max(diag)) * 1e-14, 1e-300) if len(diag) else 1e-300
        d = np.sqrt(np.maximum(diag, floor))
        A = G / np.outer(d, d)
        A[np.diag_indices_from(A)] += np.broadcast_to(ridge, len(d))
        try:
            theta = np.linalg.solve(A, self.b[cols] / d)
        except np.linalg.LinAlgError:
            theta = np.linalg.lstsq(A, self.b[cols] / d, rcond=None)[0]
        return theta / d

    def sse(self, cols: np.ndarray, theta: np.ndarray) -> float:
        """||X_cols theta - f||^2 over this set."""
        G = self.G[np.ix_(cols, cols)]
        return float(self.yy - 2 * theta @ self.b[cols] + theta @ G @ theta)

    def rms(self, cols: np.ndarray, theta: np.ndarray) -> float:
        """rms [N] of X_cols theta - f per sample."""
        return float(np.sqrt(max(self.sse(cols, theta), 0.0) / max(self.n, 1)))


@numba.njit(cache=True, nogil=True)
def _add_sparse(G, b, nd, D, cols, vals, t):
    """The spline block of the Gram: G[nd + c, :nd] (and its transpose), G[nd + c,
    nd + c'] and b[nd + c] from the rows' nonzero spline entries."""
    rows, n_e = cols.shape
    n_dense = D.shape[1]
    for r in range(rows):
        for e in range(n_e):
            v = vals[r, e]
            if v == 0.0:
                continue
            c = nd + cols[r, e]
            b[c] += v * t[r]
            for j in range(n_dense):
                g = v * D[r, j]
                G[c, j] += g
                G[j, c] += g
            for e2 in range(n_e):
                G[c, nd + cols[r, e2]] += v * vals[r, e2]


@numba.njit(cache=True, nogil=True)
def sparse_gram(G, b, cols, vals, t):
    """G += S^T S, b += S^T t for sparse rows S (cols, vals (rows, E))."""
    rows, n_e = cols.shape
    for r in range(rows):
        for e in range(n_e):
            v = vals[r, e]
            if v == 0.0:
                continue
            c = cols[r, e]
            b[c] += v * t[r]
            for e2 in range(n_e):
                G[c, cols[r, e2]] += v * vals[r, e2]


@numba.njit(cache=True, nogil=True)
def sparse_times(cols, vals, theta) -> np.ndarray:
    """S theta for sparse rows S (cols, vals (rows, E))."""
    rows, n_e = cols.shape
    out = np.zeros(rows)
    for r in range(rows):
        acc = 0.0
        for e in range(n_e):
            acc += vals[r, e] * theta[cols[r, e]]
        out[r] = acc
    return out


@numba.njit(cache=True, nogil=True)
def sparse_transpose_times(cols, vals, t, n: int) -> np.ndarray:
    """S^T t (n,) for sparse rows S (cols, vals (rows, E))."""
    out = np.zeros(n)
    rows, n_e = cols.shape
    for r in range(rows):
        for e in range(n_e):
            out[cols[r, e]] += vals[r, e] * t[r]
    return out
