"""Signal helpers shared by the ILC, mass feedforward and the learned students: the
delay advance of setpoint derivatives and the zero-phase robustness filter Q.

* ``advance``: a setpoint (position..snap) at t + (d + 1/2) Ts, the moment a command
  computed at t acts on the mover (d samples of computation delay, then a zero-order
  hold whose average delay is half a sample). d whole samples by shifting, the half
  sample by the Taylor series of the 4th-order profile (exact inside a constant-snap
  segment). The end is held.
* ``q_magnitude``: |B(e^{jw})|^2 of an order-N digital (bilinear) Butterworth lowpass,
  the zero-phase Q of forward-backward filtering.
* ``ZeroPhaseFilter``: a frequency response (zero-phase like Q, or non-causal like the
  ILC's inverse plant) applied on an FFT grid to signals of any length, padded so
  nothing wraps around.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from math import factorial

import numpy as np
from scipy.fft import irfft, next_fast_len, rfft

from tail_ilc_core.trajectory import DERIVATIVES


def shift_ahead(x: np.ndarray, samples: int) -> np.ndarray:
    """x[k + samples] along the last axis, the last value held at the end."""
    x = np.asarray(x, dtype=float)
    if samples <= 0:
        return x
    out = np.empty_like(x)
    keep = max(x.shape[-1] - samples, 0)
    out[..., :keep] = x[..., samples:samples + keep]
    out[..., keep:] = x[..., -1:]
    return out


def advance(signals: dict[str, np.ndarray], sample_time: float, delay_samples: int
            ) -> dict[str, np.ndarray]:
    """Each derivative present in ``signals`` (position..snap, arrays of equal shape)
    at t + (d + 1/2) Ts: x(t + h) = sum_m x^(m)(t) h^m / m! over the higher derivatives
    given, after shifting every signal d samples ahead."""
    names = [n for n in DERIVATIVES if n in signals]
    shifted = {n: shift_ahead(signals[n], int(delay_samples)) for n in names}
    half = 0.5 * sample_time
    out = {}
    for i, name in enumerate(DERIVATIVES):
        if name not in shifted:
            continue
        value = shifted[name].copy()
        for m, higher in enumerate(DERIVATIVES[i + 1:], start=1):
            if higher in shifted:
                value += (half**m / factorial(m)) * shifted[higher]
        out[name] = value
    return out


def q_magnitude(freqs_hz: np.ndarray, cutoff_hz: float, order: int,
                sample_time: float) -> np.ndarray:
    """|B(e^{jw})|^2 = 1 / (1 + (tan(w Ts/2) / tan(w_c Ts/2))^2N): the zero-phase
    robustness filter Q of forward-backward Butterworth filtering."""
    warp = np.tan(np.pi * np.asarray(freqs_hz, dtype=float) * sample_time)
    with np.errstate(over="ignore"):    # (far above the cutoff: 1 / inf = 0, exactly)
        return 1.0 / (1.0 + (warp / np.tan(np.pi * cutoff_hz * sample_time)) ** (2 * order))


class ZeroPhaseFilter:
    """y = IFFT(H(f) FFT(x)) for a response H given as a function of frequency [Hz];
    signals are padded by ``pad`` samples on both sides (with their edge values, or with
    zeros) to a fast FFT length, so nothing wraps around. The grids of the last
    ``GRIDS_KEPT`` lengths are kept (a server asked for every length would otherwise keep
    one per length: 0.8 MB each at 200 000 samples)."""

    GRIDS_KEPT = 8

    def __init__(self, response, sample_time: float, pad: int = 4096):
        self.response, self.sample_time, self.pad = response, float(sample_time), int(pad)
        self._grids: OrderedDict[int, tuple[int, np.ndarray]] = OrderedDict()
        self._lock = threading.Lock()  # a server's workers filter at once

    def grid(self, n: int) -> tuple[int, np.ndarray]:
        """(n_fft, H on its rfft bins) for signals of n samples."""
        with self._lock:
            if n in self._grids:
                self._grids.move_to_end(n)
                return self._grids[n]
        n_fft = next_fast_len(n + 2 * self.pad, real=True)
        grid = (n_fft, np.asarray(self.response(np.fft.rfftfreq(n_fft, self.sample_time))))
        with self._lock:
            self._grids[n] = grid
            while len(self._grids) > self.GRIDS_KEPT:
                self._grids.popitem(last=False)
        return grid

    def padded(self, x: np.ndarray, edges: bool = True) -> np.ndarray:
        """x (..., n) in the middle of n_fft samples, held at its edge values or zero."""
        x = np.asarray(x, dtype=float)
        n = x.shape[-1]
        n_fft, _ = self.grid(n)
        out = np.zeros(x.shape[:-1] + (n_fft,))
        out[..., self.pad:self.pad + n] = x
        if edges:
            out[..., :self.pad] = x[..., :1]
            out[..., self.pad + n:] = x[..., -1:]
        return out

    def apply_padded(self, padded: np.ndarray, n: int) -> np.ndarray:
        """The filtered signal of n samples from a padded one (``padded``)."""
        n_fft, H = self.grid(n)
        y = irfft(rfft(padded, axis=-1) * H, n=n_fft, axis=-1)
        return y[..., self.pad:self.pad + n]

    def __call__(self, x: np.ndarray, edges: bool = True) -> np.ndarray:
        """The filtered x (..., n). A signal that is zero throughout stays zero (H 0 = 0,
        exactly) and is not transformed: the axes a request leaves at rest cost nothing."""
        x = np.asarray(x, dtype=float)
        if not x.size:
            return np.zeros(x.shape)
        n = x.shape[-1]
        rows = x.reshape(-1, n)
        moving = np.flatnonzero(np.any(rows != 0.0, axis=1))
        if len(moving) == len(rows):
            return self.apply_padded(self.padded(x, edges), n)
        out = np.zeros(rows.shape)
        if len(moving):
            out[moving] = self.apply_padded(self.padded(rows[moving], edges), n)
        return out.reshape(x.shape)


def q_filter(cutoff_hz: float, order: int, sample_time: float, pad: int = 4096
             ) -> ZeroPhaseFilter:
    """The robustness filter Q as a ZeroPhaseFilter."""
    return ZeroPhaseFilter(lambda f: q_magnitude(f, cutoff_hz, order, sample_time),
                           sample_time, pad)
