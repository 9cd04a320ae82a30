"""The search for the pitch of a position dependence, from data alone.

A moving-magnet planar actuator's force depends on where the mover is, periodically in
its magnet pitch tau. Along one coordinate s (x, y, or a direction n_x x + n_y y of the
plane) the feedforward a task needs holds, per sample, terms

    sum_i b_i(t) (c_i cos(k s(t)) + d_i sin(k s(t))),   k = 2 pi / tau,

with b_i base signals of the reference. Nothing here knows tau: ``search_pitch`` fits
this model to the expert's signals for every candidate wavenumber on a grid (a
periodogram of the least-squares fit's gain), refines the best peaks, and returns them
for the caller to choose on held-out trajectories (basis_ff.py). The sums the fit needs
for any k are Fourier sums over the position of products of the data, so the samples
are binned by position once and one FFT per product gives the whole grid.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class PitchCandidate:
    pitch_m: float        # tau = 2 pi / k [m]
    gain: float           # fraction of the base fit's residual sum of squares it removes


class _BinnedSums:
    """Samples binned by position: per bin the sums of b_i b_j and of y b_i."""

    def __init__(self, base: np.ndarray, y: np.ndarray, position: np.ndarray, bin_m: float):
        n_b = base.shape[1]
        self.n_b, self.bin_m = n_b, float(bin_m)
        self.x0 = float(position.min())
        idx = np.floor((position - self.x0) / bin_m).astype(np.int64)
        self.n_bins = int(idx.max()) + 1
        self.centers = self.x0 + (np.arange(self.n_bins) + 0.5) * bin_m
        pairs = [(i, j) for i in range(n_b) for j in range(i, n_b)]
        self.pairs = pairs
        self.w_bb = np.stack([np.bincount(idx, base[:, i] * base[:, j], self.n_bins)
                              for i, j in pairs], axis=1)
        self.w_yb = np.stack([np.bincount(idx, y * base[:, i], self.n_bins)
                              for i in range(n_b)], axis=1)
        self.s0 = self._sym(self.w_bb.sum(axis=0)[None].astype(complex))[0].real
        self.r0 = self.w_yb.sum(axis=0)

    def _sym(self, flat: np.ndarray) -> np.ndarray:
        """(M, pairs) -> (M, n_b, n_b) symmetric."""
        out = np.zeros((flat.shape[0], self.n_b, self.n_b), dtype=flat.dtype)
        for p, (i, j) in enumerate(self.pairs):
            out[:, i, j] = out[:, j, i] = flat[:, p]
        return out

    def exact(self, k: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """sum_b w_b e^{i k x_b} for wavenumbers k (M,) -> (M, n_w)."""
        return np.exp(1j * np.outer(k, self.centers)) @ weights

    def gains(self, s1: np.ndarray, s2: np.ndarray, r1: np.ndarray,
              base_ss: float, ridge: float) -> np.ndarray:
        """Fraction of the base fit's residual removed by [b, b cos, b sin] at each k,
        from S1 = sum b b e^{ikx}, S2 = sum b b e^{2ikx}, R1 = sum y b e^{ikx}."""
        s0 = np.broadcast_to(self.s0, s1.shape[:1] + self.s0.shape)
        S1, S2 = self._sym(s1), self._sym(s2)
        G = np.block([[s0, S1.real, S1.imag],
                      [np.transpose(S1.real, (0, 2, 1)), 0.5 * (s0 + S2.real), 0.5 * S2.imag],
                      [np.transpose(S1.imag, (0, 2, 1)), 0.5 * S2.imag, 0.5 * (s0 - S2.real)]])
        rhs = np.concatenate([np.broadcast_to(self.r0, r1.shape), r1.real, r1.imag], axis=1)
        scale = np.sqrt(np.maximum(np.einsum("mii->mi", G), 1e-300))
        Gn = G / scale[:, :, None] / scale[:, None, :]
        Gn = Gn + ridge * np.eye(G.shape[1])
        theta = np.linalg.solve(Gn, (rhs / scale)[..., None])[..., 0]
        explained = np.einsum("mi,mi->m", rhs / scale, theta)
        return (explained - self.base_explained(ridge)) / max(base_ss, 1e-300)

    def base_explained(self, ridge: float) -> float:
        """r0^T S0^-1 r0: the sum of squares the base fit (no modulation) explains."""
        d = np.sqrt(np.maximum(np.diag(self.s0), 1e-300))
        Sn = self.s0 / np.outer(d, d) + ridge * np.eye(self.n_b)
        return float((self.r0 / d) @ np.linalg.solve(Sn, self.r0 / d))

    def gains_at(self, k: np.ndarray, base_ss: float, ridge: float) -> np.ndarray:
        s1, s2 = self.exact(k, self.w_bb), self.exact(2 * k, self.w_bb)
        return self.gains(s1, s2, self.exact(k, self.w_yb), base_ss, ridge)


def search_pitch(base: np.ndarray, y: np.ndarray, position: np.ndarray,
                 pitch_range_m: tuple[float, float], candidates: int = 3,
                 bins_per_min_pitch: int = 40, oversample: int = 4,
                 ridge: float = 1e-9) -> list[PitchCandidate]:
    """The best pitches tau in ``pitch_range_m`` for the position-modulated fit of y
    (n,) on base signals (n, n_b) at positions (n,) [m], best first: the periodogram of
    the fit's gain on a grid fine enough that no peak falls between two points
    (``oversample`` points per 1 / position range), its largest local maxima refined."""
    lo, hi = float(pitch_range_m[0]), float(pitch_range_m[1])
    if not 0 < lo < hi:
        raise ValueError(f"pitch range {pitch_range_m} m must satisfy 0 < min < max")
    span = float(position.max() - position.min())
    if span <= 0:
        return []
    bin_m = lo / bins_per_min_pitch
    sums = _BinnedSums(base, y, position, bin_m)
    base_fit = np.linalg.lstsq(base, y, rcond=None)[0]
    base_ss = float(np.sum((y - base @ base_fit) ** 2))
    # FFT grid: frequency m / (n_fft bin) in cycles/m, fine to 1 / (oversample span).
    n_fft = 1 << int(np.ceil(np.log2(max(oversample * span / bin_m, 2 * sums.n_bins))))
    F_bb = np.conj(np.fft.fft(sums.w_bb, n=n_fft, axis=0))
    F_yb = np.conj(np.fft.fft(sums.w_yb, n=n_fft, axis=0))
    cycles = np.arange(n_fft // 4) / (n_fft * bin_m)          # 2m stays below n_fft / 2
    band = np.nonzero((cycles >= 1 / hi) & (cycles <= 1 / lo))[0]
    if len(band) == 0:
        return []
    k = 2 * np.pi * cycles[band]
    shift = np.exp(1j * k * (sums.x0 + 0.5 * bin_m))[:, None]
    shift2 = np.exp(2j * k * (sums.x0 + 0.5 * bin_m))[:, None]
    gains = sums.gains(F_bb[band] * shift, F_bb[2 * band] * shift2, F_yb[band] * shift,
                       base_ss, ridge)
    peaks = [i for i in range(len(band))
             if gains[i] >= gains[max(i - 1, 0)] and gains[i] >= gains[min(i + 1, len(band) - 1)]]
    peaks = sorted(peaks, key=lambda i: -gains[i])[:candidates]
    step = 2 * np.pi / (n_fft * bin_m)
    out = []
    for i in peaks:
        res = minimize_scalar(lambda kk: -sums.gains_at(np.array([kk]), base_ss, ridge)[0],
                              bounds=(k[i] - step, k[i] + step), method="bounded",
                              options={"xatol": step * 1e-3})
        kk = float(res.x) if -res.fun >= gains[i] else float(k[i])
        out.append(PitchCandidate(2 * np.pi / kk, float(max(-res.fun, gains[i]))))
    return sorted(out, key=lambda c: -c.gain)
