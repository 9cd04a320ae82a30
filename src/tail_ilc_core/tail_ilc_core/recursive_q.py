"""The robustness filter Q by recursion: forward-backward Butterworth, O(n) per signal.

    Q(e^{jw}) = |B(e^{jw})|^2 = 1 / (1 + (tan(w Ts/2) / tan(w_c Ts/2))^2N)

is signals.q_magnitude, the response signals.q_filter applies on an FFT grid: B the
order-N digital (bilinear) Butterworth lowpass, run forward and then backward. Each
signal is taken as held at its edge values before and after it (as q_filter pads it):
the forward pass starts in B's steady state for the first value and runs on over
``pad`` samples of the last; the backward pass starts in the steady state for where
the forward pass ended. What differs from the FFT is B's transient after ``pad``
samples (its slowest pole decays by e^-1 in ~12 samples at 300 Hz and 8.33 kHz: below
1e-30 after 1024) and rounding. Many signals are filtered at once, the rows side by
side in the inner loop (the recursions are latency-bound; rows hide the latency).
"""
from __future__ import annotations

import math

import numba
import numpy as np


def butterworth_sections(order: int, cutoff_hz: float, sample_time: float) -> np.ndarray:
    """B's second-order sections (S, 6) [b0 b1 b2 1 a1 a2]: the analog Butterworth
    poles s_k = w_a e^{j pi (2k + N + 1) / 2N}, w_a = (2 / Ts) tan(pi f_c Ts) prewarped,
    mapped by z = (1 + s Ts/2) / (1 - s Ts/2); zeros at z = -1, unit gain at DC."""
    w_a = 2.0 / sample_time * math.tan(math.pi * cutoff_hz * sample_time)
    k = np.arange(order)
    s = w_a * np.exp(1j * np.pi * (2 * k + order + 1) / (2 * order))
    z = (1 + s * sample_time / 2) / (1 - s * sample_time / 2)
    upper = sorted((p for p in z if p.imag > 1e-12), key=lambda p: abs(p.imag))
    real = [p.real for p in z if abs(p.imag) <= 1e-12]
    sections = []
    for p in upper:                     # a conjugate pair: (z - p)(z - p*)
        a1, a2 = -2.0 * p.real, abs(p) ** 2
        g = (1 + a1 + a2) / 4.0         # (1 + z^-1)^2 / 4 at z = 1 is 1
        sections.append([g, 2 * g, g, 1.0, a1, a2])
    for p in real:                      # a real pole (odd N): (1 + z^-1) / 2 (1 - p z^-1)
        g = (1 - p) / 2.0
        sections.append([g, g, 0.0, 1.0, -p, 0.0])
    return np.array(sections, dtype=float)


def steady_states(sos: np.ndarray) -> np.ndarray:
    """The direct-form-II-transposed states (S, 2) of the cascade at rest under a unit
    input: section s sees the DC gains of those before it (each 1 here)."""
    out = np.empty((len(sos), 2))
    u = 1.0
    for i, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        y = u * (b0 + b1 + b2) / (1 + a1 + a2)
        z1 = b2 * u - a2 * y
        out[i] = (b1 * u - a1 * y + z1, z1)
        u = y
    return out


class RecursiveQ:
    """Q = |B|^2 on rows of signals, by forward-backward recursion of B's sections."""

    def __init__(self, cutoff_hz: float, order: int, sample_time: float, pad: int = 1024):
        if not 0.0 < cutoff_hz < 0.5 / sample_time:
            raise ValueError(f"cutoff_hz: {cutoff_hz} Hz, outside (0, {0.5 / sample_time}) Hz")
        self.sos = butterworth_sections(int(order), cutoff_hz, sample_time)
        self.zi = steady_states(self.sos)
        self.pad = int(pad)

    def __call__(self, rows: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Q applied along the last axis of ``rows`` (R, n) [float32 or float64], into
        ``out`` (R, n) (new, float64, when None)."""
        rows = np.asarray(rows)
        if rows.ndim != 2:
            raise ValueError(f"rows: shape {rows.shape}, want (R, n)")
        if out is None:
            out = np.empty(rows.shape)
        if rows.size:
            _filtfilt_held(rows, self.sos, self.zi, self.pad, out)
        return out


@numba.njit(cache=True, nogil=True)
def _filtfilt_held(x, sos, zi, pad, out):
    """Forward-backward direct-form-II-transposed sections over rows x (R, n) held at
    their edge values, ``pad`` samples after the end for the forward pass; each section
    a pass over a sample-major copy, the rows side by side (vectorized)."""
    n_rows, n = x.shape
    n_sec = sos.shape[0]
    m = n + pad
    buf = np.empty((m, n_rows))
    for k in range(n):
        for r in range(n_rows):
            buf[k, r] = x[r, k]
    for k in range(n, m):
        for r in range(n_rows):
            buf[k, r] = x[r, n - 1]
    z0 = np.empty(n_rows)
    z1 = np.empty(n_rows)
    for direction in range(2):
        first = 0 if direction == 0 else m - 1
        step = 1 if direction == 0 else -1
        start = buf[first].copy()      # the held value the whole cascade starts from
        for s in range(n_sec):
            b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
            for r in range(n_rows):    # (zi holds the gains of the sections before s)
                z0[r] = zi[s, 0] * start[r]
                z1[r] = zi[s, 1] * start[r]
            k = first
            for _ in range(m):
                row = buf[k]
                for r in range(n_rows):
                    v = row[r]
                    y = b0 * v + z0[r]
                    z0[r] = b1 * v - a1 * y + z1[r]
                    z1[r] = b2 * v - a2 * y
                    row[r] = y
                k += step
    for k in range(n):
        for r in range(n_rows):
            out[r, k] = buf[k, r]
