"""The stator's coil array: the coils under the mover carry its wrench, each with a gain
and a placement of its own.

A moving-magnet planar actuator has its coils in the stator, on a grid of pitch p
(``coil_pitch``, not a multiple of the magnet pitch), and its magnets on the mover; only
the coils under the mover's magnet array (footprint L_x x L_y, the plate) are active,
and the set switches as the mover moves. Coil (i, j) sits at (c_i, c_j) = (i p + dx_ij,
j p + dy_ij) and carries the share s(c_i - x; L_x) s(c_j - y; L_y) of the wrench, with

    s(u; L) = w(u) p / L,   w = (box_L * hat_p)(u) / p:  1 for |u| <= L/2 - p, 0 for
                            |u| >= L/2 + p, between them a smooth (piecewise quadratic)
                            fade over two pitches

(the footprint convolved with a coil's field, a hat two pitches wide: a coil fades in as
the array comes over it, and on a perfect grid the shares add up to 1 wherever the mover
is, the hats being a partition of unity). With a gain 1 + g_ij per coil, the coils exert
(1 + G(q)) times the commanded wrench on every DOF, and the force imbalance a torque:

    G(q)   = sum_ij g_ij s_i s_j + dx_ij s_i' s_j + dy_ij s_i s_j'    (to first order in
                                                                     the placement)
    L_x(q) = sum_ij g_ij s_i s_j (c_i - x),  L_y(q) = sum_ij g_ij s_i s_j (c_j - y)  [m]
    T_x += L_y F_z,  T_y -= L_x F_z,  T_z += L_x F_y - L_y F_x

with s_i' = ds/dc, nonzero only while coil i fades in or out: the placement errors act
at each switch. G has no period: it is a moving average of the coils' errors over the
footprint, with a transient wherever a coil enters or leaves. Every share is quadratic
in x between the points where some coil's fade changes form (two per pitch: i p +-
(L/2 mod p)), so on each cell of those lines G is exactly biquadratic and L_x, L_y are
cubic in their own coordinate: ``CoilTable``
holds each cell's polynomial, and the trial kernel evaluates the field at the mover's
position from it in a few dozen operations (``table_field``), the same values as the
sum over the coils (``coil_field``) to rounding. Each coil's errors are drawn
from (``coil_seed``, i, j) alone: the same coil has the same errors on any stroke.
Sizes (typical: per-coil gain 0.1-0.5 %, placement 10-100 um) after "On improved
commutation for moving-magnet planar actuators" (TU/e), which measures the effect of
manufacturing tolerances of a real prototype's coils.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

COIL_MARGIN = 2     # coils beyond the footprint at the stroke's edges, each side


@dataclass(frozen=True)
class CoilArray:
    """The coils under any position of the stroke, with their errors, as arrays."""

    pitch: float            # p [m]
    footprint: tuple        # (L_x, L_y) [m]
    i0: int                 # index of the first coil column (c_i = i p)
    j0: int                 # of the first coil row
    gain: np.ndarray        # (n_i, n_j) g_ij [-]
    dx: np.ndarray          # (n_i, n_j) placement errors [m]
    dy: np.ndarray

    @classmethod
    def of(cls, pitch: float, footprint, stroke, gain_tolerance: float,
           position_tolerance: float, seed: int) -> CoilArray:
        """The coils whose share can be nonzero anywhere in ``stroke`` (x_min, x_max,
        y_min, y_max) [m], errors drawn per coil from (seed, i, j): N(0, tolerance)."""
        lx, ly = float(footprint[0]), float(footprint[1])
        reach_x, reach_y = lx / 2 + pitch, ly / 2 + pitch
        i0 = math.floor((stroke[0] - reach_x) / pitch) - COIL_MARGIN
        i1 = math.ceil((stroke[1] + reach_x) / pitch) + COIL_MARGIN
        j0 = math.floor((stroke[2] - reach_y) / pitch) - COIL_MARGIN
        j1 = math.ceil((stroke[3] + reach_y) / pitch) + COIL_MARGIN
        shape = (i1 - i0 + 1, j1 - j0 + 1)
        draws = np.zeros((3,) + shape)
        if gain_tolerance or position_tolerance:
            for a in range(shape[0]):
                for b in range(shape[1]):
                    rng = np.random.default_rng([int(seed), (i0 + a) % 2**32, (j0 + b) % 2**32])
                    draws[:, a, b] = rng.standard_normal(3)
        return cls(float(pitch), (lx, ly), i0, j0, draws[0] * gain_tolerance,
                   draws[1] * position_tolerance, draws[2] * position_tolerance)

    def arrays(self) -> tuple:
        """What the trial kernel takes: (pitch, L_x, L_y, i0, j0, gain, dx, dy)."""
        return (self.pitch, self.footprint[0], self.footprint[1], self.i0, self.j0,
                self.gain, self.dx, self.dy)

    @property
    def perfect(self) -> bool:
        return not (self.gain.any() or self.dx.any() or self.dy.any())

    def field(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(G, L_x, L_y) at positions x, y [m] (broadcast together)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = _field_many(np.ascontiguousarray(x.ravel()), np.ascontiguousarray(y.ravel()),
                          *self.arrays()).reshape((3,) + x.shape)
        return out[0], out[1], out[2]


# the polynomial of a cell in its local coordinates u, v in [0, 1]: u^a v^b, a, b <= 3
_NODES = (0.1, 0.4, 0.6, 0.9)
_POWERS = tuple((a, b) for b in range(4) for a in range(4))


@dataclass(frozen=True)
class CoilTable:
    """(G, L_x, L_y) of a ``CoilArray`` as one polynomial per cell: the cells of x lie
    between i p + t_1 and i p + t_2 (three per period, some empty), those of y alike."""

    pitch: float
    tx: np.ndarray       # (2,) the breakpoints t_1 <= t_2 in [0, p) of x
    ty: np.ndarray
    i0: int              # first period of the cells (x = i p ..)
    j0: int
    coef: np.ndarray     # (n_cells_x, n_cells_y, 3, 16) per cell, per field: u^a v^b

    @classmethod
    def of(cls, coils: CoilArray) -> CoilTable:
        p = coils.pitch
        tx, ty = (np.sort([(L / 2) % p, (-L / 2) % p]) for L in coils.footprint)
        n_i, n_j = coils.gain.shape
        i0, j0 = coils.i0, coils.j0
        vander = np.array([[u**a * v**b for a, b in _POWERS] for u in _NODES for v in _NODES])
        inverse = np.linalg.inv(vander)
        cells_x = [_cell(i0, a, p, tx) for a in range(3 * n_i)]
        cells_y = [_cell(j0, b, p, ty) for b in range(3 * n_j)]
        nodes_x = np.array([[lo + u * w for u in _NODES] for lo, w in cells_x])
        nodes_y = np.array([[lo + v * w for v in _NODES] for lo, w in cells_y])
        values = _node_values(nodes_x, nodes_y, *coils.arrays())   # (a, b, 4 u, 4 v, 3)
        values = values.reshape(3 * n_i, 3 * n_j, len(_POWERS), 3)
        coef = np.einsum("pk,abkf->abfp", inverse, values)
        empty_x = np.array([w <= 0 for _, w in cells_x])
        empty_y = np.array([w <= 0 for _, w in cells_y])
        coef[empty_x] = 0.0
        coef[:, empty_y] = 0.0
        return cls(p, tx, ty, i0, j0, coef)

    def arrays(self) -> tuple:
        return self.pitch, self.tx, self.ty, self.i0, self.j0, self.coef


def _cell(first: int, index: int, pitch: float, t: np.ndarray) -> tuple[float, float]:
    """(start, width) [m] of cell ``index`` of one coordinate."""
    period, part = divmod(index, 3)
    base = (first + period) * pitch
    edges = (0.0, t[0], t[1], pitch)
    return base + edges[part], edges[part + 1] - edges[part]


@numba.njit(cache=True, nogil=True)
def _field_many(xs, ys, pitch, lx, ly, i0, j0, gain, dx, dy) -> np.ndarray:
    """coil_field at each point: (3, n)."""
    out = np.zeros((3, xs.shape[0]))
    scratch = np.zeros((3, gain_rows(pitch, ly)))
    for k in range(xs.shape[0]):
        out[0, k], out[1, k], out[2, k] = coil_field(xs[k], ys[k], pitch, lx, ly, i0, j0,
                                                     gain, dx, dy, scratch)
    return out


@numba.njit(cache=True, nogil=True)
def _node_values(nodes_x, nodes_y, pitch, lx, ly, i0, j0, gain, dx, dy) -> np.ndarray:
    """coil_field at every node of every cell: (cells x, cells y, 4, 4, 3 fields)."""
    n = nodes_x.shape[1]
    out = np.zeros((nodes_x.shape[0], nodes_y.shape[0], n, n, 3))
    scratch = np.zeros((3, gain_rows(pitch, ly)))
    for a in range(nodes_x.shape[0]):
        for b in range(nodes_y.shape[0]):
            for k in range(n):
                for m in range(n):
                    g, lev_x, lev_y = coil_field(nodes_x[a, k], nodes_y[b, m], pitch, lx, ly,
                                                 i0, j0, gain, dx, dy, scratch)
                    out[a, b, k, m, 0], out[a, b, k, m, 1], out[a, b, k, m, 2] = g, lev_x, lev_y
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _locate(q: float, pitch: float, t: np.ndarray, first: int, n_cells: int
            ) -> tuple[int, float]:
    """(cell index, local coordinate in [0, 1]) of q; outside the table its edge cell."""
    period = math.floor(q / pitch)
    r = q - period * pitch
    if r < t[0]:
        part, lo, hi = 0, 0.0, t[0]
    elif r < t[1]:
        part, lo, hi = 1, t[0], t[1]
    else:
        part, lo, hi = 2, t[1], pitch
    cell = 3 * (period - first) + part
    if cell < 0 or cell >= n_cells:
        cell = min(max(cell, 0), n_cells - 1)
    return cell, (r - lo) / (hi - lo)


@numba.njit(cache=True, nogil=True)
def table_field(x: float, y: float, pitch: float, tx: np.ndarray, ty: np.ndarray, i0: int,
                j0: int, coef: np.ndarray) -> tuple[float, float, float]:
    """(G, L_x, L_y) at (x, y) [m] from a ``CoilTable``'s arrays."""
    a, u = _locate(x, pitch, tx, i0, coef.shape[0])
    b, v = _locate(y, pitch, ty, j0, coef.shape[1])
    c = coef[a, b]
    out0 = out1 = out2 = 0.0
    for f in range(3):
        row = c[f]
        value = 0.0
        vb = 1.0
        for p in range(4):   # sum_b v^b (sum_a row[a + 4 b] u^a), by Horner in u
            value += vb * (row[4 * p] + u * (row[4 * p + 1] + u * (row[4 * p + 2]
                                                                 + u * row[4 * p + 3])))
            vb *= v
        if f == 0:
            out0 = value
        elif f == 1:
            out1 = value
        else:
            out2 = value
    return out0, out1, out2


