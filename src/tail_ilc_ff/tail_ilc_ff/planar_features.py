"""What the feedforward of a planar stage is made of, as signals of the references.

With the position-dependent wrench error w_true = (I + E(x, y)) w_cmd (a sum of
cos(k (n_x x + n_y y) + phi) terms, k = 2 pi / tau, tau the magnet pitch), the ILC's
correction of axis i on top of mass feedforward is, to first order in E,

    f_i = sum_a B_a(t) c_ia                          (mass error, damping, compliance,
                                                      and the other axis through the modes)
        - sum_{a, w} (m a_a + c v_a)(t) E_ia,w(q(t))  (the commanded force, position-modulated)
        - m g (E_iz,w(q(t)) - E_iz,w(q(0)))           (the levitation force: acts at rest and
                                                      at constant velocity; the feedback's
                                                      integrator holds what it was at the start)

with B_a = (velocity, acceleration, jerk, snap) of every planar axis a, all advanced by
the (d + 1/2) samples of delay and hold and passed through the expert's robustness
filter Q, and q = (x, y) the reference positions d samples ahead: the command of sample
t acts from sample t + d on, at the mover's position there. Every wavevector w = (n_x,
n_y) contributes the columns v_a cos, v_a sin, a_a cos, a_a sin for each planar axis a,
and cos - cos(start), sin - sin(start). Nothing here knows the plant: the pitch and the
wavevectors are chosen from data (basis_ff.py).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numba
import numpy as np

from tail_ilc_core.signals import advance, q_filter, shift_ahead
from tail_ilc_core.trajectory import PLANAR_AXES

BASE = ("velocity", "acceleration", "jerk", "snap")
MODULATED = ("velocity", "acceleration")   # the commanded force's parts E multiplies


@dataclass(frozen=True)
class FeatureSettings:
    sample_time: float            # [s]
    delay_samples: int            # computation delay d [samples]
    q_cutoff_hz: float            # the expert's Q
    q_order: int
    q_pad_samples: int = 1024     # FFT padding of Q (its impulse response: ~100 samples)


def lattice(max_harmonic: int) -> list[tuple[int, int]]:
    """Every wavevector (n_x, n_y) with max(|n_x|, |n_y|) <= H, one of each +-pair."""
    h = int(max_harmonic)
    return [(nx, ny) for nx in range(0, h + 1) for ny in range(-h, h + 1) if (nx, ny) > (0, 0)]


def phasors(x: np.ndarray, y: np.ndarray, wavenumber: float, waves) -> np.ndarray:
    """cos and sin of k (n_x x + n_y y) for each wavevector, (2W,) + x.shape: the W
    cosines, then the W sines. From cos and sin of k x and of k y alone (four trigonometric calls,
    not two per wavevector): the harmonics by the Chebyshev recurrences, the sums by the
    angle-addition formulas."""
    waves = list(waves)
    out = np.empty((2 * len(waves),) + np.shape(x))
    if not waves:
        return out
    cx, sx = _harmonics(wavenumber * x, max(abs(w[0]) for w in waves))
    cy, sy = _harmonics(wavenumber * y, max(abs(w[1]) for w in waves))
    n_w = len(waves)
    for i, (nx, ny) in enumerate(waves):
        sign_x, sign_y = (1.0 if nx >= 0 else -1.0), (1.0 if ny >= 0 else -1.0)
        ax, ay = abs(nx), abs(ny)
        sxy = sign_x * sign_y
        out[i] = cx[ax] * cy[ay] - sxy * sx[ax] * sy[ay]
        out[n_w + i] = sign_x * sx[ax] * cy[ay] + sign_y * cx[ax] * sy[ay]
    return out


def _harmonics(phase: np.ndarray, n: int) -> tuple[list, list]:
    """[cos(m phase)], [sin(m phase)] for m = 0..n (Chebyshev: cos((m+1) p) = 2 cos p
    cos(m p) - cos((m-1) p), the same for sin)."""
    c1, s1 = np.cos(phase), np.sin(phase)
    cos, sin = [np.ones_like(phase), c1], [np.zeros_like(phase), s1]
    for m in range(1, n):
        cos.append(2 * c1 * cos[m] - cos[m - 1])
        sin.append(2 * c1 * sin[m] - sin[m - 1])
    return cos[:n + 1], sin[:n + 1]


class PlanarFeatures:
    """The columns of the feedforward of one axis, for references of every planar axis.

    The signals of the last references are kept (``_last``) while those references live:
    the models of x and y of one request filter the same references once, and a server
    at rest keeps no request's signals (weak references: 12 MB at 200 000 samples)."""

    _last: tuple = ((), None)

    def __init__(self, settings: FeatureSettings, axes: tuple[str, ...] = PLANAR_AXES):
        self.settings, self.axes = settings, tuple(axes)
        self.Q = q_filter(settings.q_cutoff_hz, settings.q_order, settings.sample_time,
                          settings.q_pad_samples)

    @property
    def n_base(self) -> int:
        return len(BASE) * len(self.axes)

    def per_wave(self) -> int:
        return 2 * len(MODULATED) * len(self.axes) + 2

    def base_names(self) -> list[str]:
        return [f"{k}_{a}" for a in self.axes for k in BASE]

    def signals(self, refs: dict[str, dict[str, np.ndarray]], chunk: int = 32
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(base (n_t, n, n_base) Q-filtered and advanced, x and y (n_t, n) d samples
        ahead) of references {axis: {position..snap: (n_t, n)}}, ``chunk`` tasks at a
        time (the padded spectra of all would be GBs)."""
        s = self.settings
        arrays = tuple(refs[a][k] for a in self.axes for k in ("position", *BASE))
        key, cached = PlanarFeatures._last
        if cached is not None and key[0] == (s, self.axes, chunk) and len(key[1]) == len(
                arrays) and all(a() is b for a, b in zip(key[1], arrays, strict=True)):
            return cached
        sig = {a: {k: np.atleast_2d(refs[a][k]) for k in ("position", *BASE)}
               for a in self.axes}
        n_t, n = sig[self.axes[0]]["position"].shape
        base = np.empty((n_t, n, self.n_base))
        for i in range(0, n_t, chunk):
            rows = []
            for axis in self.axes:
                adv = advance({k: sig[axis][k][i:i + chunk] for k in BASE}, s.sample_time,
                              s.delay_samples)
                rows += [adv[k] for k in BASE]
            base[i:i + chunk] = np.moveaxis(self.Q(np.stack(rows, axis=1)), 1, -1)
        x, y = (shift_ahead(sig[a]["position"], int(s.delay_samples)) for a in self.axes)
        if n_t == 1:  # a request: worth keeping for the other axis' model
            entry = (((s, self.axes, chunk), tuple(weakref.ref(a) for a in arrays)),
                     (base, x, y))
            PlanarFeatures._last = entry
            weakref.finalize(arrays[0], PlanarFeatures._forget, entry)
        return base, x, y

    @staticmethod
    def _forget(entry: tuple) -> None:
        """Drop the kept signals once the references they came from are gone."""
        if PlanarFeatures._last is entry:
            PlanarFeatures._last = ((), None)

    def design(self, base: np.ndarray, x: np.ndarray, y: np.ndarray, wavenumber: float,
               waves) -> np.ndarray:
        """Columns (n_base + per_wave * len(waves), ..., n), column first, for base
        (..., n, n_base) and positions x, y (..., n); the start values are those of the
        first sample."""
        waves = list(waves)
        n_mod = len(MODULATED) * len(self.axes)
        base = np.moveaxis(base, -1, 0)                          # (n_base, ..., n)
        out = np.empty((self.n_base + self.per_wave() * len(waves),) + base.shape[1:])
        out[:self.n_base] = base
        idx = [a * len(BASE) + BASE.index(k) for a in range(len(self.axes)) for k in MODULATED]
        modulated = base[idx]
        col = self.n_base
        trig = phasors(x, y, wavenumber, waves)
        for w in range(len(waves)):
            c, s = trig[w], trig[len(waves) + w]
            np.multiply(modulated, c, out=out[col:col + n_mod])
            np.multiply(modulated, s, out=out[col + n_mod:col + 2 * n_mod])
            out[col + 2 * n_mod] = c - c[..., :1]
            out[col + 2 * n_mod + 1] = s - s[..., :1]
            col += self.per_wave()
        return out

    def combine(self, base: np.ndarray, x: np.ndarray, y: np.ndarray, wavenumber: float,
                waves, coefficients: np.ndarray) -> np.ndarray:
        """design(...) contracted with ``coefficients`` (..., n), without building the
        columns (``_combine_kernel``: sample by sample, a few microseconds a thousand)."""
        waves = np.asarray(list(waves), dtype=np.int64).reshape(-1, 2)
        idx = np.array([a * len(BASE) + BASE.index(k) for a in range(len(self.axes))
                        for k in MODULATED], dtype=np.int64)
        shape = np.shape(x)
        n_b = self.n_base
        flat = np.ascontiguousarray(np.reshape(base, (-1, shape[-1], n_b)), dtype=np.float64)
        xs = np.ascontiguousarray(np.reshape(x, (-1, shape[-1])), dtype=np.float64)
        ys = np.ascontiguousarray(np.reshape(y, (-1, shape[-1])), dtype=np.float64)
        out = np.empty(xs.shape)
        kx, ky = wavenumber * xs, wavenumber * ys   # the fundamentals, vectorized here
        _combine_kernel(flat, np.cos(kx), np.sin(kx), np.cos(ky), np.sin(ky), waves, idx,
                        np.ascontiguousarray(coefficients, dtype=np.float64), out)
        return out.reshape(shape)


@numba.njit(cache=True, nogil=True)  # the server's other threads run meanwhile
def _combine_kernel(base, cos_x, sin_x, cos_y, sin_y, waves, idx, theta, out):
    """out[t, j] = the design's columns of sample j of task t times theta: the base
    columns, then per wavevector (v, a of every axis) x (cos, sin) and the levitation's
    cos - cos(start), sin - sin(start); the harmonics of k x and k y by recurrence from
    cos, sin of k x and k y."""
    n_t, n, n_b = base.shape
    n_w = waves.shape[0]
    n_mod = idx.shape[0]
    per = 2 * n_mod + 2
    hx, hy = 0, 0
    for w in range(n_w):
        hx = max(hx, abs(waves[w, 0]))
        hy = max(hy, abs(waves[w, 1]))
    ax, ay = np.abs(waves[:, 0]), np.abs(waves[:, 1])
    gx = np.where(waves[:, 0] >= 0, 1.0, -1.0)
    gy = np.where(waves[:, 1] >= 0, 1.0, -1.0)
    cx, sx = np.empty(hx + 1), np.empty(hx + 1)
    cy, sy = np.empty(hy + 1), np.empty(hy + 1)
    trig = np.empty((n_w, 2))
    for t in range(n_t):
        offset = 0.0   # the levitation columns' start values, subtracted from every sample
        for j in range(n):
            total = 0.0
            for b in range(n_b):
                total += base[t, j, b] * theta[b]
            cx[0], sx[0], cy[0], sy[0] = 1.0, 0.0, 1.0, 0.0
            for m in range(1, hx + 1):
                cx[m] = cos_x[t, j] * cx[m - 1] - sin_x[t, j] * sx[m - 1]
                sx[m] = sin_x[t, j] * cx[m - 1] + cos_x[t, j] * sx[m - 1]
            for m in range(1, hy + 1):
                cy[m] = cos_y[t, j] * cy[m - 1] - sin_y[t, j] * sy[m - 1]
                sy[m] = sin_y[t, j] * cy[m - 1] + cos_y[t, j] * sy[m - 1]
            for w in range(n_w):
                c = cx[ax[w]] * cy[ay[w]] - gx[w] * gy[w] * sx[ax[w]] * sy[ay[w]]
                s = gx[w] * sx[ax[w]] * cy[ay[w]] + gy[w] * cx[ax[w]] * sy[ay[w]]
                trig[w, 0], trig[w, 1] = c, s
                col = n_b + per * w
                a_cos = theta[col + 2 * n_mod]
                a_sin = theta[col + 2 * n_mod + 1]
                for i in range(n_mod):
                    value = base[t, j, idx[i]]
                    a_cos += value * theta[col + i]
                    a_sin += value * theta[col + n_mod + i]
                total += a_cos * c + a_sin * s
            if j == 0:
                for w in range(n_w):
                    col = n_b + per * w
                    offset += theta[col + 2 * n_mod] * trig[w, 0] + \
                        theta[col + 2 * n_mod + 1] * trig[w, 1]
            out[t, j] = total - offset
