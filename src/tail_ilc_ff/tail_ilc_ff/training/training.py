"""Training every student from an expert dataset, and the metrics of paper Table II.

T_train, T_predict (one sample and the full signal), e_train and e_test (eta, eq. 16:
mean_i ||f_i - f_hat_i||_2 over ``eval_trajectories`` random tasks of each set, in N,
beside the per-sample rms and the mean square of the same error), and the peak tracking
error (m) of the applied policies run through the simulator core, every axis of a task
at once with the policy's feedforward of each. The default policy of the models is the
applied policy with the lowest median peak tracking error on the choice split of the
training set: tasks no student fitted on or chose anything on (the students' own choices
are made on the selection split), and never a set the report evaluates.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from expert_dataset.dataset import ExpertDataset
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import MMPAParameters
from tail_ilc_common.threads import compute_threads
from tail_ilc_core.trajectory import AXES, windows_mask
from tail_ilc_ff.models.model import FeedforwardModel
from tail_ilc_ff.models.model_config import ModelConfig
from tail_ilc_ff.models.novelty import NoveltyModel
from tail_ilc_ff.students.dpca import DPCA
from tail_ilc_ff.students.registry import REGISTRY, STUDENTS
from tail_ilc_ff.students.student_api import FitContext, eta, take
from tail_ilc_ff.training.training_config import TrainingConfig

__all__ = ["eta", "split", "train_students", "prediction_errors",
           "prediction_times", "tracking_errors", "axis_metrics", "choose_default"]


def split(n_t: int, cfg: TrainingConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(fit, selection, choice) indices, disjoint and seeded: ``validation_fraction``
    of the tasks for the students' choices (pitch, basis, resolution, early stopping),
    ``choice_fraction`` for choosing the default policy and judging it; each at least
    one task when its fraction is > 0, the fit at least two."""
    order = np.random.default_rng(cfg.seed).permutation(n_t)
    counts = []
    for fraction in (cfg.validation_fraction, cfg.choice_fraction):
        n = int(round(fraction * n_t))
        counts.append(max(1, n) if fraction > 0 else 0)
    n_val, n_choice = counts
    if n_t - n_val - n_choice < 2:
        raise ValueError(f"{n_t} tasks leave {n_t - n_val - n_choice} to fit on after "
                         f"validation_fraction {cfg.validation_fraction} and choice_fraction "
                         f"{cfg.choice_fraction}; at least 2 are needed")
    return (np.sort(order[n_val + n_choice:]), np.sort(order[:n_val]),
            np.sort(order[n_val:n_val + n_choice]))


def train_students(data: ExpertDataset, cfg: TrainingConfig, model_config: ModelConfig,
                   progress=None, which=STUDENTS) -> tuple[FeedforwardModel, dict]:
    """The DPCA bases and every student of ``which`` (in registry order) of the axis
    ``model_config.axis`` from the tasks that learned it; the default policy is set
    by ``choose_default``."""
    axis = model_config.axis
    n_t = len(data.records)
    if n_t < 4:
        raise ValueError(f"dataset has {n_t} tasks of axis {axis}; at least 4 are needed")
    unknown = sorted(set(which) - set(STUDENTS))
    if unknown or not which:
        raise ValueError(f"policy: unknown students {unknown}; choose from {', '.join(STUDENTS)}")
    fit, val, choice = split(n_t, cfg)
    refs, F = data.task_signals(), data.stack("learned", axis)
    R = refs[axis]["position"]
    dpca_r = DPCA(R[fit].T, max_components=cfg.max_n_l)
    dpca_f = DPCA(F[fit].T, max_components=cfg.max_n_l)
    n_l_r = cfg.n_l or dpca_r.choose_n_l(R[fit], cfg.reconstruction_tolerance)
    n_l_f = cfg.n_l or dpca_f.choose_n_l(F[fit], cfg.reconstruction_tolerance)
    n_l_r, n_l_f = min(n_l_r, dpca_r.n_components), min(n_l_f, dpca_f.n_components)
    report = {"n_l_r": n_l_r, "n_l_f": n_l_f, "n_fit": len(fit), "n_val": len(val),
              "val_ids": [data.records[i].id for i in val],
              "choice_ids": [data.records[i].id for i in choice],
              "reconstruction_r": dpca_r.reconstruction_curve(R[fit]).tolist(),
              "reconstruction_f": dpca_f.reconstruction_curve(F[fit]).tolist(),
              "reconstruction_f_val": (dpca_f.reconstruction_curve(F[val]).tolist()
                                       if len(val) else []),
              "curves": {}, "t_train_s": {}}

    def on_epoch(name, total):
        if progress is None:
            return None
        bar = progress(name, total)
        return lambda epoch, loss, val_loss: bar(epoch, loss, val_loss)

    ctx = FitContext(cfg, model_config, refs, F, fit, val, dpca_r, n_l_r, dpca_f, n_l_f,
                     on_epoch, report=report)
    for name in STUDENTS:
        if name in which:
            ctx.trained[name] = REGISTRY[name].fit(ctx)
    novelty = NoveltyModel.fit(take(refs, fit), cfg.novelty_margin, cfg.novelty_place_margin,
                               coverage_cell=cfg.novelty_coverage_cell,
                               coverage_tolerance=cfg.novelty_coverage_tolerance)
    config = replace(model_config, n_l_r=int(n_l_r), n_l_f=int(n_l_f), training=cfg.as_dict())
    return FeedforwardModel(config, dpca_r, dpca_f, dict(ctx.trained), novelty), report


