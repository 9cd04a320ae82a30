"""basis_ff: basis-function feedforward with position-dependent coefficients, fitted
from the expert's signals in closed form.

    f = Q [ sum_i b_i(t + (d + 1/2) Ts) (c_i0 + sum_{h<=H} c_ih cos(h k x) + s_ih sin(h k x)) ]

with b = (velocity, acceleration, jerk, snap) of the reference (damping, mass,
the compliance of the flexible modes) and x the reference position, every signal
advanced by the (d + 1/2) samples of delay and hold as mass feedforward is, and Q the
expert's robustness filter (its cutoff and order from the dataset). Q is applied to each
base signal before the modulation: at a few tens of Hz the modulation passes Q
unchanged. The wavenumber k = 2 pi / tau comes from the data (``search_pitch`` over
``pitch_range_m``); the candidates' pitch and the number of harmonics H (0 = no position
dependence) are chosen on held-out trajectories. Sample-wise and built from filters: it
serves references of any length.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from tail_ilc_common.signals import advance, q_filter
from tail_ilc_ff.position_basis import design_matrix, modulations, search_pitch

BASE = ("velocity", "acceleration", "jerk", "snap")


@dataclass(frozen=True)
class BasisSettings:
    sample_time: float            # [s]
    delay_samples: int            # computation delay d [samples]
    q_cutoff_hz: float            # the expert's Q
    q_order: int
    pitch_min_m: float = 0.004    # candidate pitches tau [m]
    pitch_max_m: float = 0.2
    max_harmonics: int = 2
    candidates: int = 3           # periodogram peaks tried on held-out trajectories
    select_stride: int = 8        # every n-th moving sample for choosing pitch and H
    fit_stride: int = 2           # every n-th for the fit (f is band-limited by Q: no loss)
    q_pad_samples: int = 1024     # FFT padding of Q (its impulse response: ~100 samples)


class BasisFF:
    name = "basis_ff"
    n_samples = None  # any length

    def __init__(self, settings: BasisSettings):
        self.settings = settings
        self.Q = q_filter(settings.q_cutoff_hz, settings.q_order, settings.sample_time,
                          settings.q_pad_samples)
        self.wavenumber = 0.0       # k [rad/m]
        self.harmonics = 0
        self.coefficients = np.zeros(len(BASE))
        self.report: dict = {}

    # ---- features ------------------------------------------------------------------
    def features(self, signals: dict[str, np.ndarray], chunk: int = 32
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(base (n_t, n, 4) Q-filtered and advanced, advanced position (n_t, n)),
        ``chunk`` trajectories at a time (the padded spectra of all would be GBs)."""
        s = self.settings
        signals = {k: np.atleast_2d(signals[k]) for k in ("position", *BASE)}
        n_t, n = signals["position"].shape
        base, position = np.empty((n_t, n, len(BASE))), np.empty((n_t, n))
        for i in range(0, n_t, chunk):
            adv = advance({k: v[i:i + chunk] for k, v in signals.items()}, s.sample_time,
                          s.delay_samples)
            filtered = self.Q(np.stack([adv[k] for k in BASE], axis=1))  # (c, 4, n)
            base[i:i + chunk] = np.moveaxis(filtered, 1, -1)
            position[i:i + chunk] = adv["position"]
        return base, position

    def predict(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """Feedforward (n_t, n) [N] for references (n_t, n) per signal:
        sum_j m_j(x) (B theta_j), one modulation m_j at a time."""
        base, position = self.features(signals)
        theta = self.coefficients.reshape(-1, len(BASE))            # (1 + 2H, 4)
        mods = modulations(position, self.wavenumber, self.harmonics)
        parts = base @ theta.T                                       # (n_t, n, 1 + 2H)
        return sum(m * parts[..., j] for j, m in enumerate(mods))

    # ---- fitting -------------------------------------------------------------------
    @staticmethod
    def _moving(base: np.ndarray) -> np.ndarray:
        """Samples where any base signal is not negligible (at rest they carry nothing)."""
        moving = np.zeros(base.shape[:-1], dtype=bool)
        for i in range(base.shape[-1]):
            channel = np.abs(base[..., i])
            moving |= channel > 1e-9 * channel.max()
        return moving

    def fit(self, signals: dict[str, np.ndarray], feedforward: np.ndarray,
            val: tuple[dict[str, np.ndarray], np.ndarray] | None = None) -> BasisFF:
        """Least squares on every moving training sample; pitch and harmonics chosen by
        the rms error on ``val`` (held-out references and signals; the training set when
        None)."""
        t0 = time.perf_counter()
        s = self.settings
        base, position = self.features(signals)
        y = np.atleast_2d(feedforward)
        mask = self._moving(base)
        B, x, Y = base[mask], position[mask], y[mask]
        sub = slice(None, None, max(1, int(s.select_stride)))
        found = search_pitch(B[sub], Y[sub], x[sub], (s.pitch_min_m, s.pitch_max_m),
                             s.candidates)
        if val is None:
            vb, vx, vy = B[sub], x[sub], Y[sub]
        else:
            vbase, vpos = self.features(val[0])
            vmask = self._moving(vbase)
            vsub = slice(None, None, max(1, int(s.fit_stride)))
            vb, vx, vy = (vbase[vmask][vsub], vpos[vmask][vsub],
                          np.atleast_2d(val[1])[vmask][vsub])
        scores = {}

        def score(k: float, h: int) -> float:
            theta = _lstsq(B[sub], x[sub], Y[sub], k, h)
            scores[(k, h)] = float(np.sqrt(np.mean((design_matrix(vb, vx, k, h) @ theta
                                                    - vy) ** 2)))
            return scores[(k, h)]

        score(0.0, 0)
        for c in found:                      # each peak with its fundamental alone
            score(2 * np.pi / c.pitch_m, 1)
        best_k, _ = min(scores, key=scores.get)
        for h in range(2, s.max_harmonics + 1 if best_k else 0):  # then harmonics on the best
            score(best_k, h)
        self.wavenumber, self.harmonics = min(scores, key=scores.get)
        every = slice(None, None, max(1, int(s.fit_stride)))
        self.coefficients = _lstsq(B[every], x[every], Y[every], self.wavenumber,
                                   self.harmonics)
        self.report = {
            "pitch_m": 2 * np.pi / self.wavenumber if self.harmonics else None,
            "harmonics": self.harmonics,
            "candidates": [{"pitch_m": c.pitch_m, "gain": c.gain} for c in found],
            "val_rms_N": {f"{2 * np.pi / k if h else 0:.6g} m x {h}": v
                          for (k, h), v in scores.items()},
            "fit_samples": int(len(Y[every])), "t_fit_s": time.perf_counter() - t0}
        return self

    @property
    def pitch_m(self) -> float | None:
        return 2 * np.pi / self.wavenumber if self.harmonics else None

    # ---- files ---------------------------------------------------------------------
    def spec(self) -> dict:
        return {**self.settings.__dict__, "harmonics": self.harmonics,
                "wavenumber": self.wavenumber}

    @classmethod
    def from_spec(cls, spec: dict) -> BasisFF:
        fields = {k: v for k, v in spec.items() if k in BasisSettings.__dataclass_fields__}
        student = cls(BasisSettings(**fields))
        student.harmonics, student.wavenumber = int(spec["harmonics"]), float(spec["wavenumber"])
        return student

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.coefficients": torch.as_tensor(self.coefficients)}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        self.coefficients = tensors[f"{prefix}.coefficients"].numpy()
        expected = len(BASE) * (1 + 2 * self.harmonics)
        if self.coefficients.shape != (expected,):
            raise ValueError(f"{prefix}.coefficients: shape {tuple(self.coefficients.shape)}, "
                             f"expected ({expected},)")


def _lstsq(B: np.ndarray, x: np.ndarray, y: np.ndarray, k: float, h: int,
           chunk: int = 1 << 19) -> np.ndarray:
    """theta minimizing ||X theta - y|| for X = design_matrix(B, x, k, h), from X^T X and
    X^T y accumulated in chunks (X itself would be GBs at the paper's scale); columns
    scaled to unit norm for the solve (they span many decades)."""
    G = rhs = 0.0
    for start in range(0, len(y), chunk):
        X = design_matrix(B[start:start + chunk], x[start:start + chunk], k, h)
        G = G + X.T @ X
        rhs = rhs + X.T @ y[start:start + chunk]
    d = np.sqrt(np.maximum(np.diag(G), 1e-300))
    Gn = G / np.outer(d, d)
    theta = np.linalg.solve(Gn + 1e-12 * np.eye(len(d)), rhs / d)
    return theta / d