@numba.njit(cache=True, nogil=True, inline="always")
def _hat_cdf(t: float, pitch: float) -> tuple[float, float]:
    """(int_{-inf}^t hat, hat(t)) of the hat max(0, 1 - |t| / p), its integral p."""
    if t <= -pitch:
        return 0.0, 0.0
    if t >= pitch:
        return pitch, 0.0
    if t <= 0.0:
        return (t + pitch) ** 2 / (2.0 * pitch), 1.0 + t / pitch
    return pitch - (pitch - t) ** 2 / (2.0 * pitch), 1.0 - t / pitch


@numba.njit(cache=True, nogil=True, inline="always")
def _share(u: float, half_width: float, pitch: float) -> tuple[float, float]:
    """(s, ds/dc) of a coil at offset u = c - q from the footprint's centre: s = w p / L,
    w = (H(u + L/2) - H(u - L/2)) / p with H the hat's integral."""
    h_hi, d_hi = _hat_cdf(u + half_width, pitch)
    h_lo, d_lo = _hat_cdf(u - half_width, pitch)
    length = 2.0 * half_width
    return (h_hi - h_lo) / length, (d_hi - d_lo) / length


@numba.njit(cache=True, nogil=True)
def gain_rows(pitch: float, ly: float) -> int:
    """How many coil rows can lie under the footprint at once (``coil_field``'s scratch)."""
    return int(math.ceil((ly + 2 * pitch) / pitch)) + 2