def prediction_errors(model: FeedforwardModel, data: ExpertDataset, n: int, seed: int
                      ) -> dict[str, dict[str, float]]:
    """Per student, over ``n`` random tasks of ``data``: eta (eq. 16, the mean 2-norm
    over the whole signal) [N], the per-sample rms [N] and the mean square [N^2] of
    f_i - f_hat_i of the model's axis."""
    idx = np.sort(np.random.default_rng(seed).permutation(len(data.records))[:n])
    refs, F = data.task_signals(idx), data.stack("learned", model.config.axis)[idx]
    out = {}
    for name in model.students:
        pred = model.predict(name, refs)
        err = F - pred
        out[name] = {"eta_N": eta(F, pred), "rms_N": float(np.sqrt(np.mean(err**2))),
                     "mean_square_N2": float(np.mean(err**2))}
    return out


def fresh_copy(refs: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
    """The references {axis: {signal: array}} in new arrays."""
    return {a: {k: v.copy() for k, v in signals.items()} for a, signals in refs.items()}


def prediction_times(model: FeedforwardModel, data: ExpertDataset, repeat: int = 20
                     ) -> dict[str, dict[str, float]]:
    """T_predict of every policy: the full signal, and per sample (full / n_d), with one
    compute thread as the server runs them (compute_threads: 1). Each call gets a fresh
    copy of the references, as each request brings its own (the features of the last
    references are kept for the other axis of the same request: planar_features.py)."""
    refs = data.task_signals([0])
    n_d = data.records[0].n_samples
    out = {}
    with compute_threads(1):
        for name in model.policies:
            model.predict(name, fresh_copy(refs))
            times = []
            for _ in range(repeat):
                request = fresh_copy(refs)
                t0 = time.perf_counter()
                model.predict(name, request)
                times.append(time.perf_counter() - t0)
            full = float(np.median(times))
            out[name] = {"full_signal_s": full, "per_sample_s": full / n_d}
    return out


def tracking_errors(models: dict[str, FeedforwardModel], data: ExpertDataset, ids: list[str],
                    policies: list[str], plant: MMPAParameters, seed: int
                    ) -> dict[str, list[float]]:
    """Peak error [m] in the scanning windows of the tasks ``ids`` over their axes, of
    each applied policy, every axis of a task with that policy of its model, through the
    simulator core of ``plant``, the same noise for every policy on a task; 'ilc' is the
    expert's own result."""
    sim = ClosedLoopSimulator(plant)
    tasks = data.subset(ids)
    out = {name: [] for name in policies}
    out["ilc"] = [r.final_peak_error for r in tasks.records]
    for row, rec in enumerate(tasks.records):
        refs = tasks.task_signals([row])
        window = windows_mask(rec.n_samples, rec.sample_time, rec.windows())
        positions = {AXES.index(a): rec.references[a].position for a in rec.axes}
        for name in policies:
            forces = {AXES.index(a): models[a].predict(name, refs)[0] for a in rec.axes}
            _, metrics = sim.task_trial(positions, forces, window, seed + row)
            out[name].append(max(m.peak_error_constant_velocity for m in metrics.values()))
    return out


def axis_metrics(model: FeedforwardModel, data: ExpertDataset, test: ExpertDataset | None,
                 cfg: TrainingConfig) -> dict:
    """Table II's prediction metrics of one axis: T_predict, e_train, e_test, novelty."""
    n, seed = cfg.eval_trajectories, cfg.tracking_seed
    metrics = {"T_predict": prediction_times(model, data),
               "e_train": prediction_errors(model, data, n, seed + 1),
               "novelty_train": model.novelty_score(data.task_signals()).tolist()}
    if test is not None:
        metrics["e_test"] = prediction_errors(model, test, n, seed + 3)
        metrics["novelty_test"] = model.novelty_score(test.task_signals()).tolist()
    for key in ("e_train", "e_test"):   # the paper's Table II names: eta alone
        if key in metrics:
            metrics[f"{key}_N"] = {s: v["eta_N"] for s, v in metrics[key].items()}
    return metrics


def choose_default(models: dict[str, FeedforwardModel], sets: dict[str, tuple],
                   cfg: TrainingConfig, plant: MMPAParameters) -> dict:
    """Peak tracking of every applied policy on each named set of tasks (``sets``: name
    -> (dataset, ids)), and the models' default: the lowest median on ``held_out``
    (the validation split; the training tasks when there is none)."""
    policies = next(iter(models.values())).applied_policies
    n, seed = cfg.eval_trajectories, cfg.tracking_seed
    out = {}
    for name, parts in sets.items():
        table: dict[str, list[float]] = {}
        for data, ids in parts:
            draw = np.random.default_rng(seed + 2).permutation(len(ids))
            chosen = [ids[i] for i in sorted(draw[:n])] if name != "held_out" else list(ids)
            for policy, values in tracking_errors(models, data, chosen, policies, plant,
                                                  50_000).items():
                table.setdefault(policy, []).extend(values)
        if not table.get("ilc"):
            continue
        out[f"peak_tracking_{name}_m"] = {p: float(np.mean(v)) for p, v in table.items()}
        out[f"peak_tracking_{name}_median_m"] = {p: float(np.median(v))
                                                  for p, v in table.items()}
        out[f"peak_tracking_{name}_p90_m"] = {p: float(np.percentile(v, 90))
                                               for p, v in table.items()}
    chosen_on = "held_out" if "peak_tracking_held_out_median_m" in out else "train"
    medians = out[f"peak_tracking_{chosen_on}_median_m"]
    best = min(policies, key=lambda p: medians[p])
    for model in models.values():
        model.config = replace(model.config, default_policy=best)
    out["default_policy"] = {"policy": best, "chosen_on": chosen_on,
                             "median_peak_m": medians[best]}
    out["quality"] = quality(best, medians[best], medians["ilc"], chosen_on,
                             cfg.warn_factor)
    return out


def quality(policy: str, median_m: float, expert_m: float, chosen_on: str,
            factor: float) -> dict:
    """How the default tracks against the expert's converged error on the tasks it was
    chosen on: the ratio, and a warning (one line) when it is more than ``factor`` x."""
    ratio = median_m / expert_m if expert_m > 0 else None
    where = "held-out training tasks" if chosen_on == "held_out" else "training tasks"
    warning = ""
    if ratio is not None and ratio > factor:
        warning = (f"WARNING: the default {policy} tracks {ratio:.3g}x the expert's "
                   f"converged error on the {where} (median peak {median_m * 1e9:.3g} nm "
                   f"against {expert_m * 1e9:.3g} nm; more than {factor:g}x): the students "
                   "do not hold what the stage does")
    return {"policy": policy, "to_expert": ratio, "factor": factor, "warning": warning}
