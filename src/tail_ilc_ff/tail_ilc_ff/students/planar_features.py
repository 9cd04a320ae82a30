"""What the feedforward of a planar stage is made of, as signals of the references.

Whatever position- and velocity-dependent wrench the stage adds to the commanded one,
the ILC's correction of axis i on top of mass feedforward is, to first order in it,

    f_i = sum_b B_b(t) c_ib                (LTI: mass error, damping, compliance, the
                                            other axis through the modes; drag)
        + sum_b m_b(t) g_ib(q(t))          (the commanded force, modulated where the
                                            mover is)
        + h_i(q(t)) - h_i(q(0))            (a static force field: the levitation force
                                            leaking into x, y, a cable slab's pull; the
                                            integrator holds what it was at the start)
                                            whose waves' amplitudes may change linearly
                                            over the stroke (E(q) times a force that
                                            does: the slab's pull through the lattice)
        + sum_b d_b(t) (l_ib . q~(t))      (dynamics that change over the stroke)

and, beside the fields' bases, their low-order part: the monomials p of q~ of degree 1
and 2 times the accelerations, and p(q~) - p(q~(0)) for the static field (a cable slab
pulls linearly with the position).

with B_b the velocity, acceleration, jerk, snap and smooth signs tanh(v / v_s) of the
velocity (a drag that turns with the motion) of every planar axis, m_b the velocity and
acceleration, d_b the jerk and snap, all advanced by the (d + 1/2) samples of delay and
hold and passed through the expert's robustness filter Q, q the reference positions d
samples ahead and q~ the same, centred and scaled on the training positions. The fields
g and h are sums over a basis of the position (``FieldDesign``): cos and sin of k . q
for wavevectors k found in the data (wave_search.py) and cubic B-splines over the
stroke (spline_field.py). Nothing here knows the plant.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, replace

import numpy as np

from tail_ilc_core.recursive_q import RecursiveQ
from tail_ilc_core.signals import advance, shift_ahead
from tail_ilc_core.trajectory import DERIVATIVES as ALL_DERIVATIVES
from tail_ilc_core.trajectory import PLANAR_AXES
from tail_ilc_ff.students.fused_combine import combine_task
from tail_ilc_ff.students.spline_field import SplineGrid

DERIVATIVES = ALL_DERIVATIVES[1:]   # velocity..snap: what Q filters
DRAG_SPEEDS = (0.001, 0.003, 0.01, 0.03)   # [m/s] v_s of the smooth signs tanh(v / v_s):
#   log-spaced over the speeds a drag turns round at; least squares mixes them
PER_AXIS = len(DERIVATIVES) + len(DRAG_SPEEDS)
MODULATED = ("velocity", "acceleration")   # what the wave fields multiply
SPLINE_MODULATED = ("acceleration",)        # what the smooth fields multiply
DYNAMIC = ("jerk", "snap")                  # what the position (linearly) multiplies
MONOMIALS = ((1, 0), (0, 1), (2, 0), (1, 1), (0, 2))   # p(q~) = x~^a y~^b
STATIC_SLOPES = ((0, 0), (1, 0), (0, 1))   # the static waves' amplitudes: 1, x~, y~
_MONOMIAL_POWERS = np.array(MONOMIALS, dtype=np.int64)


@dataclass(frozen=True)
class FeatureSettings:
    sample_time: float            # [s]
    delay_samples: int            # computation delay d [samples]
    q_cutoff_hz: float            # the expert's Q
    q_order: int
    q_pad_samples: int = 1024     # samples Q holds a signal's end values (its transient: ~100)

    @classmethod
    def from_spec(cls, spec: dict) -> FeatureSettings:
        """From a student's spec (checked by ``student_api.FEATURES``)."""
        return cls(float(spec["sample_time"]), int(spec["delay_samples"]),
                   float(spec["q_cutoff_hz"]), int(spec["q_order"]),
                   int(spec["q_pad_samples"]))