@numba.njit(cache=True, nogil=True)
def coil_field(x: float, y: float, pitch: float, lx: float, ly: float, i0: int, j0: int,
               gain: np.ndarray, dx: np.ndarray, dy: np.ndarray, scratch: np.ndarray
               ) -> tuple[float, float, float]:
    """(G, L_x, L_y) of the coils under the mover at (x, y) [m] (module docstring);
    ``scratch``: (3, gain_rows(pitch, ly)) of the caller's, written."""
    hx, hy = 0.5 * lx, 0.5 * ly
    ia = math.ceil((x - hx - pitch) / pitch)
    ib = math.floor((x + hx + pitch) / pitch)
    ja = math.ceil((y - hy - pitch) / pitch)
    jb = math.floor((y + hy + pitch) / pitch)
    n_i, n_j = gain.shape
    ia, ib = max(ia, i0), min(ib, i0 + n_i - 1)
    ja, jb = max(ja, j0), min(jb, j0 + n_j - 1)
    nb = jb - ja + 1
    sy, dsy, oy = scratch[0], scratch[1], scratch[2]
    for b in range(nb):
        uy = (ja + b) * pitch - y
        sy[b], dsy[b] = _share(uy, hy, pitch)
        oy[b] = uy
    big_g = lever_x = lever_y = 0.0
    for i in range(ia, ib + 1):
        ux = i * pitch - x
        sx, dsx = _share(ux, hx, pitch)
        row = i - i0
        gs = 0.0      # sum_j g_ij s_j
        gso = 0.0     # sum_j g_ij s_j (c_j - y)
        place = 0.0   # sum_j (dx_ij s_i' s_j + dy_ij s_i s_j')
        for b in range(nb):
            col = ja + b - j0
            g = gain[row, col]
            gs += g * sy[b]
            gso += g * sy[b] * oy[b]
            if dsx != 0.0:
                place += dx[row, col] * dsx * sy[b]
            if dsy[b] != 0.0:
                place += dy[row, col] * sx * dsy[b]
        big_g += sx * gs + place
        lever_x += sx * gs * ux
        lever_y += sx * gso
    return big_g, lever_x, lever_y
