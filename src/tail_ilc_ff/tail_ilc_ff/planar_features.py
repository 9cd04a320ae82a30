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

from dataclasses import dataclass

import numpy as np

from tail_ilc_common.signals import advance, q_filter, shift_ahead
from tail_ilc_common.trajectory import PLANAR_AXES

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


def phasors(x: np.ndarray, y: np.ndarray, wavenumber: float, waves):
    """(cos, sin) of k (n_x x + n_y y) for each wavevector, from e^{ikx} and e^{iky} and
    their integer powers (two complex exponentials instead of two per wavevector)."""
    waves = list(waves)
    if not waves:
        return []
    ex, ey = np.exp(1j * wavenumber * x), np.exp(1j * wavenumber * y)
    powers_x = _powers(ex, max(abs(w[0]) for w in waves))
    powers_y = _powers(ey, max(abs(w[1]) for w in waves))
    out = []
    for nx, ny in waves:
        px = powers_x[abs(nx)] if nx >= 0 else np.conj(powers_x[-nx])
        py = powers_y[abs(ny)] if ny >= 0 else np.conj(powers_y[-ny])
        z = px * py
        out.append((z.real, z.imag))
    return out


def _powers(z: np.ndarray, n: int) -> list[np.ndarray]:
    """[z^0, z^1, ..., z^n]."""
    out = [np.ones_like(z)]
    for _ in range(n):
        out.append(out[-1] * z)
    return out


class PlanarFeatures:
    """The columns of the feedforward of one axis, for references of every planar axis.

    The signals of the last references are kept (``_last``): the models of x and y of
    one request filter the same references once."""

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
                arrays) and all(a is b for a, b in zip(key[1], arrays, strict=True)):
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
            PlanarFeatures._last = (((s, self.axes, chunk), arrays), (base, x, y))
        return base, x, y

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
        for c, s in phasors(x, y, wavenumber, waves):
            np.multiply(modulated, c, out=out[col:col + n_mod])
            np.multiply(modulated, s, out=out[col + n_mod:col + 2 * n_mod])
            out[col + 2 * n_mod] = c - c[..., :1]
            out[col + 2 * n_mod + 1] = s - s[..., :1]
            col += self.per_wave()
        return out

    def combine(self, base: np.ndarray, x: np.ndarray, y: np.ndarray, wavenumber: float,
                waves, coefficients: np.ndarray) -> np.ndarray:
        """design(...) contracted with ``coefficients`` (..., n), without building the
        columns: the modulated signals times every wavevector's coefficients in one
        product, then times its cos and sin."""
        waves = list(waves)
        out = base @ coefficients[:self.n_base]
        if not waves:
            return out
        n_mod, per = len(MODULATED) * len(self.axes), self.per_wave()
        idx = [a * len(BASE) + BASE.index(k) for a in range(len(self.axes)) for k in MODULATED]
        theta = coefficients[self.n_base:].reshape(len(waves), per)       # per wavevector
        mixed = base[..., idx] @ np.concatenate([theta[:, :n_mod].T, theta[:, n_mod:2 * n_mod].T],
                                                axis=1)                    # (..., n, 2W)
        z = np.stack([c + 1j * s for c, s in phasors(x, y, wavenumber, waves)])  # (W, ..., n)
        a_cos = np.moveaxis(mixed[..., :len(waves)], -1, 0) + theta[:, 2 * n_mod, None, None]
        a_sin = np.moveaxis(mixed[..., len(waves):], -1, 0) + theta[:, 2 * n_mod + 1, None, None]
        out = out + np.sum(a_cos * z.real + a_sin * z.imag, axis=0)
        start = theta[:, 2 * n_mod, None] * z.real[..., 0] + theta[:, 2 * n_mod + 1, None] * \
            z.imag[..., 0]                                                 # (W, ...)
        return out - start.sum(axis=0)[..., None]
