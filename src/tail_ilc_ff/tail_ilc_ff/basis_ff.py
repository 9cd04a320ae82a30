"""basis_ff: the feedforward of one axis as a linear combination of the columns of
planar_features.py, fitted from the expert's signals in closed form.

What is learned from the data, and how (nothing is read from the plant):

1. the magnet pitch tau: the periodogram of the position-modulated fit along the
   directions (1, 0), (0, 1), (1, 1), (1, -1) of the plane (position_basis.search_pitch
   on n_x x + n_y y), its best peaks and their multiples (a peak may be a harmonic),
   each scored on held-out tasks by the fit with every wavevector of the lattice
   max(|n_x|, |n_y|) <= ``score_harmonic`` (a fundamental fitted without its harmonics
   can fit worse than none); "no position dependence" is a candidate too; the winner
   refined, for a phase error grows with the distance travelled;
2. the wavevectors: the fit with the whole lattice max(|n_x|, |n_y|) <= ``max_harmonic``
   ranks them by the share of the signal each carries; the held-out error of the best
   1, 2, 3, ... of that ranking chooses how many are kept (the fewest within
   ``min_gain`` of the best);
3. the coefficients: least squares over the training and held-out tasks, from the Gram
   matrix accumulated a few tasks at a time.

Sample-wise and built from filters: it serves references of any length.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import torch

from tail_ilc_core.declared import declare, finite
from tail_ilc_ff.planar_features import FeatureSettings, PlanarFeatures, lattice
from tail_ilc_ff.position_basis import search_pitch
from tail_ilc_ff.student_api import (
    FEATURES,
    POSITIVE,
    FitContext,
    StudentKind,
    fraction,
    loader,
    positive,
)

DIRECTIONS = ((1, 0), (0, 1), (1, 1), (1, -1))
RIDGE = 1e-10          # relative to each column's norm


@dataclass(frozen=True)
class BasisSettings(FeatureSettings):
    """The columns' settings (the expert's Q, the delay) and how basis_ff chooses them."""

    pitch_min_m: float = 0.004    # candidate pitches tau [m]
    pitch_max_m: float = 0.2
    max_harmonic: int = 5         # wavevector lattice max(|n_x|, |n_y|) <= this
    score_harmonic: int = 3       # the lattice that scores a candidate pitch
    candidates: int = 2           # periodogram peaks per direction
    refined_peaks: int = 4        # the best of them refined, tried (and 2x, 3x) on held-out data
    max_waves: int = 24           # wavevectors kept at most
    min_gain: float = 0.0005      # keep the fewest within this share of the best held-out error
    select_stride: int = 16       # every n-th sample for choosing pitch and wavevectors
    fit_stride: int = 4           # every n-th for the fit (f is band-limited by Q: no loss)

    def features(self) -> FeatureSettings:
        """The columns' settings alone (what the nets that use basis_ff's positions keep)."""
        return FeatureSettings(self.sample_time, self.delay_samples, self.q_cutoff_hz,
                               self.q_order, self.q_pad_samples)


class Gram:
    """X^T X, X^T y and y^T y of the design over a set of tasks, a task at a time."""

    def __init__(self, features: PlanarFeatures, axis_index: int, wavenumber: float, waves,
                 stride: int):
        self.features, self.axis_index = features, axis_index
        self.wavenumber, self.waves, self.stride = wavenumber, list(waves), int(stride)
        self.G = self.b = self.yy = 0.0
        self.n = 0

    def add(self, base, x, y, target, group: int = 16) -> Gram:
        """Tasks (n_t, n, ...) with their target feedforward (n_t, n), ``group`` tasks
        at a time."""
        sub = slice(None, None, self.stride)
        for i in range(0, len(target), group):
            X = self.features.design(base[i:i + group, sub], x[i:i + group, sub],
                                     y[i:i + group, sub], self.wavenumber, self.waves)
            X = X.reshape(X.shape[0], -1)
            t = target[i:i + group, sub].reshape(-1)
            self.G = self.G + X @ X.T
            self.b = self.b + X @ t
            self.yy = self.yy + float(t @ t)
            self.n += len(t)
        return self

    @staticmethod
    def weighted_sum(grams: list[Gram], weights) -> Gram:
        """sum_i w_i Gram_i (the Gram of the tasks' weighted least squares)."""
        first = grams[0]
        out = Gram(first.features, first.axis_index, first.wavenumber, first.waves,
                   first.stride)
        for w, g in zip(weights, grams, strict=True):
            out.G, out.b = out.G + w * g.G, out.b + w * g.b
            out.yy, out.n = out.yy + w * g.yy, out.n + g.n
        return out

    def solve(self, cols: np.ndarray) -> np.ndarray:
        G = self.G[np.ix_(cols, cols)]
        d = np.sqrt(np.maximum(np.diag(G), 1e-300))
        theta = np.linalg.solve(G / np.outer(d, d) + RIDGE * np.eye(len(d)), self.b[cols] / d)
        return theta / d

    def sse(self, cols: np.ndarray, theta: np.ndarray) -> float:
        """||X_cols theta - y||^2 over this set."""
        G = self.G[np.ix_(cols, cols)]
        return float(self.yy - 2 * theta @ self.b[cols] + theta @ G @ theta)


class BasisFF:
    name = "basis_ff"
    n_samples = None  # any length

    def __init__(self, settings: BasisSettings, axis: str = "x"):
        self.settings, self.axis = settings, axis
        self.features = PlanarFeatures(settings.features())
        self.wavenumber = 0.0       # k = 2 pi / tau [rad/m]; 0: no position dependence
        self.waves: list[tuple[int, int]] = []
        self.coefficients = np.zeros(self.features.n_base)
        self.report: dict = {}

    @property
    def axis_index(self) -> int:
        return self.features.axes.index(self.axis)

    @property
    def pitch_m(self) -> float | None:
        return 2 * np.pi / self.wavenumber if self.waves else None

    def predict(self, refs: dict[str, dict[str, np.ndarray]], axis: str | None = None
                ) -> np.ndarray:
        """Feedforward (n_t, n) [N] of this axis for references {axis: {signal: (n_t, n)}}."""
        base, x, y = self.features.signals(refs)
        return self.features.combine(base, x, y, self.wavenumber, self.waves,
                                     self.coefficients)

    # ---- fitting -------------------------------------------------------------------
    def task_gram(self, refs: dict, feedforward: np.ndarray) -> Gram:
        """The Gram (X^T X, X^T f, f^T f, samples) of the tasks ``refs``, ``feedforward``
        (n_t, n) [N] with this pitch and these wavevectors: what ``refit`` sums."""
        gram = Gram(self.features, self.axis_index, self.wavenumber, self.waves,
                    self.settings.fit_stride)
        return gram.add(*self.features.signals(refs), np.atleast_2d(feedforward))

    def refit(self, grams: list[Gram], weights, prior=None) -> BasisFF:
        """A copy with this pitch and these wavevectors and the coefficients re-solved by
        weighted least squares from the tasks' ``task_gram``s (closed form: milliseconds
        once the Grams are known),

            min sum_i w_i ||X_i theta - f_i||^2 + sum_c p_c (theta_c - theta_now_c)^2,

        ``prior`` (p_c per column, None: 0) holding each coefficient near this model's
        where the tasks do not tell it."""
        weights = np.asarray(weights, dtype=float)
        if len(grams) != len(weights) or not len(grams):
            raise ValueError(f"refit: {len(grams)} task Grams and {len(weights)} weights")
        new = BasisFF(self.settings, self.axis)
        new.wavenumber, new.waves = self.wavenumber, list(self.waves)
        total = Gram.weighted_sum(grams, weights)
        if prior is not None:
            total.G = total.G + np.diag(prior)
            total.b = total.b + prior * self.coefficients
        new.coefficients = total.solve(np.arange(total.G.shape[0]))
        new.report = {**self.report, "refit_tasks": int(len(weights)),
                      "refit_weight": float(weights.sum())}
        return new

    def task_sse(self, gram: Gram) -> float:
        """||X theta - f||^2 [N^2] of this model over the tasks of ``gram``."""
        return gram.sse(np.arange(gram.G.shape[0]), self.coefficients)

    def fit(self, refs: dict, feedforward: np.ndarray, val: tuple[dict, np.ndarray] | None
            ) -> BasisFF:
        """Pitch, wavevectors (on ``val``: held-out references and signals; the training
        set itself when None) and coefficients (least squares over both)."""
        t0 = time.perf_counter()
        s = self.settings
        fit_sig = self.features.signals(refs)
        val_sig = self.features.signals(val[0]) if val is not None else fit_sig
        F = np.atleast_2d(feedforward)
        Fv = np.atleast_2d(val[1]) if val is not None else F
        found = self._pitch_candidates(fit_sig, F)
        scoring = lattice(self._supported_harmonic(fit_sig))
        scores = {0.0: self._score(fit_sig, F, val_sig, Fv, 0.0, [])[0]}
        ranked = {}
        for pitch in found:
            k = 2 * np.pi / pitch
            scores[k], ranked[k] = self._score(fit_sig, F, val_sig, Fv, k, scoring)
        self.wavenumber = min(scores, key=scores.get)
        path: list = []
        if self.wavenumber:
            self.wavenumber = self._refine(fit_sig, F, self.wavenumber,
                                           ranked[self.wavenumber][:6])
            self.waves, path = self._select_waves(fit_sig, F, val_sig, Fv)
            if self.waves:
                self.wavenumber = self._refine(fit_sig, F, self.wavenumber, self.waves)
        gram = Gram(self.features, self.axis_index, self.wavenumber, self.waves, s.fit_stride)
        gram.add(*fit_sig, F)
        if val is not None:
            gram.add(*val_sig, Fv)
        self.coefficients = gram.solve(np.arange(gram.G.shape[0]))
        self.report = {
            "pitch_m": self.pitch_m, "waves": [list(w) for w in self.waves],
            "pitch_candidates_m": [float(p) for p in found],
            "val_rms_N_by_pitch": {f"{2 * np.pi / k if k else 0:.6g}": float(v)
                                   for k, v in scores.items()},
            "selection": path, "fit_samples": int(gram.n), "t_fit_s": time.perf_counter() - t0}
        return self

    def _pitch_candidates(self, sig, F) -> list[float]:
        """The best periodogram peak along each direction, refined on the exact fit with
        that direction's wavevector (the binned periodogram is a little biased), and
        its 2x and 3x (the peak may be a harmonic)."""
        s = self.settings
        base, x, y = sig
        sub = slice(None, None, s.select_stride)
        b, xs, ys, f = base[:, sub], x[:, sub], y[:, sub], F[:, sub]
        moving = np.any(np.abs(b) > 1e-12 * max(np.abs(b).max(), 1e-300), axis=-1)
        if moving.sum() < 16:
            return []
        n_axes = len(self.features.axes)
        idx = [a * 4 + i for a in range(n_axes) for i in (0, 1)]   # v, a of every axis
        B = np.concatenate([b[moving][:, idx], np.ones((int(moving.sum()), 1))], axis=1)
        peaks = []
        for nx, ny in DIRECTIONS:
            position = (nx * xs + ny * ys)[moving]
            peaks += [(c.gain, c.pitch_m, (nx, ny)) for c in search_pitch(
                B, f[moving], position, (s.pitch_min_m, s.pitch_max_m), s.candidates)]
        out: list[float] = []
        for _, pitch, direction in sorted(peaks, reverse=True)[:s.refined_peaks]:
            k = self._refine(sig, F, 2 * np.pi / pitch, [direction], span=0.005)
            out += [2 * np.pi / k * m for m in (1, 2, 3) if 2 * np.pi / k * m <= s.pitch_max_m]
        unique: list[float] = []
        for p in sorted(out):
            if not unique or p > unique[-1] * 1.0005:
                unique.append(p)
        return unique

    def _supported_harmonic(self, sig, samples_per_column: int = 50) -> int:
        """The richest scoring lattice, up to ``score_harmonic``, that the data supports:
        at least ``samples_per_column`` moving samples (at the scoring stride) per
        column (a small dataset fitted with every wavevector would fit its noise)."""
        base = sig[0][:, ::2 * self.settings.select_stride]
        moving = int(np.any(np.abs(base) > 1e-12 * max(np.abs(base).max(), 1e-300),
                            axis=-1).sum())
        for h in range(self.settings.score_harmonic, 0, -1):
            columns = self.features.n_base + self.features.per_wave() * len(lattice(h))
            if moving >= samples_per_column * columns:
                return h
        return 1

    def _score(self, fit_sig, F, val_sig, Fv, k: float, waves) -> tuple[float, list]:
        """Held-out rms [N] of the fit with these wavevectors at wavenumber k, and the
        wavevectors ranked by the share of the fit each carries."""
        s = self.settings
        stride = 2 * s.select_stride
        fit = Gram(self.features, self.axis_index, k, waves, stride).add(*fit_sig, F)
        val = Gram(self.features, self.axis_index, k, waves, stride).add(*val_sig, Fv)
        cols = np.arange(fit.G.shape[0])
        theta = fit.solve(cols)
        rms = float(np.sqrt(max(val.sse(cols, theta), 0.0) / max(val.n, 1)))
        return rms, [waves[w] for w in self._ranking(fit, theta, len(waves))]

    def _ranking(self, gram: Gram, theta: np.ndarray, n_waves: int) -> list[int]:
        """Wavevector indices by the energy of their columns' part of the fit,
        theta_w^T G_ww theta_w, largest first."""
        n_base, per = self.features.n_base, self.features.per_wave()
        energy = []
        for w in range(n_waves):
            c = n_base + per * w + np.arange(per)
            energy.append(float(theta[c] @ gram.G[np.ix_(c, c)] @ theta[c]))
        return sorted(range(n_waves), key=lambda w: -energy[w])

    def _refine(self, fit_sig, F, k: float, waves, span: float = 0.01) -> float:
        """The wavenumber within +-``span`` of k that minimizes the training error of the
        fit with ``waves``: a phase error grows with the distance travelled, so the pitch
        must be right to far better than a periodogram bin."""
        from scipy.optimize import minimize_scalar

        s = self.settings

        def sse(kk: float) -> float:
            g = Gram(self.features, self.axis_index, kk, waves, 2 * s.select_stride)
            g.add(*fit_sig, F)
            cols = np.arange(g.G.shape[0])
            return g.sse(cols, g.solve(cols))

        res = minimize_scalar(sse, bounds=(k * (1 - span), k * (1 + span)), method="bounded",
                              options={"xatol": k * 1e-7})
        return float(res.x) if res.fun <= sse(k) else k

    def _select_waves(self, fit_sig, F, val_sig, Fv) -> tuple[list, list]:
        """The lattice at the chosen pitch, ranked by the whole lattice's fit; the
        fewest of that ranking whose held-out error is within ``min_gain`` of the best
        prefix's."""
        s = self.settings
        candidates = lattice(s.max_harmonic)
        fit = Gram(self.features, self.axis_index, self.wavenumber, candidates,
                   s.select_stride).add(*fit_sig, F)
        val = Gram(self.features, self.axis_index, self.wavenumber, candidates,
                   s.select_stride).add(*val_sig, Fv)
        n_base, per = self.features.n_base, self.features.per_wave()
        order = self._ranking(fit, fit.solve(np.arange(fit.G.shape[0])), len(candidates))

        def cols(chosen: list[int]) -> np.ndarray:
            return np.concatenate([np.arange(n_base)] + [
                n_base + per * w + np.arange(per) for w in chosen])

        sse = []
        for n in range(min(s.max_waves, len(order)) + 1):
            c = cols(order[:n])
            sse.append(val.sse(c, fit.solve(c)))
        best = min(sse)
        keep = next(n for n, v in enumerate(sse) if v <= best * (1 + s.min_gain))
        path = [{"waves": n, "val_rms_N": float(np.sqrt(max(v, 0) / val.n))}
                for n, v in enumerate(sse)]
        return [candidates[w] for w in order[:keep]], path

    # ---- what it learned ---------------------------------------------------------------
    def modulation(self, column: str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The learned position dependence of one modulated regressor (``acceleration_x``,
        ``velocity_y``, ... or ``levitation``) at positions x, y [m]: sum over the
        wavevectors of its cos and sin coefficients times cos, sin of k (n_x x + n_y y)."""
        n_base, per = self.features.n_base, self.features.per_wave()
        names = [f"{k}_{a}" for a in self.features.axes for k in ("velocity", "acceleration")]
        n_mod = len(names)
        out = np.zeros(np.broadcast(x, y).shape)
        for w, (nx, ny) in enumerate(self.waves):
            start = n_base + per * w
            phase = self.wavenumber * (nx * np.asarray(x) + ny * np.asarray(y))
            if column == "levitation":
                c, s_ = self.coefficients[start + 2 * n_mod:start + 2 * n_mod + 2]
            else:
                i = names.index(column)
                c, s_ = self.coefficients[start + i], self.coefficients[start + n_mod + i]
            out = out + c * np.cos(phase) + s_ * np.sin(phase)
        return out

    def base_coefficient(self, name: str) -> float:
        """The coefficient of an unmodulated base column (``acceleration_x``, ...)."""
        return float(self.coefficients[self.features.base_names().index(name)])

    # ---- files ---------------------------------------------------------------------
    def spec(self) -> dict:
        return {**asdict(self.settings), "axis": self.axis, "wavenumber": self.wavenumber,
                "waves": [list(w) for w in self.waves]}

    @classmethod
    def from_spec(cls, spec: dict) -> BasisFF:
        fields = {k: v for k, v in spec.items() if k in BasisSettings.__dataclass_fields__}
        student = cls(BasisSettings(**fields), str(spec["axis"]))
        student.wavenumber = float(spec["wavenumber"])
        student.waves = [(int(w[0]), int(w[1])) for w in spec["waves"]]
        return student

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.coefficients": torch.as_tensor(self.coefficients)}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        self.coefficients = tensors[f"{prefix}.coefficients"].numpy()
        expected = self.features.n_base + self.features.per_wave() * len(self.waves)
        if self.coefficients.shape != (expected,):
            raise ValueError(f"{prefix}.coefficients: shape {tuple(self.coefficients.shape)}, "
                             f"expected ({expected},)")


# ---- training (registered in students.py) -------------------------------------------
@dataclass(frozen=True)
class BasisTraining:
    basis_pitch_range_m: tuple = declare(
        (0.004, 0.2), "basis_ff: candidate pitches of the position dependence", "m",
        "[min, max] with 0 < min < max", lambda v, p: len(v) == 2 and finite(v)
        and 0 < v[0] < v[1], section="basis_ff")
    basis_max_harmonic: int = declare(5, "basis_ff: wavevectors max(|n_x|, |n_y|) <= this "
                                      "tried on held-out data", "", POSITIVE, positive)
    basis_candidates: int = declare(2, "basis_ff: periodogram peaks per direction tried on "
                                    "held-out data", "", POSITIVE, positive)
    basis_min_gain: float = declare(0.0005, "basis_ff: keep the fewest wavevectors within "
                                    "this share of the best held-out error", "", "in [0, 1)",
                                    fraction)


def basis_settings(ctx: FitContext) -> BasisSettings:
    """The model's sample time, delay and the expert's Q, with the training's search."""
    cfg, s = ctx.cfg, ctx.settings
    missing = [k for k in ("q_cutoff_hz", "q_order") if getattr(s, k) is None]
    if missing:
        raise ValueError(f"basis_ff: the dataset's manifest has no {', '.join(missing)} "
                         "(the expert's Q, which the basis signals pass as its signal did)")
    return BasisSettings(float(s.sample_time), int(s.delay_samples),
                         float(s.q_cutoff_hz), int(s.q_order),
                         pitch_min_m=float(cfg.basis_pitch_range_m[0]),
                         pitch_max_m=float(cfg.basis_pitch_range_m[1]),
                         max_harmonic=int(cfg.basis_max_harmonic),
                         candidates=int(cfg.basis_candidates),
                         min_gain=float(cfg.basis_min_gain))


def fit_basis(ctx: FitContext) -> BasisFF:
    t0 = time.perf_counter()
    basis = BasisFF(basis_settings(ctx), ctx.axis).fit(*ctx.part(ctx.fit), ctx.held_out())
    ctx.log("basis_ff", time.perf_counter() - t0, **basis.report)
    return basis


SPEC = {**FEATURES, "pitch_min_m": ("float", 1e-6, 1e3), "pitch_max_m": ("float", 1e-6, 1e3),
        "max_harmonic": ("int", 0, 50), "score_harmonic": ("int", 0, 50),
        "refined_peaks": ("int", 0, 100), "candidates": ("int", 0, 100),
        "max_waves": ("int", 0, 10**4), "min_gain": ("float", 0.0, 1.0),
        "select_stride": ("int", 1, 10**6), "fit_stride": ("int", 1, 10**6),
        "axis": ("axis",)}
KIND = StudentKind("basis_ff", "basis functions of every axis, modulated by a 2-D Fourier "
                   "basis of the position (pitch and wavevectors found from the data)",
                   fit_basis, loader("basis_ff", BasisFF, SPEC), BasisTraining)
