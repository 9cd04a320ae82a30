"""basis_ff: the feedforward of one axis as a linear combination of the columns of
planar_features.py (``FieldDesign``), fitted from the expert's signals in closed form.

What is learned from the data, and how (nothing is read from the plant):

1. the wavevectors: rounds of the 2-D periodogram of the residual (wave_search.py),
   each adding its strongest peaks in any direction and at any period in
   ``period_range_m``, refined by Gauss-Newton, refitted together:
   several fundamentals and their harmonics come out as they are, no lattice assumed;
2. which of them: forward selection on the selection tasks, the fewest whose error
   there is within ``keep_tolerance`` of the best, each
   wave's static part with an amplitude linear over the stroke (a lattice times a
   force that changes over it, such as a slab's pull: FieldDesign.sloped; not before,
   where a slope would stand in for a wavevector's error);
3. the smooth fields over the stroke (a coil array's tolerances, a cable slab's pull):
   cubic B-splines at a resolution of ``spline_cells_m`` (or none) and their ridge or
   roughness penalty (spline_field.roughness), chosen on the selection tasks;
4. the coefficients: least squares over the fit and the selection tasks, from the Gram
   matrix (design_gram.py).

The selection tasks are held out from every fit that is judged on them; the tasks the
default policy is chosen on are held out from the student altogether (training.py).
Sample-wise and built from filters: it serves references of any length.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import torch

from tail_ilc_core.declared import declare, finite
from tail_ilc_ff.students.design_gram import Gram, sparse_gram, sparse_times, sparse_transpose_times
from tail_ilc_ff.students.planar_features import (
    DYNAMIC,
    MODULATED,
    MONOMIALS,
    STATIC_SLOPES,
    FeatureSettings,
    FieldDesign,
    PlanarFeatures,
    channel,
)
from tail_ilc_ff.students.spline_field import SplineGrid, refinement, roughness
from tail_ilc_ff.students.student_api import (
    FEATURES,
    POSITIVE,
    FitContext,
    StudentKind,
    fraction,
    loader,
    non_negative,
    positive,
)
from tail_ilc_ff.students.wave_search import (
    Peak,
    Samples,
    held_out_gain,
    peaks,
    periodogram,
    refine,
    wave_combinations,
)

BASE_RIDGE = 1e-10     # relative to each column's norm: the dense columns' ridge
SEARCH_RIDGE = 1.0     # the search's field: coarse and stiff, so that it takes no wave's part
SMOOTH_RIDGE = 1e-6    # beside a roughness penalty: what holds the nodes no data reach
REFINE_SAMPLES = 120_000   # a peak's refinement reads about this many samples
COMBINED_WAVES = 6         # the strongest waves whose sums and differences are tried
JOINT_SAMPLES = 150_000    # rows a pass of the joint refinement reads, about


def _positive_numbers(v, _p) -> bool:
    return len(v) > 0 and finite(v) and min(v) >= 0


@dataclass(frozen=True)
class BasisSettings:
    """How basis_ff chooses its columns: the one declaration of each of its settings
    (``train --set basis_ff.NAME=VALUE``, config/train.yaml, the check of a model's
    spec at load)."""

    period_range_m: tuple = declare(
        (0.003, 0.2), "periods of the position dependence searched, any direction", "m",
        "[min, max] with 0 < min < max", lambda v, p: len(v) == 2 and finite(v)
        and 0 < v[0] < v[1])
    max_waves: int = declare(48, "wavevectors kept at most", "", POSITIVE, positive)
    rounds: int = declare(3, "rounds of periodogram peaks of the residual", "", POSITIVE,
                          positive)
    polish_rounds: int = declare(
        2, "rounds of periodogram peaks of the residual the refined waves leave (the "
        "weaker waves, such as the lattices' products, that the first rounds' residual "
        "hides), each refined again", "", "an integer >= 0", non_negative)
    peaks_per_round: int = declare(8, "periodogram peaks refined per round", "", POSITIVE,
                                   positive)
    min_gain: float = declare(1e-4, "a peak joins when it removes this share of the "
                              "held-out residual", "", "in [0, 1)", fraction)
    keep_tolerance: float = declare(
        0.002, "keep the fewest waves (the simplest spline) within this share of the best "
        "held-out error", "", "in [0, 1)", fraction)
    spline_cells_m: tuple = declare(
        (0.1, 0.025), "the coarsest and the finest cell of the smooth fields over the "
        "stroke: the grids between them, each half the last, and no spline are tried on "
        "held-out tasks", "m", "[coarsest, finest] in [0.005, 10] m, at most 6 halvings",
        lambda v, p: len(v) == 2 and finite(v) and 0.005 <= v[1] <= v[0] <= 10
        and v[0] / v[1] <= 64)
    spline_ridges: tuple = declare(
        (1e-4, 1e-2, 1.0), "candidate ridges of the spline columns, relative to their "
        "norms", "", "one or more values >= 0", _positive_numbers)
    spline_smoothing: tuple = declare(
        (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0), "candidate roughness penalties of the "
        "accelerations' fields and of the static one (pairs by coordinate descent), each relative "
        "to its columns' mean norm", "", "one or more values >= 0", _positive_numbers)
    bin_m: float = declare(0.001, "the periodogram's position bins", "m", "in [1e-6, 1] m",
                           ros_range=(1e-6, 1.0))
    stride: int = declare(16, "every n-th sample enters the least squares (f is "
                          "band-limited by Q; fewer samples than Nyquist's are unbiased)",
                          "", POSITIVE, positive)


class BasisFF:
    name = "basis_ff"
    n_samples = None  # any length

    def __init__(self, features: FeatureSettings, settings: BasisSettings = BasisSettings(),
                 axis: str = "x", design: FieldDesign | None = None):
        self.feature_settings, self.settings, self.axis = features, settings, axis
        self.features = PlanarFeatures(features)
        self.design = design or FieldDesign(self.features.n_base, len(self.features.axes),
                                            np.zeros((0, 2)), None, (0.0, 0.0), 1.0)
        self.coefficients = np.zeros(self.design.n_columns)
        self.ridge = BASE_RIDGE
        self.report: dict = {}

    @property
    def waves(self) -> np.ndarray:
        """The wavevectors (W, 2) [rad/m]."""
        return self.design.waves

    def predict(self, refs: dict[str, dict[str, np.ndarray]], axis: str | None = None
                ) -> np.ndarray:
        """Feedforward (n_t, n) [N] of this axis for references {axis: {signal: (n_t, n)}}."""
        base, x, y = self.features.signals(refs)
        return self.design.combine(base, x, y, self.coefficients)

    # ---- fitting -------------------------------------------------------------------
    def _ridges(self, design: FieldDesign, spline_ridge: float) -> np.ndarray:
        return np.concatenate([np.full(design.n_dense, BASE_RIDGE),
                               np.full(design.n_sparse, spline_ridge)])

    def _gram(self, design: FieldDesign, sig, F, stride: int) -> Gram:
        return Gram(design, stride).add(*sig, F)

    def fit(self, refs: dict, feedforward: np.ndarray, val: tuple[dict, np.ndarray] | None
            ) -> BasisFF:
        """Wavevectors, spline and ridge chosen on ``val`` (held-out references and
        signals; the fit tasks themselves when None), then the coefficients by least
        squares over both."""
        t0 = time.perf_counter()
        fit_sig = self.features.signals(refs)
        F = np.atleast_2d(feedforward)
        val_sig, Fv = (self.features.signals(val[0]), np.atleast_2d(val[1])) if val else (
            fit_sig, F)
        box = _box(fit_sig)
        design = FieldDesign(self.features.n_base, len(self.features.axes), np.zeros((0, 2)),
                             None, ((box[0] + box[1]) / 2, (box[2] + box[3]) / 2),
                             max(box[1] - box[0], box[3] - box[2], 1e-3) / 2)
        phases = {"signals": time.perf_counter() - t0}

        def done(phase: str) -> None:
            phases[phase] = time.perf_counter() - t0 - sum(phases.values())

        waves, search = self._search_waves(design, fit_sig, F, val_sig, Fv)
        done("search")
        waves, refined = self._refine_jointly(design.with_waves(waves), fit_sig, F)
        done("refinement")
        if self.settings.polish_rounds and len(waves) < self.settings.max_waves:
            more, polish = self._search_waves(design, fit_sig, F, val_sig, Fv, list(
                map(tuple, waves)), self.settings.polish_rounds)
            search += polish
            if len(more) > len(waves):
                waves, again = self._refine_jointly(design.with_waves(more), fit_sig, F,
                                                    iterations=2)
                refined += again
        done("polish")
        design, kept, wave_path = self._keep_waves(
            design.with_waves(waves).with_slopes(), fit_sig, F, val_sig, Fv)
        done("selection")
        design, (ridge, smoothing), spline_path, fit_gram, val_gram = self._choose_spline(
            design, box, fit_sig, F, val_sig, Fv)
        done("spline")
        gram = Gram.weighted_sum([fit_gram, val_gram], [1.0, 1.0]) if val else fit_gram
        self.design, self.ridge = design, ridge
        self.coefficients = gram.solve(np.arange(design.n_columns), self._ridges(design, ridge),
                                       _penalty(design, gram, smoothing))
        self.report = {
            "waves": [{"k_rad_per_m": [float(k[0]), float(k[1])],
                       "period_m": float(2 * np.pi / np.hypot(*k)),
                       "direction_deg": float(np.degrees(np.arctan2(k[1], k[0])))}
                      for k in design.waves],
            "search": search, "joint_refinement": refined, "selection": wave_path,
            "spline": spline_path,
            "spline_cell_m": design.grid.h if design.grid is not None else None,
            "spline_ridge": ridge, "spline_smoothing": smoothing,
            "columns": int(design.n_columns),
            "fit_samples": int(gram.n), "t_fit_s": time.perf_counter() - t0,
            "t_phases_s": phases}
        return self

    def _rows(self, design: FieldDesign, sig, i: int, thin: int = 1):
        """Task i's rows at the stride (times ``thin``): (base, x, y, x0, y0)."""
        base, x, y = sig
        sub = slice(None, None, self.settings.stride * thin)
        xs, ys = x[i, sub], y[i, sub]
        return base[i, sub], xs, ys, np.full(len(xs), x[i, 0]), np.full(len(xs), y[i, 0])

    def _search_waves(self, design: FieldDesign, sig, F, val_sig, Fv, waves=(),
                      rounds: int | None = None) -> tuple[list, list]:
        """Rounds (``rounds``, default the setting's) of periodogram peaks of the fit
        tasks' residual beside ``waves`` (none, or those a first search found, refined),
        refined; a peak joins
        when its columns, fitted on that residual, remove ``min_gain`` of the held-out
        tasks' residual too. Each round refits the dense columns with the waves so far and
        the smooth field (a spline of the coarsest resolution, by backfitting: the dense
        fit on F less the field, the field on what the dense fit leaves), so that a
        field with no period is not mistaken for waves."""
        s = self.settings
        box = _box(sig)
        h = m = max(s.spline_cells_m)
        spline = design.with_grid(SplineGrid.covering(
            (box[0] - m, box[1] + m, box[2] - m, box[3] + m), h))
        n_s = spline.n_sparse
        sparse = {}
        G_ss = np.zeros((n_s, n_s))
        for part, (sg, FF) in (("fit", (sig, F)), ("val", (val_sig, Fv))):
            sparse[part] = [spline.sparse(*self._rows(spline, sg, i)) for i in range(len(FF))]
        for cols, vals in sparse["fit"]:
            sparse_gram(G_ss, np.zeros(n_s), cols, vals, np.zeros(len(cols)))
        d_s = np.sqrt(np.maximum(np.diag(G_ss), max(np.max(np.diag(G_ss)), 1e-300) * 1e-14))
        A_ss = G_ss / np.outer(d_s, d_s) + SEARCH_RIDGE * np.eye(n_s)
        theta_s = np.zeros(n_s)
        waves = list(waves)
        first_waves = len(waves)
        rounds = s.rounds if rounds is None else rounds
        path = []
        for _round in range(rounds + 1):
            d = design.with_waves(waves)
            parts = {}
            for part, (sg, FF) in (("fit", (sig, F)), ("val", (val_sig, Fv))):
                parts[part] = [(self._rows(d, sg, i), FF[i, ::s.stride]) for i in range(len(FF))]
            for _sweep in range(1 if _round else 2):
                G, b = np.zeros((d.n_dense, d.n_dense)), np.zeros(d.n_dense)
                dense = {}
                for i, (rows, t) in enumerate(parts["fit"]):
                    D = d.dense(*rows)
                    dense[i] = D
                    G += D.T @ D
                    b += D.T @ (t - sparse_times(*sparse["fit"][i], theta_s))
                fit_gram = Gram(d, s.stride)
                fit_gram.G, fit_gram.b = G, b
                theta = fit_gram.solve(np.arange(d.n_dense))
                rhs = np.zeros(n_s)
                for i, (_rows, t) in enumerate(parts["fit"]):
                    rhs += sparse_transpose_times(*sparse["fit"][i], t - dense[i] @ theta, n_s)
                theta_s = np.linalg.solve(A_ss, rhs / d_s) / d_s
            samples = self._samples(d, parts["fit"], sparse["fit"], dense, theta, theta_s)
            held = self._samples(d, parts["val"], sparse["val"], None, theta, theta_s)
            path.append({"rms_N": float(np.sqrt(np.mean(samples.r ** 2))),
                         "val_rms_N": float(np.sqrt(np.mean(held.r ** 2))), "peaks": []})
            if _round == rounds or len(waves) >= s.max_waves:
                break
            found = self._new_peaks(samples, held, waves, design.center,
                                    combinations=first_waves > 0)
            path[-1]["peaks"] = [{"k": list(p.k), "period_m": p.period_m, "gain": p.gain}
                                 for p in found]
            if not found:
                break
            waves += [p.k for p in found]
        return waves, path

    def _new_peaks(self, samples: Samples, held: Samples, waves: list, center,
                   combinations: bool = False) -> list:
        """The periodogram's largest peaks of the fit residual ``samples`` away from the
        ``waves`` so far, refined (and with ``combinations`` the waves' sums, differences
        and doubles, ``wave_search.wave_combinations``: where a product of two periodic
        terms puts its power, which the periodogram of a residual this close to the noise
        may not show above it), kept where they lower the held-out residual ``held`` by
        ``min_gain`` and are distinct; the strongest first, up to ``max_waves``."""
        s = self.settings
        k_range = (2 * np.pi / s.period_range_m[1], 2 * np.pi / s.period_range_m[0])
        kx, ky, power = periodogram(samples, s.bin_m)
        step = float(kx[1] - kx[0])
        thinned = samples.every(max(len(samples.r) // REFINE_SAMPLES, 1))
        found: list[Peak] = []
        candidates = [refine(thinned, k, center, iterations=4, max_step=step).k for k in
                      peaks(kx, ky, power, s.peaks_per_round, k_range, waves, 2 * step)]
        if combinations:   # (sums of refined wavevectors: the joint refinement's to polish)
            candidates += wave_combinations(waves[:COMBINED_WAVES], k_range)
        gains = [Peak(k, held_out_gain(samples, held, k, center)) for k in candidates]
        for peak in sorted(gains, key=lambda p: -p.gain):   # of two alike, the better
            if peak.gain >= s.min_gain and all(
                    min(np.hypot(peak.k[0] - q[0], peak.k[1] - q[1]),
                        np.hypot(peak.k[0] + q[0], peak.k[1] + q[1])) > 2 * step
                    for q in waves + [p.k for p in found]):
                found.append(peak)
        return found[:max(s.max_waves - len(waves), 0)]

    def _samples(self, d: FieldDesign, parts, sparse, dense, theta, theta_s) -> Samples:
        """The residual after the dense columns and the field, and what the search reads."""
        out = []
        for i, (rows, t) in enumerate(parts):
            D = dense[i] if dense is not None else d.dense(*rows)
            r = t - D @ theta - sparse_times(*sparse[i], theta_s)
            base, xs, ys, x0, y0 = rows
            out.append((r, base[:, [channel(a, k) for a in range(2) for k in MODULATED]], xs,
                        ys, x0, y0, np.full(len(xs), i)))
        return Samples(*(np.concatenate([o[j] for o in out]) for j in range(7)))

    def _refine_jointly(self, design: FieldDesign, sig, F, iterations: int = 3
                        ) -> tuple[np.ndarray, list]:
        """Every wavevector and every coefficient at once by Gauss-Newton on the fit
        tasks (a wave found early was refined beside waves not yet in the model): each
        step solves for the coefficients' and the wavevectors' changes together, at most
        a quarter of a periodogram bin of a 0.5 m stroke; one pass over about
        ``JOINT_SAMPLES`` of the rows each (a few wavevectors need no more)."""
        s = self.settings
        waves = np.array(design.waves, dtype=float).reshape(-1, 2)
        path = []
        if not len(waves):
            return waves, path
        thin = max(1, F.size // s.stride // JOINT_SAMPLES)
        step_limit = 2 * np.pi / 0.5 / 4
        theta, previous = None, waves
        for iteration in range(iterations + 1):
            d = design.with_waves(waves)
            m, n_w = d.n_dense, len(waves)
            G = np.zeros((m + 2 * n_w, m + 2 * n_w))
            b = np.zeros(m + 2 * n_w)
            yy, n = 0.0, 0
            for i in range(len(F)):
                rows = self._rows(d, sig, i, thin)
                t = F[i, ::s.stride * thin]
                D = d.dense(*rows)
                J = d.wave_jacobian(*rows, theta) if theta is not None else np.zeros(
                    (len(t), 2 * n_w))
                A = np.concatenate([D, J], axis=1)
                G += A.T @ A
                b += A.T @ t
                yy, n = yy + float(t @ t), n + len(t)
            gram = Gram(d, s.stride)
            gram.G, gram.b, gram.yy, gram.n = G[:m, :m], b[:m], yy, n
            cols = np.arange(m)
            fitted = gram.solve(cols)
            path.append({"rms_N": gram.rms(cols, fitted)})
            if theta is not None:
                # the step from theta: [D J] [d_theta; d_k] ~ t - D theta
                scale = np.sqrt(np.maximum(np.diag(G), 1e-300))
                rhs = b - G[:, :m] @ theta
                delta = np.linalg.lstsq(G / np.outer(scale, scale) + 1e-12 * np.eye(len(b)),
                                        rhs / scale, rcond=None)[0] / scale
                dk = delta[m:].reshape(n_w, 2)
                biggest = float(np.max(np.hypot(dk[:, 0], dk[:, 1])))
                if biggest > step_limit:
                    dk *= step_limit / biggest
                path[-1]["largest_step_rad_per_m"] = min(biggest, step_limit)
                if len(path) > 1 and path[-1]["rms_N"] > path[-2]["rms_N"]:
                    waves = previous       # the last step made it worse: keep the one before
                    break
                if iteration == iterations or biggest < 1e-4:
                    break
                previous = waves
                waves = waves + dk
            theta = fitted
        return waves, path

    def _keep_waves(self, design: FieldDesign, fit_sig, F, val_sig, Fv):
        """The waves by forward selection on the held-out tasks: each step adds the wave
        whose columns (fitted on the fit tasks) lower the held-out error most; then the
        fewest whose held-out error is within ``keep_tolerance`` of the best."""
        s = self.settings
        fit = self._gram(design, fit_sig, F, s.stride)
        val = self._gram(design, val_sig, Fv, s.stride)
        head = np.arange(design.n_base + design.n_dynamic)

        def error(order: list[int]) -> float:
            cols = np.concatenate([head] + [design.wave_columns(w) for w in order])
            return val.rms(cols, fit.solve(cols))

        order: list[int] = []
        errors = [error(order)]
        left = list(range(len(design.waves)))
        while left:
            trials = [error(order + [w]) for w in left]
            order.append(left.pop(int(np.argmin(trials))))
            errors.append(min(trials))
        best = min(errors)
        keep = next(n for n, e in enumerate(errors) if e <= best * (1 + s.keep_tolerance))
        chosen = design.with_waves(design.waves[order[:keep]])
        path = [{"waves": n, "val_rms_N": e} for n, e in enumerate(errors)]
        return chosen, keep, path

    def _choose_spline(self, design: FieldDesign, box, fit_sig, F, val_sig, Fv):
        """No spline, or one of the nested grids of ``spline_cells_m`` (the finest, and
        twice, four times ... its cell, up to the coarsest) with one of the ridges or one
        of the roughness penalties: the lowest held-out error, a simpler one within
        ``keep_tolerance`` of it. One Gram per set, on the finest grid: a coarser grid's
        is R^T G R (spline_field.refinement). Returns (design, (ridge, smoothing), path,
        the fit and held-out Grams of it)."""
        s = self.settings
        coarse_h, fine_h = max(s.spline_cells_m), min(s.spline_cells_m)
        levels = max(int(round(np.log2(coarse_h / fine_h))), 0) + 1
        margin = coarse_h / 2
        grids = [SplineGrid.covering((box[0] - margin, box[1] + margin, box[2] - margin,
                                      box[3] + margin), coarse_h)]
        maps = [np.eye(grids[0].n_nodes)]              # coarse level -> finest nodes
        for _ in range(levels - 1):
            fine, R = refinement(grids[-1])
            grids.append(fine)
            maps = [R @ m for m in maps] + [np.eye(fine.n_nodes)]
        finest = design.with_grid(grids[-1])
        fit = self._gram(finest, fit_sig, F, s.stride)
        val = self._gram(finest, val_sig, Fv, s.stride)
        nd = design.n_dense
        path, best = [], None
        for level in [None, *range(levels)]:
            if level is None:
                d, P = design, None
            else:
                d = design.with_grid(grids[level])
                P = np.zeros((finest.n_columns, d.n_columns))
                P[:nd, :nd] = np.eye(nd)
                P[nd:, nd:] = np.kron(maps[level], np.eye(d.per_node))
            f_g, v_g = (_project(g, d, P) for g in (fit, val))
            tried: dict = {}

            def error_of(ridge, smoothing, d=d, f_g=f_g, v_g=v_g, tried=tried) -> float:
                nonlocal best
                if (ridge, smoothing) not in tried:
                    cols = np.arange(d.n_columns)
                    error = v_g.rms(cols, f_g.solve(cols, self._ridges(d, ridge),
                                                    _penalty(d, f_g, smoothing)))
                    tried[ridge, smoothing] = error
                    path.append({"cell_m": d.grid.h if d.grid else None, "ridge": ridge,
                                 "smoothing": smoothing, "val_rms_N": error})
                    if best is None or error < best[0] * (1 - s.keep_tolerance):
                        best = (error, d, (ridge, smoothing), f_g, v_g)
                return tried[ridge, smoothing]

            if level is None:
                error_of(BASE_RIDGE, 0.0)
                continue
            for r in s.spline_ridges:
                error_of(r, 0.0)
            # the roughness penalties of the accelerations' fields (a) and of the static
            # one (s) by coordinate descent over their candidates: a with s at the
            # middle one, s with the best a, a again with the best s
            grid = s.spline_smoothing
            pair = [grid[len(grid) // 2]] * 2
            for which in (0, 1, 0):
                scores = []
                for value in grid:
                    trial = list(pair)
                    trial[which] = value
                    scores.append(error_of(SMOOTH_RIDGE, (trial[0],) * d.n_axes
                                           + (trial[1],)))
                pair[which] = grid[int(np.argmin(scores))]
        return best[1], best[2], path, best[3], best[4]

    # ---- refits in service -------------------------------------------------------------
    def _dense_design(self) -> FieldDesign:
        return self.design.with_grid(None)

    def task_gram(self, refs: dict, feedforward: np.ndarray) -> Gram:
        """The Gram (X^T X, X^T f, f^T f, samples) of the tasks ``refs``, ``feedforward``
        (n_t, n) [N] with these dense columns, f less this model's smooth field: what
        ``refit`` sums (a refit keeps the field the training learned over the stroke,
        and re-solves the rest)."""
        base, x, y = self.features.signals(refs)
        field = self.design.combine(base, x, y, self._field_only())
        return self._gram(self._dense_design(), (base, x, y),
                          np.atleast_2d(feedforward) - field, self.settings.stride)

    def _field_only(self) -> np.ndarray:
        theta = np.zeros_like(self.coefficients)
        theta[self.design.n_dense:] = self.coefficients[self.design.n_dense:]
        return theta

    def refit(self, grams: list[Gram], weights, prior=None) -> BasisFF:
        """A copy with these columns and the dense coefficients re-solved by weighted
        least squares from the tasks' ``task_gram``s (closed form: milliseconds once the
        Grams are known),

            min sum_i w_i ||X_i theta - f_i||^2 + sum_c p_c (theta_c - theta_now_c)^2,

        ``prior`` (p_c per dense column, None: 0) holding each coefficient near this
        model's where the tasks do not tell it."""
        weights = np.asarray(weights, dtype=float)
        if len(grams) != len(weights) or not len(grams):
            raise ValueError(f"refit: {len(grams)} task Grams and {len(weights)} weights")
        new = BasisFF(self.feature_settings, self.settings, self.axis, self.design)
        new.ridge = self.ridge
        nd = self.design.n_dense
        total = Gram.weighted_sum(grams, weights)
        if prior is not None:
            total.G = total.G + np.diag(prior)
            total.b = total.b + prior * self.coefficients[:nd]
        new.coefficients = self.coefficients.copy()
        new.coefficients[:nd] = total.solve(np.arange(nd), BASE_RIDGE)
        new.report = {**self.report, "refit_tasks": int(len(weights)),
                      "refit_weight": float(weights.sum())}
        return new

    def task_sse(self, gram: Gram) -> float:
        """||X theta - f||^2 [N^2] of this model over the tasks of ``gram``."""
        return gram.sse(np.arange(gram.G.shape[0]), self.coefficients[:gram.G.shape[0]])

    # ---- what it learned ---------------------------------------------------------------
    def field(self, signal: str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The learned position dependence of one modulated signal (``acceleration_x``,
        ``velocity_y``, ...) or of the static force (``static``) at positions x, y [m]:
        its coefficients' sum over the monomials, the waves' cos and sin and the spline's
        nodes [N per unit of the signal, or N]."""
        d, theta = self.design, self.coefficients
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        n_mod = len(MODULATED) * d.n_axes
        names = [f"{k}_{a}" for a in self.features.axes for k in MODULATED]
        qx, qy = (x - d.center[0]) / d.scale, (y - d.center[1]) / d.scale
        mono = np.stack([qx**a * qy**b for a, b in MONOMIALS])
        low = theta[d.n_base:d.n_base + d.n_dynamic]
        n_dyn = 2 * len(DYNAMIC) * d.n_axes
        acc = low[n_dyn:n_dyn + d.n_axes * len(MONOMIALS)].reshape(d.n_axes, -1)
        out = np.zeros(x.shape)
        if signal == "static":
            out = out + np.tensordot(low[n_dyn + acc.size:], mono, axes=1)
        elif signal.startswith("acceleration_"):
            out = out + np.tensordot(acc[self.features.axes.index(signal.split("_")[1])],
                                     mono, axes=1)
        for w, (kx, ky) in enumerate(d.waves):
            c = theta[d.wave_columns(w)]
            phase = kx * x + ky * y
            if signal == "static":
                amplitudes = [(qx**a * qy**b, 2 * n_mod + 2 * j)
                              for j, (a, b) in enumerate(STATIC_SLOPES[:d.n_slopes])]
            else:
                amplitudes = [(1.0, names.index(signal))]
            for a, i in amplitudes:
                j = i + 1 if signal == "static" else n_mod + i
                out = out + a * (c[i] * np.cos(phase) + c[j] * np.sin(phase))
        if d.grid is not None:
            per = d.per_node
            nodes = theta[d.n_dense:].reshape(-1, per)
            spline = [f"acceleration_{a}" for a in self.features.axes]
            if signal == "static":
                out = out + d.grid.evaluate(nodes[:, per - 1], x, y)
            elif signal in spline:
                out = out + d.grid.evaluate(nodes[:, spline.index(signal)], x, y)
        return out

    def base_coefficient(self, name: str) -> float:
        """The coefficient of an unmodulated base column (``acceleration_x``, ...)."""
        return float(self.coefficients[self.features.base_names().index(name)])

    # ---- files ---------------------------------------------------------------------
    def spec(self) -> dict:
        return {**asdict(self.feature_settings), "settings": asdict(self.settings),
                "axis": self.axis, "ridge": self.ridge, **self.design.spec()}

    @classmethod
    def from_spec(cls, spec: dict) -> BasisFF:
        """From a spec the loader checked (``student_api.loader``)."""
        features = FeatureSettings.from_spec(spec)
        columns = PlanarFeatures(features)
        grid = SplineGrid.from_spec(spec["grid"]) if spec.get("grid") is not None else None
        design = FieldDesign(columns.n_base, len(columns.axes),
                             np.asarray(spec["waves"], dtype=float).reshape(-1, 2), grid,
                             tuple(float(c) for c in spec["center"]), float(spec["scale"]),
                             bool(spec["sloped"]))
        student = cls(features, spec["settings"], str(spec["axis"]), design)
        student.ridge = float(spec["ridge"])
        return student

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        return {f"{prefix}.coefficients": torch.as_tensor(self.coefficients)}

    def load_tensors(self, tensors: dict[str, torch.Tensor], prefix: str) -> None:
        self.coefficients = tensors[f"{prefix}.coefficients"].numpy()
        expected = self.design.n_columns
        if self.coefficients.shape != (expected,):
            raise ValueError(f"{prefix}.coefficients: shape {tuple(self.coefficients.shape)}, "
                             f"expected ({expected},)")


def _penalty(design: FieldDesign, gram: Gram, smoothing) -> np.ndarray | None:
    """The roughness penalty of the spline columns (spline_field.roughness), for each of
    a node's signals (the accelerations it multiplies, the static force) ``smoothing``
    (one value, or one per signal) times the mean squared norm of that signal's columns
    in ``gram``; None without."""
    if design.grid is None or not np.any(smoothing):
        return None
    nd, per = design.n_dense, design.per_node
    norms = np.diag(gram.G)[nd:].reshape(-1, per)
    weights = np.broadcast_to(np.asarray(smoothing, dtype=float), (per,)) * np.maximum(
        norms.mean(axis=0), 1e-300)
    return np.kron(roughness(design.grid), np.diag(weights))


def _project(gram: Gram, design: FieldDesign, P: np.ndarray | None) -> Gram:
    """The Gram of ``design`` whose columns are ``gram``'s times P (None: its first
    design.n_columns columns)."""
    out = Gram(design, gram.stride)
    if P is None:
        cols = np.arange(design.n_columns)
        out.G, out.b = gram.G[np.ix_(cols, cols)].copy(), gram.b[cols].copy()
    else:
        out.G, out.b = P.T @ gram.G @ P, P.T @ gram.b
    out.yy, out.n = gram.yy, gram.n
    return out


def _box(sig) -> tuple[float, float, float, float]:
    """The box of the positions of signals (base, x, y)."""
    _, x, y = sig
    return float(x.min()), float(x.max()), float(y.min()), float(y.max())


# ---- training (registered in registry.py) -------------------------------------------
def dataset_features(ctx: FitContext) -> FeatureSettings:
    """The model's sample time and delay and the expert's Q, which the columns pass as
    the expert's signal did (the nets that use basis_ff's positions keep them too)."""
    s = ctx.settings
    missing = [k for k in ("q_cutoff_hz", "q_order") if getattr(s, k) is None]
    if missing:
        raise ValueError(f"basis_ff: the dataset's manifest has no {', '.join(missing)} "
                         "(the expert's Q, which the basis signals pass as its signal did)")
    return FeatureSettings(float(s.sample_time), int(s.delay_samples), float(s.q_cutoff_hz),
                           int(s.q_order))


def fit_basis(ctx: FitContext) -> BasisFF:
    t0 = time.perf_counter()
    basis = BasisFF(dataset_features(ctx), ctx.cfg.basis_ff, ctx.axis)
    basis.fit(*ctx.part(ctx.fit), ctx.held_out())
    ctx.log("basis_ff", time.perf_counter() - t0, **basis.report)
    return basis


LEARNED = {**FEATURES, "ridge": ("float", 0.0, 1e6), "axis": ("axis",),
           "waves": ("wavevectors",), "grid": ("grid",), "center": ("pair",),
           "scale": ("float", 1e-9, 1e3), "sloped": ("bool",)}
KIND = StudentKind("basis_ff", "basis functions of every axis, modulated by fields of the "
                   "position: wavevectors of any direction and period found in the data, "
                   "and splines over the stroke", fit_basis,
                   loader("basis_ff", BasisFF, LEARNED, BasisSettings), BasisSettings)
