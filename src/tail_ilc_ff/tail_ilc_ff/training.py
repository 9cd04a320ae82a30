"""Training every student from an expert dataset, and the metrics of paper Table II.

T_train, T_predict (one sample and the full signal), e_train and e_test (eta, eq. 16:
mean_i ||f_i - f_hat_i||_2 over ``eval_trajectories`` random trajectories of each set,
in N, beside the per-sample rms and the mean square of the same error), and the peak
tracking error (m) of the applied policies run through the simulator core. The default
policy of the model is the applied policy with the lowest median peak tracking error on
held-out trajectories (the test set, or the held-out part of the training set).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import yaml

from ilc_expert.dataset import SIGNALS, ExpertDataset
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import MMPAParameters
from tail_ilc_common.threads import compute_threads
from tail_ilc_common.trajectory import AXES, constant_velocity_mask
from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.model import FeedforwardModel
from tail_ilc_ff.novelty import NoveltyModel
from tail_ilc_ff.students import REGISTRY, STUDENTS, FitContext, eta

__all__ = ["TrainingConfig", "eta", "signals_of", "train_students", "prediction_errors",
           "prediction_times", "tracking_errors", "evaluate"]


@dataclass(frozen=True)
class TrainingConfig:
    """The settings of ``config/train.yaml`` (the one place their values live)."""

    reconstruction_tolerance: float
    n_l: int
    max_n_l: int
    tail_hidden: tuple
    tail_epochs: int
    tail_batch: int
    learning_rate: float
    nn_hidden: tuple
    nn_epochs: int
    nn_batch: int
    ridge_alphas: tuple
    lti_taps: int
    lti_ridge: float
    basis_pitch_range_m: tuple
    basis_max_harmonics: int
    basis_candidates: int
    novelty_margin: float
    novelty_percentile: float
    novelty_range_margin: float
    novelty_floor: float
    validation_fraction: float
    eval_trajectories: int
    tracking_seed: int
    seed: int

    @classmethod
    def from_yaml(cls, path: str | Path, **overrides) -> TrainingConfig:
        values = yaml.safe_load(Path(path).read_text()) or {}
        values.update({k: v for k, v in overrides.items() if v is not None})
        names = {f.name for f in fields(cls)}
        unknown, missing = sorted(set(values) - names), sorted(names - set(values))
        if unknown or missing:
            raise ValueError(f"{path}: unknown training settings {unknown}, missing {missing}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


def signals_of(data: ExpertDataset, idx) -> dict[str, np.ndarray]:
    return {k: data.stack(k)[idx] for k in SIGNALS}


def split(n_t: int, cfg: TrainingConfig) -> tuple[np.ndarray, np.ndarray]:
    """(fit, held-out) indices: ``validation_fraction`` of the trajectories, seeded."""
    order = np.random.default_rng(cfg.seed).permutation(n_t)
    n_val = int(round(cfg.validation_fraction * n_t))
    if cfg.validation_fraction > 0:
        n_val = max(1, n_val)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def train_students(data: ExpertDataset, cfg: TrainingConfig, model_config: dict,
                   progress=None, which=STUDENTS) -> tuple[FeedforwardModel, dict]:
    """The DPCA bases and every student of ``which`` (in registry order) from a dataset
    of one axis; the model's default policy is set by ``evaluate``."""
    n_t = len(data.records)
    if n_t < 4:
        raise ValueError(f"dataset has {n_t} trajectories; at least 4 are needed")
    unknown = sorted(set(which) - set(STUDENTS))
    if unknown or not which:
        raise ValueError(f"policy: unknown students {unknown}; choose from {', '.join(STUDENTS)}")
    fit, val = split(n_t, cfg)
    sig, F = signals_of(data, slice(None)), data.stack("learned")
    R = sig["position"]
    dpca_r = DPCA(R[fit].T, max_components=cfg.max_n_l)
    dpca_f = DPCA(F[fit].T, max_components=cfg.max_n_l)
    n_l_r = cfg.n_l or dpca_r.choose_n_l(R[fit], cfg.reconstruction_tolerance)
    n_l_f = cfg.n_l or dpca_f.choose_n_l(F[fit], cfg.reconstruction_tolerance)
    n_l_r, n_l_f = min(n_l_r, dpca_r.n_components), min(n_l_f, dpca_f.n_components)
    report = {"n_l_r": n_l_r, "n_l_f": n_l_f, "n_fit": len(fit), "n_val": len(val),
              "val_ids": [data.records[i].id for i in val],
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

    ctx = FitContext(cfg, model_config, sig, F, fit, val, dpca_r, n_l_r, dpca_f, n_l_f,
                     on_epoch, report=report)
    for name in STUDENTS:
        if name in which:
            ctx.trained[name] = REGISTRY[name].fit(ctx)
    novelty = NoveltyModel.fit(dpca_r, n_l_r, {k: v[fit] for k, v in sig.items()},
                               cfg.reconstruction_tolerance, cfg.novelty_margin,
                               cfg.novelty_percentile, cfg.novelty_range_margin,
                               cfg.novelty_floor)
    config = {**model_config, "n_l_r": n_l_r, "n_l_f": n_l_f, "training": cfg.as_dict()}
    return FeedforwardModel(config, dpca_r, dpca_f, dict(ctx.trained), novelty), report


def prediction_errors(model: FeedforwardModel, data: ExpertDataset, n: int, seed: int
                      ) -> dict[str, dict[str, float]]:
    """Per student, over ``n`` random trajectories of ``data``: eta (eq. 16, the mean
    2-norm over the whole signal) [N], the per-sample rms [N] and the mean square [N^2]
    of f_i - f_hat_i."""
    idx = np.sort(np.random.default_rng(seed).permutation(len(data.records))[:n])
    sig, F = signals_of(data, idx), data.stack("learned")[idx]
    out = {}
    for name in model.students:
        pred = model.predict(name, sig)
        err = F - pred
        out[name] = {"eta_N": eta(F, pred), "rms_N": float(np.sqrt(np.mean(err**2))),
                     "mean_square_N2": float(np.mean(err**2))}
    return out


def prediction_times(model: FeedforwardModel, data: ExpertDataset, repeat: int = 20
                     ) -> dict[str, dict[str, float]]:
    """T_predict of every policy: the full signal, and per sample (full / n_d), with one
    compute thread as the server runs them (compute_threads: 1)."""
    sig = signals_of(data, [0])
    n_d = sig["position"].shape[1]
    out = {}
    with compute_threads(1):
        for name in model.policies:
            model.predict(name, sig)
            times = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                model.predict(name, sig)
                times.append(time.perf_counter() - t0)
            full = float(np.median(times))
            out[name] = {"full_signal_s": full, "per_sample_s": full / n_d}
    return out


def tracking_errors(model: FeedforwardModel, data: ExpertDataset, n: int, seed: int,
                    plant: MMPAParameters) -> dict[str, list[float]]:
    """Peak constant-velocity error [m] of each applied policy on ``n`` random
    trajectories of ``data``, run through the simulator core of ``plant`` with the same
    noise for every policy on a trajectory; 'ilc' is the expert's own result."""
    sim = ClosedLoopSimulator(plant)
    idx = np.sort(np.random.default_rng(seed).permutation(len(data.records))[:n])
    sig = signals_of(data, idx)
    dof = AXES.index(model.config["axis"])
    out = {name: [] for name in model.applied_policies}
    out["ilc"] = [data.records[i].final_peak_error for i in idx]
    for name in model.applied_policies:
        forces = model.predict(name, sig)
        for row, i in enumerate(idx):
            rec = data.records[i]
            window = constant_velocity_mask(len(rec.signals["position"]), plant.sample_time,
                                            *rec.constant_velocity_window)
            _, m = sim.axis_trial(dof, rec.signals["position"], forces[row], window,
                                  50_000 + int(i))
            out[name].append(m.peak_error_constant_velocity)
    return out


def evaluate(model: FeedforwardModel, data: ExpertDataset, test: ExpertDataset | None,
             held_out_ids: list[str], cfg: TrainingConfig, plant: MMPAParameters) -> dict:
    """The metrics of Table II and more, and the model's default policy: the applied
    policy with the lowest median peak tracking error on the held-out trajectories."""
    n, seed = cfg.eval_trajectories, cfg.tracking_seed
    metrics = {"T_predict": prediction_times(model, data),
               "e_train": prediction_errors(model, data, n, seed + 1)}
    peaks = {"train": tracking_errors(model, data, n, seed + 2, plant)}
    if test is not None:
        metrics["e_test"] = prediction_errors(model, test, n, seed + 3)
        peaks["test"] = tracking_errors(model, test, n, seed + 4, plant)
        metrics["novelty_test"] = model.novelty_score(signals_of(test, slice(None))).tolist()
        chosen_on = "test"
    elif held_out_ids:
        peaks["held_out"] = tracking_errors(model, data.subset(held_out_ids), n, seed + 4,
                                            plant)
        chosen_on = "held_out"
    else:
        chosen_on = "train"
    metrics["novelty_train"] = model.novelty_score(signals_of(data, slice(None))).tolist()
    for name, table in peaks.items():
        metrics[f"peak_tracking_{name}_m"] = {p: float(np.mean(v)) for p, v in table.items()}
        metrics[f"peak_tracking_{name}_median_m"] = {p: float(np.median(v))
                                                      for p, v in table.items()}
    medians = metrics[f"peak_tracking_{chosen_on}_median_m"]
    best = min(model.applied_policies, key=lambda p: medians[p])
    model.config["default_policy"] = best
    metrics["default_policy"] = {"policy": best, "chosen_on": chosen_on,
                                 "median_peak_m": medians[best]}
    # the paper's Table II names: eta alone
    for key in ("e_train", "e_test"):
        if key in metrics:
            metrics[f"{key}_N"] = {s: v["eta_N"] for s, v in metrics[key].items()}
    return metrics
