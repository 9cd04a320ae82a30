"""The wavevectors of a position dependence, from data alone, in any direction.

A planar stage's force depends on where the mover is, periodically along its magnet
array and its coil grid (each in a frame of its own, with harmonics). After the fit of
everything else, the residual r of the expert's signals holds, per sample, terms

    sum_b m_b(t) (c_b cos(k . q(t)) + d_b sin(k . q(t)))
        + c_s (cos(k . q) - cos(k . q_0)) + d_s (sin(k . q) - sin(k . q_0)),

with m_b the modulated signals (velocity and acceleration of every axis) and q_0 the
task's start. Nothing here knows a pitch or a direction: ``periodogram`` is the 2-D
periodogram of those sums, sum_b |sum_t r m_b e^{-i k.q}|^2 / sum_t m_b^2 plus the
static part's, over every wavevector of a plane grid at once (the samples binned by
position, one 2-D FFT per signal); ``refine`` takes a peak to the least-squares optimum
by Gauss-Newton on (k_x, k_y), because a phase error grows with the distance travelled
and the wavevector must be right to far better than a grid step. basis_ff.py adds the
peaks of the residual round after round and chooses how many to keep on held-out tasks.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter

from tail_ilc_ff.students.planar_features import cos_sin


@dataclass(frozen=True)
class Samples:
    """What the search reads, per sample: the residual r [N], the modulated signals
    (n, B), positions q and the task's start q_0 [m], and the task's index."""

    r: np.ndarray
    mods: np.ndarray
    x: np.ndarray
    y: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    task: np.ndarray      # int64, 0..n_tasks-1

    def every(self, n: int) -> Samples:
        """Every n-th sample (the refinement's: a few hundred thousand are plenty)."""
        sub = slice(None, None, max(int(n), 1))
        return Samples(self.r[sub], self.mods[sub], self.x[sub], self.y[sub], self.x0[sub],
                       self.y0[sub], self.task[sub])


@dataclass(frozen=True)
class Peak:
    k: tuple[float, float]   # (k_x, k_y) [rad/m]
    gain: float              # share of the residual's sum of squares its columns remove

    @property
    def period_m(self) -> float:
        return 2 * np.pi / float(np.hypot(*self.k))


def periodogram(s: Samples, bin_m: float, oversample: int = 2
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k_x (M,), k_y (L,) [rad/m], power (M, L)) on the half plane k_y >= 0 (k and -k
    give the same columns), of samples binned on a grid of ``bin_m`` [m]."""
    x_lo, y_lo = float(min(s.x.min(), s.x0.min())), float(min(s.y.min(), s.y0.min()))
    span = max(float(max(s.x.max(), s.x0.max())) - x_lo,
               float(max(s.y.max(), s.y0.max())) - y_lo, bin_m)
    n_bins = int(np.ceil(span / bin_m)) + 1
    n_fft = 1 << int(np.ceil(np.log2(oversample * n_bins)))

    def binned(weights, x, y) -> np.ndarray:
        ix = np.floor((x - x_lo) / bin_m).astype(np.int64)
        iy = np.floor((y - y_lo) / bin_m).astype(np.int64)
        grid = np.bincount(ix * n_fft + iy, weights, n_fft * n_fft).reshape(n_fft, n_fft)
        return np.fft.rfft2(grid)

    power = np.zeros((n_fft, n_fft // 2 + 1))
    for b in range(s.mods.shape[1]):
        norm = float(np.sum(s.mods[:, b] ** 2))
        if norm > 0:
            power += 2 * np.abs(binned(s.r * s.mods[:, b], s.x, s.y)) ** 2 / norm
    per_task = np.bincount(s.task, s.r)
    first = np.unique(s.task, return_index=True)[1]
    static = binned(s.r, s.x, s.y) - binned(per_task[s.task[first]], s.x0[first],
                                            s.y0[first])
    power += np.abs(static) ** 2 / max(len(s.r), 1)
    kx = 2 * np.pi * np.fft.fftfreq(n_fft, bin_m)
    ky = 2 * np.pi * np.fft.rfftfreq(n_fft, bin_m)
    return kx, ky, power


def peaks(kx: np.ndarray, ky: np.ndarray, power: np.ndarray, count: int,
          k_range: tuple[float, float], exclude=(), exclude_radius: float = 0.0
          ) -> list[tuple[float, float]]:
    """The ``count`` largest local maxima with k_range[0] <= |k| <= k_range[1], none
    within ``exclude_radius`` [rad/m] of a wavevector of ``exclude`` (or of its -k)."""
    K = np.hypot(kx[:, None], ky[None, :])
    ok = (K >= k_range[0]) & (K <= k_range[1])
    for k in exclude:
        for sign in (1, -1):
            ok &= np.hypot(kx[:, None] - sign * k[0], ky[None, :] - sign * k[1]) > exclude_radius
    local = (power == maximum_filter(power, size=3, mode="wrap")) & ok
    flat = np.flatnonzero(local)
    best = flat[np.argsort(power.ravel()[flat])[::-1][:count]]
    i, j = np.unravel_index(best, power.shape)
    return [(float(kx[a]), float(ky[b])) for a, b in zip(i, j, strict=True)]


def wave_combinations(waves, k_range: tuple[float, float]) -> list[tuple[float, float]]:
    """k_i + k_j, k_i - k_j (i < j) and 2 k_i of ``waves`` [rad/m] with k_range[0] <=
    |k| <= k_range[1]: the wavevectors of the products of two periodic terms (a lattice's
    E(q) times a force that is itself periodic in q, two lattices' terms multiplied)."""
    ks = [np.asarray(k, dtype=float) for k in waves]
    out = []
    for i, a in enumerate(ks):
        out.append(2 * a)
        for b in ks[i + 1:]:
            out += [a + b, a - b]
    return [(float(k[0]), float(k[1])) for k in out
            if k_range[0] <= float(np.hypot(*k)) <= k_range[1]]


def wave_columns(s: Samples, k, center) -> tuple[np.ndarray, tuple]:
    """The wave's columns (n, 2B + 2) at wavevector k, and what the derivative needs."""
    px, py = s.x - center[0], s.y - center[1]
    p0x, p0y = s.x0 - center[0], s.y0 - center[1]
    c, sn = (a.astype(float) for a in cos_sin(k[0] * px + k[1] * py))
    c0, s0 = (a.astype(float) for a in cos_sin(k[0] * p0x + k[1] * p0y))
    cols = np.concatenate([s.mods * c[:, None], s.mods * sn[:, None],
                           (c - c0)[:, None], (sn - s0)[:, None]], axis=1)
    return cols, (c, sn, c0, s0, px, py, p0x, p0y)


def refine(s: Samples, k0, center, iterations: int = 6, max_step: float | None = None
           ) -> Peak:
    """The wavevector near k0 [rad/m] whose columns fit the residual best (Gauss-Newton
    on k with the columns' coefficients, steps at most ``max_step`` [rad/m]), and the
    share of the residual's sum of squares they remove."""
    rr = float(s.r @ s.r)
    if rr <= 0:
        return Peak(tuple(map(float, k0)), 0.0)
    B = s.mods.shape[1]
    k = np.array(k0, dtype=float)
    best = Peak(tuple(k), -np.inf)
    for _ in range(iterations):
        cols, (c, sn, c0, s0, px, py, p0x, p0y) = wave_columns(s, k, center)
        G = cols.T @ cols
        rhs = cols.T @ s.r
        scale = np.sqrt(np.maximum(np.diag(G), 1e-300))
        theta = np.linalg.solve(G / np.outer(scale, scale) + 1e-12 * np.eye(len(G)),
                                rhs / scale) / scale
        gain = float(rhs @ theta) / rr
        if gain > best.gain:
            best = Peak((float(k[0]), float(k[1])), gain)
        a, b2 = theta[:B], theta[B:2 * B]
        mc, ms = s.mods @ a, s.mods @ b2           # the cos and sin parts' amplitudes
        js, jc = theta[2 * B], theta[2 * B + 1]     # the static part's
        # d/dk of the model: d cos(k.p) = -sin(k.p) p, d sin(k.p) = cos(k.p) p
        dphase = -mc * sn + ms * c - js * sn + jc * c
        d0 = js * s0 - jc * c0
        J = np.stack([dphase * px + d0 * p0x, dphase * py + d0 * p0y], axis=1)
        full = np.concatenate([cols, J], axis=1)
        Gf = full.T @ full
        sf = np.sqrt(np.maximum(np.diag(Gf), 1e-300))
        resid = s.r - cols @ theta
        step = np.linalg.solve(Gf / np.outer(sf, sf) + 1e-12 * np.eye(len(Gf)),
                               full.T @ resid / sf) / sf
        dk = step[-2:]
        if max_step is not None:
            norm = float(np.hypot(*dk))
            if norm > max_step:
                dk = dk * (max_step / norm)
        k = k + dk
        if float(np.hypot(*dk)) < 1e-9 * max(float(np.hypot(*k)), 1.0):
            break
    return best


def held_out_gain(fit: Samples, val: Samples, k, center) -> float:
    """The share of the held-out residual's sum of squares the wave's columns remove
    with their coefficients fitted on ``fit`` (negative: it makes the held-out worse)."""
    cols, _ = wave_columns(fit, k, center)
    G = cols.T @ cols
    scale = np.sqrt(np.maximum(np.diag(G), 1e-300))
    theta = np.linalg.solve(G / np.outer(scale, scale) + 1e-12 * np.eye(len(G)),
                            cols.T @ fit.r / scale) / scale
    vcols, _ = wave_columns(val, k, center)
    rr = float(val.r @ val.r)
    return 1.0 - float(np.sum((val.r - vcols @ theta) ** 2)) / rr if rr > 0 else 0.0
