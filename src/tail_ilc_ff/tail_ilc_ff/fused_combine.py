"""A FieldDesign's feedforward at every sample in one pass (what basis_ff serves).

Per sample k, with q~ = (q - center) / scale,

    coef_c(k) = theta_c + l_c . q~ + a_c . p(q~) + sum_w (W_cw cos phi_w + V_cw sin phi_w)
                + sum_nodes phi_node(q) s_c,node
    f(k)      = sum_c coef_c(k) B_c(k) + h(q(k)) - h(q(0)),   phi_w = k_w . q(k)

(planar_features.FieldDesign's columns contracted with their coefficients). The waves'
cos and sin are exact (float64) every ``ANCHOR`` samples and rotated in between,
e^{i phi(k)} = e^{i phi(k-1)} e^{i dphi}, with e^{i dphi} from its Taylor polynomial
(|dphi| <= ``MAX_STEP_RAD``: truncation below 1e-7; a larger step is computed exactly),
in float32: the fields are corrections of a few % of the force, their rounding (1e-7
of a field) is far below what the expert's signals hold. A sample costs a few dozen
fused multiply-adds per wave and no transcendental function.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from tail_ilc_ff.spline_field import cubic_weights

ANCHOR = 64            # samples between exact cos and sin of the phases
MAX_STEP_RAD = 0.5     # the largest phase step rotated (Taylor to dphi^7: error < 1e-7)


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz"})
def combine_task(bt, x, y, center_x, center_y, scale, theta_base, i_dyn, lin, i_acc,
                 th_acc, th_static, monomials, i_mod, K, Wc, Ws, grid, theta_sp, per, out):
    """out (n,) [N] of one task: bt (n_base, n) float32 base channels, x, y (n,) [m] the
    positions; lin (2, n_dyn) the jerk and snap channels' q~ coefficients, th_acc
    (n_acc, n_mono) and th_static (n_mono,) the monomials', K (W, 2) [rad/m] the
    wavevectors, Wc, Ws (n_mod + 1, W) float32 the waves' cos and sin coefficients of the
    modulated channels i_mod and (last row) of the static field; grid (x0, y0, h, n_x,
    n_y), empty without a spline, theta_sp its node coefficients, ``per`` a node's."""
    n_base, n = bt.shape
    n_w = K.shape[0]
    n_rows = Wc.shape[0]
    n_mod = n_rows - 1
    n_mono = monomials.shape[0]
    coef = np.empty(n_base)
    mono = np.empty(n_mono)
    c = np.zeros(n_w, dtype=np.float32)
    s = np.zeros(n_w, dtype=np.float32)
    g = np.zeros(n_rows, dtype=np.float32)
    field = np.zeros(per)
    kx = np.ascontiguousarray(K[:, 0]).astype(np.float32)   # (contiguous: vectorized)
    ky = np.ascontiguousarray(K[:, 1]).astype(np.float32)
    kx_max = np.max(np.abs(K[:, 0])) if n_w else 0.0
    ky_max = np.max(np.abs(K[:, 1])) if n_w else 0.0
    has_grid = grid.shape[0] == 5
    static0 = 0.0
    for k in range(n):
        qx = (x[k] - center_x) / scale
        qy = (y[k] - center_y) / scale
        for i in range(n_base):
            coef[i] = theta_base[i]
        for j in range(i_dyn.shape[0]):
            coef[i_dyn[j]] += lin[0, j] * qx + lin[1, j] * qy
        for m in range(n_mono):   # (products: integer powers by pow() cost 10x)
            p = 1.0
            for _ in range(monomials[m, 0]):
                p *= qx
            for _ in range(monomials[m, 1]):
                p *= qy
            mono[m] = p
        static = 0.0
        for m in range(n_mono):
            static += th_static[m] * mono[m]
        for j in range(i_acc.shape[0]):
            a = 0.0
            for m in range(n_mono):
                a += th_acc[j, m] * mono[m]
            coef[i_acc[j]] += a
        if n_w:
            dx = x[k] - x[k - 1] if k else 0.0
            dy = y[k] - y[k - 1] if k else 0.0
            if k % ANCHOR == 0 or kx_max * abs(dx) + ky_max * abs(dy) > MAX_STEP_RAD:
                for w in range(n_w):
                    phase = K[w, 0] * x[k] + K[w, 1] * y[k]
                    c[w] = math.cos(phase)
                    s[w] = math.sin(phase)
            else:
                dx32, dy32 = np.float32(dx), np.float32(dy)
                for w in range(n_w):
                    d = kx[w] * dx32 + ky[w] * dy32
                    d2 = d * d
                    cd = np.float32(1.0) - d2 * (np.float32(0.5) - d2 * (
                        np.float32(1.0 / 24.0) - d2 * np.float32(1.0 / 720.0)))
                    sd = d * (np.float32(1.0) - d2 * (np.float32(1.0 / 6.0) - d2 * (
                        np.float32(1.0 / 120.0) - d2 * np.float32(1.0 / 5040.0))))
                    cw = c[w]
                    c[w] = cw * cd - s[w] * sd
                    s[w] = s[w] * cd + cw * sd
            for r in range(n_rows):
                acc = np.float32(0.0)
                for w in range(n_w):
                    acc += Wc[r, w] * c[w] + Ws[r, w] * s[w]
                g[r] = acc
            for j in range(n_mod):
                coef[i_mod[j]] += g[j]
            static += g[n_mod]
        if has_grid:
            x0, y0, h, n_x, n_y = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
            cx, a0, a1, a2, a3 = cubic_weights((x[k] - x0) / h, n_x)
            cy, b0, b1, b2, b3 = cubic_weights((y[k] - y0) / h, n_y)
            wx = (a0, a1, a2, a3)
            wy = (b0, b1, b2, b3)
            field[:] = 0.0
            stride = n_y + 3
            for i in range(4):
                row = ((cx + i) * stride + cy) * per
                for j in range(4):
                    weight = wx[i] * wy[j]
                    node = row + j * per
                    for m in range(per):
                        field[m] += weight * theta_sp[node + m]
            for j in range(per - 1):
                coef[i_acc[j]] += field[j]
            static += field[per - 1]
        total = 0.0
        for i in range(n_base):
            total += coef[i] * bt[i, k]
        if k == 0:
            static0 = static
        out[k] = total + static - static0