def cos_sin(phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of a phase [rad] in float32 of the phase reduced to [-pi, pi) (0.1
    ppm of a period: numpy's float32 cos and sin are vectorized, its float64 ones on large
    arguments some 30x slower)."""
    reduced = (phase - 2 * np.pi * np.round(phase / (2 * np.pi))).astype(np.float32)
    return np.cos(reduced), np.sin(reduced)


def channel(axis_index: int, name: str) -> int:
    """The base channel of a derivative of a planar axis."""
    return axis_index * PER_AXIS + DERIVATIVES.index(name)


class PlanarFeatures:
    """The filtered signals of references of every planar axis.

    The signals of the last references are kept (``_last``) while those references live:
    the models of x and y of one request filter the same references once, and a server
    at rest keeps no request's signals (weak references: 12 MB at 200 000 samples)."""

    _last: tuple = ((), None)

    def __init__(self, settings: FeatureSettings, axes: tuple[str, ...] = PLANAR_AXES):
        self.settings, self.axes = settings, tuple(axes)
        self.Q = RecursiveQ(settings.q_cutoff_hz, settings.q_order, settings.sample_time,
                            settings.q_pad_samples)

    @property
    def n_base(self) -> int:
        return PER_AXIS * len(self.axes)

    def base_names(self) -> list[str]:
        return [name for a in self.axes for name in
                [f"{k}_{a}" for k in DERIVATIVES] + [f"drag{s * 1e3:g}mm/s_{a}"
                                                     for s in DRAG_SPEEDS]]

    def signals(self, refs: dict[str, dict[str, np.ndarray]], chunk: int = 32
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(base (n_t, n, n_base) Q-filtered and advanced, x and y (n_t, n) d samples
        ahead) of references {axis: {position..snap: (n_t, n)}}, ``chunk`` tasks at a
        time. Q runs by recursion (recursive_q.py: O(n), the same response as the
        expert's FFT Q to 1e-14); ``base`` holds float32 (its rounding, 1e-7 of a channel,
        is far below what the coefficients it meets make of it: they are corrections,
        mass feedforward is exact) and is a view on channel-major memory (each channel
        of a task contiguous)."""
        s = self.settings
        arrays = tuple(refs[a][k] for a in self.axes for k in ("position", *DERIVATIVES))
        key, cached = PlanarFeatures._last
        if cached is not None and key[0] == (s, self.axes, chunk) and len(key[1]) == len(
                arrays) and all(a() is b for a, b in zip(key[1], arrays, strict=True)):
            return cached
        sig = {a: {k: np.atleast_2d(refs[a][k]) for k in ("position", *DERIVATIVES)}
               for a in self.axes}
        n_t, n = sig[self.axes[0]]["position"].shape
        base = np.zeros((n_t, self.n_base, n), dtype=np.float32)
        for i in range(0, n_t, chunk):
            rows = []
            for axis in self.axes:
                adv = advance({k: sig[axis][k][i:i + chunk] for k in DERIVATIVES},
                              s.sample_time, s.delay_samples)
                rows += [adv[k] for k in DERIVATIVES]
                v32 = adv["velocity"].astype(np.float32)   # (float32: vectorized tanh)
                rows += [np.tanh(v32 / np.float32(v)) for v in DRAG_SPEEDS]
            moving = [c for c, row in enumerate(rows) if np.any(row)]
            if not moving:
                continue
            m = rows[0].shape[0]
            stacked = np.stack([rows[c] for c in moving], axis=1)       # (m, moving, n)
            filtered = self.Q(stacked.reshape(-1, n)).reshape(m, len(moving), n)
            base[i:i + m, moving] = filtered
        base = np.moveaxis(base, 1, -1)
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


@dataclass(frozen=True)
class FieldDesign:
    """The columns of the feedforward of one axis: the base channels; the jerk and snap
    of every axis times q~ (x and y); the monomials p(q~) times the acceleration of every
    axis, and p(q~) - p(q~(0)); per wavevector k_w, m_b cos, m_b sin for every
    modulated signal and, for the static field, a cos - a(start) cos(start) and
    a sin - a(start) sin(start) for a = 1, and with ``sloped`` also for a = x~, y~
    (``STATIC_SLOPES``: a wave whose amplitude changes over the stroke; the search and
    refinement of the wavevectors go without, a slope being a wavevector's change to
    first order); per spline node, phi_k
    times the acceleration of every axis and phi_k - phi_k(start). Dense columns first
    (base, dynamics, waves), the spline's last (sparse: 16 nodes a sample)."""

    n_base: int
    n_axes: int
    waves: np.ndarray          # (W, 2) wavevectors k_x, k_y [rad/m]
    grid: SplineGrid | None
    center: tuple[float, float]   # q~ = (q - center) / scale
    scale: float                  # [m]
    sloped: bool = False          # the static waves' amplitudes change linearly

    @property
    def n_dynamic(self) -> int:
        """The dynamics' and the monomials' columns."""
        return (2 * len(DYNAMIC) + len(MONOMIALS) * len(SPLINE_MODULATED)) * self.n_axes + len(
            MONOMIALS)

    @property
    def per_wave(self) -> int:
        return 2 * len(MODULATED) * self.n_axes + 2 * self.n_slopes

    @property
    def n_slopes(self) -> int:
        return len(STATIC_SLOPES) if self.sloped else 1

    @property
    def per_node(self) -> int:
        return len(SPLINE_MODULATED) * self.n_axes + 1

    @property
    def n_dense(self) -> int:
        return self.n_base + self.n_dynamic + self.per_wave * len(self.waves)

    @property
    def n_sparse(self) -> int:
        return self.per_node * self.grid.n_nodes if self.grid is not None else 0

    @property
    def n_columns(self) -> int:
        return self.n_dense + self.n_sparse

    def with_waves(self, waves) -> FieldDesign:
        return replace(self, waves=np.asarray(waves, dtype=float).reshape(-1, 2))

    def with_grid(self, grid: SplineGrid | None) -> FieldDesign:
        return replace(self, grid=grid)

    def with_slopes(self, sloped: bool = True) -> FieldDesign:
        return replace(self, sloped=sloped)

    def wave_columns(self, w: int) -> np.ndarray:
        start = self.n_base + self.n_dynamic + self.per_wave * w
        return np.arange(start, start + self.per_wave)

    def _index(self, names) -> np.ndarray:
        return np.array([a * PER_AXIS + DERIVATIVES.index(k) for a in range(self.n_axes)
                         for k in names], dtype=np.int64)

    def _centred(self, x, y, x0, y0) -> tuple[np.ndarray, ...]:
        """q~ and q~(start): (x~, y~, x~0, y~0)."""
        c, h = self.center, self.scale
        return (x - c[0]) / h, (y - c[1]) / h, (x0 - c[0]) / h, (y0 - c[1]) / h

    def _low_order(self, base, x, y, x0, y0) -> list[np.ndarray]:
        """The dynamics' and the monomials' columns (rows, n_dynamic), in blocks."""
        dyn = base[:, self._index(DYNAMIC)]
        acc = base[:, self._index(SPLINE_MODULATED)]
        qx, qy, q0x, q0y = self._centred(x, y, x0, y0)
        mono = np.stack([qx**a * qy**b for a, b in MONOMIALS], axis=1)
        mono0 = np.stack([q0x**a * q0y**b for a, b in MONOMIALS], axis=1)
        return [dyn * qx[:, None], dyn * qy[:, None],
                (acc[:, :, None] * mono[:, None, :]).reshape(len(x), -1), mono - mono0]

    def dense(self, base: np.ndarray, x: np.ndarray, y: np.ndarray, x0: np.ndarray,
              y0: np.ndarray) -> np.ndarray:
        """The dense columns (rows, n_dense) of rows: base (rows, n_base), positions and
        the task's start positions (rows,) each."""
        rows = base.shape[0]
        out = np.empty((rows, self.n_dense))
        out[:, :self.n_base] = base
        col = self.n_base
        for block in self._low_order(base, x, y, x0, y0):
            out[:, col:col + block.shape[1]] = block
            col += block.shape[1]
        if len(self.waves):
            mod = base[:, self._index(MODULATED)]
            n_mod = mod.shape[1]
            phase = x[:, None] * self.waves[:, 0] + y[:, None] * self.waves[:, 1]
            phase0 = x0[:, None] * self.waves[:, 0] + y0[:, None] * self.waves[:, 1]
            c, s = cos_sin(phase)
            c0, s0 = cos_sin(phase0)
            block = out[:, col:].reshape(rows, len(self.waves), self.per_wave)
            block[:, :, :n_mod] = mod[:, None, :] * c[:, :, None]
            block[:, :, n_mod:2 * n_mod] = mod[:, None, :] * s[:, :, None]
            for j, (a, a0) in enumerate(self._slopes(x, y, x0, y0)):
                block[:, :, 2 * n_mod + 2 * j] = a[:, None] * c - a0[:, None] * c0
                block[:, :, 2 * n_mod + 2 * j + 1] = a[:, None] * s - a0[:, None] * s0
        return out

    def _slopes(self, x, y, x0, y0) -> list[tuple[np.ndarray, np.ndarray]]:
        """The static waves' amplitude functions at q and at the start: 1, x~, y~."""
        qx, qy, q0x, q0y = self._centred(x, y, x0, y0)
        return [(qx**a * qy**b, q0x**a * q0y**b) for a, b in STATIC_SLOPES[:self.n_slopes]]

    def wave_jacobian(self, base: np.ndarray, x: np.ndarray, y: np.ndarray, x0: np.ndarray,
                      y0: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """d(X theta)/d(k_x, k_y) of every wave, (rows, 2 W): what Gauss-Newton on the
        wavevectors needs (d cos(k.q) / dk = -sin(k.q) q, d sin(k.q) / dk = cos(k.q) q)."""
        n_w = len(self.waves)
        out = np.empty((len(x), 2 * n_w))
        if not n_w:
            return out
        mod = base[:, self._index(MODULATED)]
        n_mod = mod.shape[1]
        c, s = cos_sin(x[:, None] * self.waves[:, 0] + y[:, None] * self.waves[:, 1])
        c0, s0 = cos_sin(x0[:, None] * self.waves[:, 0] + y0[:, None] * self.waves[:, 1])
        th = theta[self.n_base + self.n_dynamic:self.n_dense].reshape(n_w, self.per_wave)
        a_c = mod @ th[:, :n_mod].T                             # (rows, W)
        a_s = mod @ th[:, n_mod:2 * n_mod].T
        a0_c, a0_s = np.zeros_like(a_c), np.zeros_like(a_s)     # the start's part
        for j, (a, a0) in enumerate(self._slopes(x, y, x0, y0)):
            a_c += a[:, None] * th[:, 2 * n_mod + 2 * j]
            a_s += a[:, None] * th[:, 2 * n_mod + 2 * j + 1]
            a0_c += a0[:, None] * th[:, 2 * n_mod + 2 * j]
            a0_s += a0[:, None] * th[:, 2 * n_mod + 2 * j + 1]
        d = a_s * c - a_c * s                                   # d/dphase at q
        d0 = a0_c * s0 - a0_s * c0
        out[:, 0::2] = d * x[:, None] + d0 * x0[:, None]
        out[:, 1::2] = d * y[:, None] + d0 * y0[:, None]
        return out

    def sparse(self, base: np.ndarray, x: np.ndarray, y: np.ndarray, x0: np.ndarray,
               y0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The spline columns of rows as (column (rows, E), value (rows, E)), indices
        counted from the first spline column (n_dense); E = 16 per signal + 32 static."""
        idx, val = self.grid.sparse(x, y)
        idx0, val0 = self.grid.sparse(x0, y0)
        mod = base[:, self._index(SPLINE_MODULATED)]
        per = self.per_node
        cols = [idx * per + m for m in range(mod.shape[1])]
        vals = [val * mod[:, m:m + 1] for m in range(mod.shape[1])]
        cols += [idx * per + per - 1, idx0 * per + per - 1]
        vals += [val, -val0]
        return np.concatenate(cols, axis=1), np.concatenate(vals, axis=1)

    def combine(self, base: np.ndarray, x: np.ndarray, y: np.ndarray,
                theta: np.ndarray) -> np.ndarray:
        """The columns of every sample of tasks (n_t, n) contracted with ``theta`` [N],
        the start being each task's first sample, without building the columns
        (fused_combine.py)."""
        n_t, n = x.shape
        out = np.empty((n_t, n))
        wave0 = self.n_base + self.n_dynamic
        n_mod, n_dyn, n_acc = 2 * self.n_axes, len(DYNAMIC) * self.n_axes, self.n_axes
        th_dyn = np.asarray(theta[self.n_base:wave0], dtype=float)
        lin = np.ascontiguousarray(th_dyn[:2 * n_dyn].reshape(2, n_dyn))
        th_acc = np.ascontiguousarray(
            th_dyn[2 * n_dyn:2 * n_dyn + n_acc * len(MONOMIALS)].reshape(n_acc, -1))
        th_static = np.ascontiguousarray(th_dyn[2 * n_dyn + n_acc * len(MONOMIALS):])
        n_w = len(self.waves)
        th = np.asarray(theta[wave0:self.n_dense], dtype=float).reshape(n_w, self.per_wave)
        static = np.zeros((len(STATIC_SLOPES), n_w, 2))           # (1, x~, y~; W; cos, sin)
        static[:self.n_slopes] = th[:, 2 * n_mod:].reshape(n_w, self.n_slopes, 2).swapaxes(0, 1)
        Wc = np.ascontiguousarray(np.vstack([th[:, :n_mod].T, static[:, :, 0]]),
                                  dtype=np.float32)            # (mod + 3, W)
        Ws = np.ascontiguousarray(np.vstack([th[:, n_mod:2 * n_mod].T, static[:, :, 1]]),
                                  dtype=np.float32)
        grid = (np.array(self.grid.spec(), dtype=float) if self.grid is not None
                else np.zeros(0))
        theta_sp = np.ascontiguousarray(theta[self.n_dense:], dtype=float)
        args = (float(self.center[0]), float(self.center[1]), float(self.scale),
                np.ascontiguousarray(theta[:self.n_base], dtype=float),
                self._index(DYNAMIC), lin, self._index(SPLINE_MODULATED), th_acc, th_static,
                _MONOMIAL_POWERS, self._index(MODULATED),
                np.ascontiguousarray(self.waves, dtype=float).reshape(-1, 2), Wc, Ws, grid,
                theta_sp, self.per_node)
        for t in range(n_t):
            bt = base[t].T                     # (n_base, n), rows contiguous (Q's output)
            if bt.dtype != np.float32 or not bt.flags.c_contiguous:
                bt = np.ascontiguousarray(bt, dtype=np.float32)
            combine_task(bt, np.ascontiguousarray(x[t], dtype=float),
                         np.ascontiguousarray(y[t], dtype=float), *args, out[t])
        return out

    def spec(self) -> dict:
        return {"waves": self.waves.tolist(),
                "grid": self.grid.spec() if self.grid is not None else None,
                "center": list(self.center), "scale": self.scale, "sloped": self.sloped}

