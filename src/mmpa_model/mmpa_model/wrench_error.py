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
multiples. The commanded wrench w_cmd includes the levitation force m g in z, which acts
all the time: a z-to-x or z-to-y entry is a position-dependent force on the mover even
at constant velocity. Amplitudes are dimensionless, in m for a force-to-torque entry
and in 1/m for a torque-to-force one.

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


def parse_terms(flat) -> tuple[WrenchErrorTerm, ...]:
    """The terms of a flat list of 6 numbers per term; ValueError naming the term and the
    field (indices and harmonics must be whole numbers, every value finite)."""
    values = list(flat)
    if len(values) % len(TERM_FIELDS):
        raise ValueError(f"parameter wrench_error_terms: {len(values)} numbers, must be 6 "
                         "per term (out_dof, in_dof, n_x, n_y, amplitude, phase)")
    terms = []
    for t in range(len(values) // 6):
        row = values[6 * t:6 * t + 6]
        where = f"parameter wrench_error_terms, term {t} {row}"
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


def check_total_amplitude(terms: tuple[WrenchErrorTerm, ...]) -> None:
    total = sum(abs(t.amplitude) for t in terms)
    if not total <= MAX_TOTAL_AMPLITUDE:
        raise ValueError(f"parameter wrench_error_terms: the amplitudes (with "
                         f"commutation_eps' two terms) sum to {total:.4g}, must be <= "
                         f"{MAX_TOTAL_AMPLITUDE} (I + E must stay near I)")


def wrench_error_matrix(terms, magnet_pitch: float, x: np.ndarray, y: np.ndarray
                        ) -> np.ndarray:
    """E(x, y), shape (6, 6) + x.shape, for positions x, y [m] (broadcast together)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    out = np.zeros((6, 6) + x.shape)
    k = 2 * np.pi / magnet_pitch
    for t in terms:
        out[t.out_dof, t.in_dof] += t.amplitude * np.cos(k * (t.n_x * x + t.n_y * y) + t.phase)
    return out


@dataclass(frozen=True)
class KernelTerms:
    """The terms as arrays for the trial kernel. Terms that share a wavevector share
    one cos and one sin per sample: with the unique wavevectors (k_x, k_y) [rad/m] and
    per term its wavevector's index and a cos(phi), a sin(phi), the kernel evaluates
    a cos(k.q + phi) = a cos(phi) cos(k.q) - a sin(phi) sin(k.q)."""

    kx: np.ndarray         # (W,) unique wavevectors [rad/m]
    ky: np.ndarray
    wave: np.ndarray       # int64 (T,) index into kx, ky
    out_dof: np.ndarray    # int64 (T,)
    in_dof: np.ndarray     # int64 (T,)
    a_cos: np.ndarray      # (T,) a cos(phi)
    a_sin: np.ndarray      # (T,) a sin(phi)

    @classmethod
    def of(cls, terms, magnet_pitch: float) -> KernelTerms:
        k = 2 * np.pi / magnet_pitch
        waves = sorted({(t.n_x, t.n_y) for t in terms})
        index = {w: i for i, w in enumerate(waves)}
        return cls(np.array([k * n_x for n_x, _ in waves], dtype=float),
                   np.array([k * n_y for _, n_y in waves], dtype=float),
                   np.array([index[(t.n_x, t.n_y)] for t in terms], dtype=np.int64),
                   np.array([t.out_dof for t in terms], dtype=np.int64),
                   np.array([t.in_dof for t in terms], dtype=np.int64),
                   np.array([t.amplitude * math.cos(t.phase) for t in terms], dtype=float),
                   np.array([t.amplitude * math.sin(t.phase) for t in terms], dtype=float))

    def arrays(self) -> tuple:
        return (self.kx, self.ky, self.wave, self.out_dof, self.in_dof, self.a_cos,
                self.a_sin)
