"""The position-dependent wrench error of a moving-magnet planar actuator.

The commutation (the wrench-to-current decoupling) is computed from a nominal model of
the magnet array, so the wrench the coils actually exert differs from the commanded one
by a matrix that depends on where the mover is (Rovers et al. and "On improved
commutation for moving-magnet planar actuators", TU/e; Ou, Hu, Zhu, Zhang, IEEE/ASME
Trans. Mechatronics 28 (2023) 781-791):

    w_true = (I + E(x, y)) w_cmd,
    E_ij(x, y) = sum over the terms t of entry (i, j):
                 a_t cos(2 pi (n_x,t x + n_y,t y) / tau + phi_t),

with tau the magnet pitch and (n_x, n_y) integers: a Halbach array rotated 45 degrees
has its fundamentals in (x + y) and (x - y), (1, 1) and (1, -1), and harmonics at odd
multiples. Each lattice of terms sits in a frame of its own (``TermLattice``): the
magnet array's is offset by o and rotated by theta against the frame the commutation
assumes (``array_offset``, ``array_rotation``), so its terms are evaluated at
q_a = R(-theta) (q - o), and their wavevectors run in directions of no integer lattice
of x and y; the coils' commutation error (coil_array.py) is a second lattice, of the
coil pitch, in the stator's frame. The commanded wrench w_cmd includes the levitation
force m g in z, which acts all the time: a z-to-x or z-to-y entry is a
position-dependent force on the mover even at constant velocity. Amplitudes are
dimensionless, in m for a force-to-torque entry and in 1/m for a torque-to-force one.

The parameter ``wrench_error_terms`` is a flat list of 6 numbers per term:
``[out_dof, in_dof, n_x, n_y, amplitude, phase, ...]`` (DOF 0..5 = x y z rx ry rz,
phase in rad); ``commutation_eps`` is the shorthand for the two terms
(x, x, 1, 0, eps, 0) and (y, y, 0, 1, eps, 0) of an array aligned with x and y.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tail_ilc_core.trajectory import AXES

STANDARD_GRAVITY = 9.80665    # [m/s^2]
TERM_FIELDS = ("out_dof", "in_dof", "n_x", "n_y", "amplitude", "phase")
MAX_HARMONIC = 50             # |n_x|, |n_y| at most this
MAX_TOTAL_AMPLITUDE = 0.2     # sum of |amplitude| over every term (commutation_eps included)


@dataclass(frozen=True)
class WrenchErrorTerm:
    """One term a cos(2 pi (n_x x + n_y y) / tau + phi) of entry (out_dof, in_dof) of E."""

    out_dof: int
    in_dof: int
    n_x: int
    n_y: int
    amplitude: float
    phase: float      # [rad]

    def label(self) -> str:
        return (f"{AXES[self.out_dof]}<-{AXES[self.in_dof]} ({self.n_x}, {self.n_y}) "
                f"{self.amplitude:g} at {self.phase:g} rad")


def parse_terms(flat, name: str = "wrench_error_terms") -> tuple[WrenchErrorTerm, ...]:
    """The terms of a flat list of 6 numbers per term; ValueError naming the term and the
    field (indices and harmonics must be whole numbers, every value finite)."""
    values = list(flat)
    if len(values) % len(TERM_FIELDS):
        raise ValueError(f"parameter {name}: {len(values)} numbers, must be 6 "
                         "per term (out_dof, in_dof, n_x, n_y, amplitude, phase)")
    terms = []
    for t in range(len(values) // 6):
        row = values[6 * t:6 * t + 6]
        where = f"parameter {name}, term {t} {row}"
        for name, v in zip(TERM_FIELDS, row, strict=True):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{where}: {name} = {v!r} must be a finite number")
        out_dof, in_dof, n_x, n_y, amplitude, phase = row
        for name, v, lo, hi in (("out_dof", out_dof, 0, 5), ("in_dof", in_dof, 0, 5),
                                ("n_x", n_x, -MAX_HARMONIC, MAX_HARMONIC),
                                ("n_y", n_y, -MAX_HARMONIC, MAX_HARMONIC)):
            if v != int(v) or not lo <= v <= hi:
                raise ValueError(f"{where}: {name} = {v!r} must be a whole number in "
                                 f"{lo}..{hi}")
        terms.append(WrenchErrorTerm(int(out_dof), int(in_dof), int(n_x), int(n_y),
                                     float(amplitude), float(phase)))
    return tuple(terms)


def commutation_terms(eps: float) -> tuple[WrenchErrorTerm, ...]:
    """The shorthand ``commutation_eps``: force gains 1 + eps cos(2 pi x / tau) on Fx and
    1 + eps cos(2 pi y / tau) on Fy (no term when eps is 0)."""
    if eps == 0:
        return ()
    return (WrenchErrorTerm(0, 0, 1, 0, float(eps), 0.0),
            WrenchErrorTerm(1, 1, 0, 1, float(eps), 0.0))


def check_total_amplitude(terms: tuple[WrenchErrorTerm, ...],
                          name: str = "wrench_error_terms") -> None:
    total = sum(abs(t.amplitude) for t in terms)
    if not total <= MAX_TOTAL_AMPLITUDE:
        extra = " (with commutation_eps' two terms)" if name == "wrench_error_terms" else ""
        raise ValueError(f"parameter {name}: the amplitudes{extra} sum to {total:.4g}, "
                         f"must be <= {MAX_TOTAL_AMPLITUDE} (I + E must stay near I)")


@dataclass(frozen=True)
class TermLattice:
    """Terms of E on one lattice: its pitch and the frame it sits in (rotated by
    ``rotation`` [rad] and offset by ``offset`` [m] from the stator's x, y)."""

    terms: tuple[WrenchErrorTerm, ...]
    pitch: float                        # [m]
    rotation: float = 0.0               # [rad]
    offset: tuple[float, float] = (0.0, 0.0)

    def wave(self, term: WrenchErrorTerm) -> tuple[float, float, float]:
        """(k_x, k_y [rad/m], phase at the origin [rad]) of a term's cos in stator
        coordinates: k (n_x x_a + n_y y_a) with q_a = R(-theta) (q - o)."""
        k = 2 * np.pi / self.pitch
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        kx = k * (term.n_x * c - term.n_y * s)
        ky = k * (term.n_x * s + term.n_y * c)
        return kx, ky, -(kx * self.offset[0] + ky * self.offset[1])


def wrench_error_matrix(lattices, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """E(x, y) of the terms of every ``TermLattice``, shape (6, 6) + x.shape, for
    positions x, y [m] (broadcast together)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    out = np.zeros((6, 6) + x.shape)
    for lattice in lattices:
        for t in lattice.terms:
            kx, ky, phase0 = lattice.wave(t)
            out[t.out_dof, t.in_dof] += t.amplitude * np.cos(kx * x + ky * y + phase0
                                                             + t.phase)
    return out


@dataclass(frozen=True)
class KernelTerms:
    """The terms as arrays for the trial kernel. Per sample the kernel evaluates cos and
    sin of each lattice's two fundamental phases phi_1 = k_1.q + p_1 and phi_2 (the
    waves (1, 0) and (0, 1) of its frame) and every other wave n_x phi_1 + n_y phi_2 of
    it by the angle-addition recurrences (four trigonometric calls per lattice, not two
    per wave); each term is a cos(phi) cos(wave) - a sin(phi) sin(wave), its wave's
    n_x >= 0 (a term of -n is the same term with -phi)."""

    fundamentals: np.ndarray   # (L, 2, 3): per lattice (k_x, k_y [rad/m], p_0 [rad]) of
                               # its waves (1, 0) and (0, 1)
    max_harmonic: np.ndarray   # int64 (L, 2): the largest n_x and |n_y| of its waves
    wave_lattice: np.ndarray   # int64 (W,) the unique waves: their lattice, n_x >= 0, n_y
    wave_nx: np.ndarray
    wave_ny: np.ndarray
    wave: np.ndarray           # int64 (T,) per term: its wave
    out_dof: np.ndarray        # int64 (T,)
    in_dof: np.ndarray         # int64 (T,)
    a_cos: np.ndarray          # (T,) a cos(phi)
    a_sin: np.ndarray          # (T,) a sin(phi)

    @classmethod
    def of(cls, lattices) -> KernelTerms:
        rows = []
        for index, lattice in enumerate(lattices):
            for t in lattice.terms:
                if not t.amplitude:
                    continue
                nx, ny, phase = t.n_x, t.n_y, t.phase
                if (nx, ny) < (0, 0):
                    nx, ny, phase = -nx, -ny, -phase
                rows.append(((index, nx, ny), t, phase))
        waves = sorted({w for w, _, _ in rows})
        at = {w: i for i, w in enumerate(waves)}
        fundamentals = np.array([[lattice.wave(WrenchErrorTerm(0, 0, 1, 0, 1.0, 0.0)),
                                  lattice.wave(WrenchErrorTerm(0, 0, 0, 1, 1.0, 0.0))]
                                 for lattice in lattices], dtype=float).reshape(-1, 2, 3)
        top = np.zeros((len(lattices), 2), dtype=np.int64)
        for lat, nx, ny in waves:
            top[lat] = np.maximum(top[lat], (nx, abs(ny)))
        ints = lambda v: np.array(v, dtype=np.int64)  # noqa: E731
        return cls(fundamentals, top, ints([w[0] for w in waves]), ints([w[1] for w in waves]),
                   ints([w[2] for w in waves]), ints([at[w] for w, _, _ in rows]),
                   ints([t.out_dof for _, t, _ in rows]), ints([t.in_dof for _, t, _ in rows]),
                   np.array([t.amplitude * math.cos(ph) for _, t, ph in rows], dtype=float),
                   np.array([t.amplitude * math.sin(ph) for _, t, ph in rows], dtype=float))

    def arrays(self) -> tuple:
        return (self.fundamentals, self.max_harmonic, self.wave_lattice, self.wave_nx,
                self.wave_ny, self.wave, self.out_dof, self.in_dof, self.a_cos, self.a_sin)
