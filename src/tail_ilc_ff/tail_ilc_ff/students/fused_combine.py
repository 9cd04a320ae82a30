"""A FieldDesign's feedforward at every sample without its columns (what basis_ff serves).

Per sample k, with q~ = (q - center) / scale,

    coef_c(k) = theta_c + l_c . q~ + a_c . p(q~) + sum_w (W_cw cos phi_w + V_cw sin phi_w)
                + sum_nodes phi_node(q) s_c,node
    h(q)      = a_h . p(q~) + sum_w sum_{a = 1, x~, y~} a (W_aw cos phi_w + V_aw sin phi_w)
                + sum_nodes phi_node(q) s_h,node
    f(k)      = sum_c coef_c(k) B_c(k) + h(q(k)) - h(q(0)),   phi_w = k_w . q(k)

(planar_features.FieldDesign's columns contracted with their coefficients). The waves'
cos and sin are exact (float64) every ``ANCHOR`` samples and rotated in between,
e^{i phi(k)} = e^{i phi(k-1)} e^{i dphi}, with e^{i dphi} from its Taylor polynomial
(|dphi| <= ``MAX_STEP_RAD``: truncation below 1e-7; a larger step is computed exactly),
in float32: the fields are corrections of a few % of the force, their rounding (1e-7
of a field) is far below what the expert's signals hold. A sample costs a few dozen
fused multiply-adds per wave and no transcendental function. The fields are made sample
by sample (the waves side by side, the spline's 16 nodes), then each channel's part in a
pass over the samples (vectorized).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from tail_ilc_ff.students.spline_field import cubic_weights

ANCHOR = 64            # samples between exact cos and sin of the phases
MAX_STEP_RAD = 0.5     # the largest phase step rotated (Taylor to dphi^7: error < 1e-7)


FAST = {"reassoc", "contract", "nsz"}


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def combine_task(bt, x, y, center_x, center_y, scale, theta_base, i_dyn, lin, i_acc,
                 th_acc, th_static, monomials, i_mod, K, Wc, Ws, grid, theta_sp, per, out):
    """out (n,) [N] of one task: bt (n_base, n) float32 base channels, x, y (n,) [m] the
    positions; lin (2, n_dyn) the jerk and snap channels' q~ coefficients, th_acc
    (n_acc, n_mono) and th_static (n_mono,) the monomials', K (W, 2) [rad/m] the
    wavevectors, Wc, Ws (n_mod + 3, W) float32 the waves' cos and sin coefficients of the
    modulated channels i_mod and (last three rows) of the static field, times 1, x~ and
    y~ (planar_features.STATIC_SLOPES); grid (x0, y0, h, n_x,
    n_y), empty without a spline, theta_sp its node coefficients, ``per`` a node's.
    The fields first (sample by sample), then passes over the samples per channel."""
    n_base, n = bt.shape
    n_mono = monomials.shape[0]
    qx = (x - center_x) / scale
    qy = (y - center_y) / scale
    mono = np.empty((n_mono, n))
    for m in range(n_mono):   # (products: integer powers by pow() cost 10x)
        for k in range(n):
            mono[m, k] = 1.0
        for _ in range(monomials[m, 0]):
            for k in range(n):
                mono[m, k] *= qx[k]
        for _ in range(monomials[m, 1]):
            for k in range(n):
                mono[m, k] *= qy[k]
    static = np.zeros(n)
    for k in range(n):
        out[k] = 0.0
    for i in range(n_base):
        for k in range(n):
            out[k] += theta_base[i] * bt[i, k]
    for j in range(i_dyn.shape[0]):
        for k in range(n):
            out[k] += (lin[0, j] * qx[k] + lin[1, j] * qy[k]) * bt[i_dyn[j], k]
    for m in range(n_mono):
        for k in range(n):
            static[k] += th_static[m] * mono[m, k]
        for j in range(i_acc.shape[0]):
            for k in range(n):
                out[k] += th_acc[j, m] * mono[m, k] * bt[i_acc[j], k]
    if K.shape[0]:
        g = wave_fields(x, y, K, Wc, Ws)
        for j in range(i_mod.shape[0]):
            for k in range(n):
                out[k] += g[j, k] * bt[i_mod[j], k]
        h = i_mod.shape[0]
        for k in range(n):
            static[k] += g[h, k] + g[h + 1, k] * qx[k] + g[h + 2, k] * qy[k]
    if grid.shape[0] == 5:
        f = spline_fields(x, y, grid, theta_sp, per)
        for j in range(per - 1):
            for k in range(n):
                out[k] += f[j, k] * bt[i_acc[j], k]
        for k in range(n):
            static[k] += f[per - 1, k]
    start = static[0]
    for k in range(n):
        out[k] += static[k] - start


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def wave_fields(x, y, K, Wc, Ws):
    """g (rows, n) float32: g_r(k) = sum_w Wc_rw cos(k_w . q(k)) + Ws_rw sin(k_w . q(k)),
    the phasors exact every ANCHOR samples and rotated in between (the waves side by
    side: vectorized)."""
    n = x.shape[0]
    n_w = K.shape[0]
    n_rows = Wc.shape[0]
    kx = np.ascontiguousarray(K[:, 0]).astype(np.float32)
    ky = np.ascontiguousarray(K[:, 1]).astype(np.float32)
    kx_max = np.max(np.abs(K[:, 0]))
    ky_max = np.max(np.abs(K[:, 1]))
    c = np.zeros(n_w, dtype=np.float32)
    s = np.zeros(n_w, dtype=np.float32)
    g = np.empty((n_rows, n), dtype=np.float32)
    for k in range(n):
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
            g[r, k] = acc
    return g


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def spline_fields(x, y, grid, theta_sp, per):
    """f (per, n): field m at each sample, sum over the 16 nonzero nodes of
    phi_node(q) theta_sp[node * per + m]."""
    n = x.shape[0]
    gx0, gy0, gh, gnx, gny = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    stride = gny + 3
    f = np.empty((per, n))
    row = stride * per
    for k in range(n):
        cx, a0, a1, a2, a3 = cubic_weights((x[k] - gx0) / gh, gnx)
        cy, b0, b1, b2, b3 = cubic_weights((y[k] - gy0) / gh, gny)
        for m in range(per):     # (scalars: the weights stay in registers)
            i = (cx * stride + cy) * per + m
            r0 = (b0 * theta_sp[i] + b1 * theta_sp[i + per] + b2 * theta_sp[i + 2 * per]
                  + b3 * theta_sp[i + 3 * per])
            i += row
            r1 = (b0 * theta_sp[i] + b1 * theta_sp[i + per] + b2 * theta_sp[i + 2 * per]
                  + b3 * theta_sp[i + 3 * per])
            i += row
            r2 = (b0 * theta_sp[i] + b1 * theta_sp[i + per] + b2 * theta_sp[i + 2 * per]
                  + b3 * theta_sp[i + 3 * per])
            i += row
            r3 = (b0 * theta_sp[i] + b1 * theta_sp[i + per] + b2 * theta_sp[i + 2 * per]
                  + b3 * theta_sp[i + 3 * per])
            f[m, k] = a0 * r0 + a1 * r1 + a2 * r2 + a3 * r3
    return f
