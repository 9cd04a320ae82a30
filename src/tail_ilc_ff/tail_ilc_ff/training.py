"""Training every student from an expert dataset, and the metrics of paper Table II.

T_train, T_predict (one sample and the full signal), e_train and e_test (eta, eq. 16:
mean_i ||f_i - f_hat_i||_2 over ``eval_trajectories`` random trajectories of each set,
in N), and the peak tracking error (m) of the predicted signals run through the sim.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import yaml

from tail_ilc_common.dataset import SIGNALS, ExpertDataset
from tail_ilc_common.threads import compute_threads
from tail_ilc_ff.dpca import DPCA
from tail_ilc_ff.lti_ilc import LtiIlc
from tail_ilc_ff.mlp import TrainConfig
from tail_ilc_ff.model import STUDENTS, FeedforwardModel
from tail_ilc_ff.nn_ilc import NnIlc
from tail_ilc_ff.novelty import NoveltyModel
from tail_ilc_ff.tail_ilc import TailIlc, apply_ridge, ridge


@dataclass(frozen=True)
class TrainingConfig:
    reconstruction_tolerance: float = 0.002
    n_l: int = 0
    max_n_l: int = 618
    tail_hidden: tuple = (800, 800, 800)
    tail_epochs: int = 5000
    tail_batch: int = 128
    learning_rate: float = 1e-3
    nn_hidden: tuple = (6, 6, 6)
    nn_epochs: int = 60
    nn_batch: int = 16384
    ridge_alphas: tuple = (1e-6, 1e-4, 1e-2, 1.0)
    validation_fraction: float = 0.1
    eval_trajectories: int = 10
    seed: int = 0

    @classmethod
    def from_yaml(cls, path: str | Path, **overrides) -> TrainingConfig:
        values = yaml.safe_load(Path(path).read_text()) or {}
        values.update({k: v for k, v in overrides.items() if v is not None})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"{path}: unknown training settings {unknown}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def eta(F: np.ndarray, F_hat: np.ndarray) -> float:
    """Paper eq. 16: mean over trajectories of ||f_i - f_hat_i||_2 [N]."""
    return float(np.mean(np.linalg.norm(np.asarray(F) - np.asarray(F_hat), axis=1)))


def signals_of(data: ExpertDataset, idx) -> dict[str, np.ndarray]:
    return {k: data.stack(k)[idx] for k in SIGNALS}


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def train_students(data: ExpertDataset, cfg: TrainingConfig, model_config: dict,
                   progress=None, which=STUDENTS) -> tuple[FeedforwardModel, dict]:
    """DPCA bases, TAIL-ILC, the linear-latent variant and NN-ILC from a dataset."""
    n_t = len(data.records)
    if n_t < 4:
        raise ValueError(f"dataset has {n_t} trajectories; at least 4 are needed")
    rng = np.random.default_rng(cfg.seed)
    order = rng.permutation(n_t)
    n_val = int(round(cfg.validation_fraction * n_t))
    if cfg.validation_fraction > 0:
        n_val = max(1, n_val)
    val, fit = np.sort(order[:n_val]), np.sort(order[n_val:])
    # Without held-out trajectories, the choices below fall back to the training fit.
    sel = val if n_val else fit
    R, F = data.stack("position"), data.stack("learned")
    sig = {k: data.stack(k) for k in SIGNALS}
    dpca_r = DPCA(R[fit].T, max_components=cfg.max_n_l)
    dpca_f = DPCA(F[fit].T, max_components=cfg.max_n_l)
    n_l_r = cfg.n_l or dpca_r.choose_n_l(R[fit], cfg.reconstruction_tolerance)
    n_l_f = cfg.n_l or dpca_f.choose_n_l(F[fit], cfg.reconstruction_tolerance)
    n_l_r, n_l_f = min(n_l_r, dpca_r.n_components), min(n_l_f, dpca_f.n_components)
    report = {"n_l_r": n_l_r, "n_l_f": n_l_f, "n_fit": len(fit), "n_val": len(val),
              "reconstruction_r": dpca_r.reconstruction_curve(R[fit]).tolist(),
              "reconstruction_f": dpca_f.reconstruction_curve(F[fit]).tolist(),
              "reconstruction_f_val": (dpca_f.reconstruction_curve(F[val]).tolist()
                                       if n_val else []),
              "curves": {}, "t_train_s": {}}
    tail_cfg = TrainConfig(cfg.tail_epochs, cfg.tail_batch, cfg.learning_rate, cfg.seed)

    def callback(name, total):
        if progress is None:
            return None
        bar = progress(name, total)
        return lambda epoch, loss, val_loss: bar(epoch, loss, val_loss)

    unknown = sorted(set(which) - set(STUDENTS))
    if unknown or not which:
        raise ValueError(f"policy: unknown students {unknown}; choose from {', '.join(STUDENTS)}")
    students = {}
    if "tail_ilc" in which:
        tail = TailIlc(dpca_r, n_l_r, dpca_f, n_l_f, cfg.tail_hidden)
        log, report["t_train_s"]["tail_ilc"] = _timed(lambda: tail.fit(
            R[fit], F[fit], tail_cfg, (R[val], F[val]) if n_val else None,
            callback("tail_ilc", cfg.tail_epochs)))
        report["curves"]["tail_ilc"] = {"train": log.train_loss, "val": log.val_loss}
        students["tail_ilc"] = tail
    if "tail_ilc_lin" in which:
        students["tail_ilc_lin"] = _train_linear_variant(
            dpca_r, n_l_r, dpca_f, n_l_f, R, F, fit, sel, cfg, tail_cfg, report,
            callback("tail_ilc_lin", cfg.tail_epochs))
    if "lti_ilc" in which:
        lti, report["t_train_s"]["lti_ilc"] = _timed(
            lambda: LtiIlc().fit(sig["velocity"][fit], F[fit]))
        students["lti_ilc"] = lti
    if "nn_ilc" in which:
        nn = NnIlc(cfg.nn_hidden)
        nn_cfg = TrainConfig(cfg.nn_epochs, cfg.nn_batch, cfg.learning_rate, cfg.seed)
        log, report["t_train_s"]["nn_ilc"] = _timed(lambda: nn.fit(
            {k: v[fit] for k, v in sig.items()}, F[fit], nn_cfg,
            ({k: v[val] for k, v in sig.items()}, F[val]) if n_val else None,
            callback("nn_ilc", cfg.nn_epochs)))
        report["curves"]["nn_ilc"] = {"train": log.train_loss, "val": log.val_loss}
        students["nn_ilc"] = nn

    novelty = NoveltyModel.fit(dpca_r, n_l_r, R[fit], sig["velocity"][fit],
                               cfg.reconstruction_tolerance)
    config = {**model_config, "n_l_r": n_l_r, "n_l_f": n_l_f,
              "tail_hidden": list(cfg.tail_hidden), "nn_hidden": list(cfg.nn_hidden),
              "students": list(students), "training": {
                  f.name: (list(getattr(cfg, f.name)) if isinstance(getattr(cfg, f.name), tuple)
                           else getattr(cfg, f.name)) for f in fields(cfg)}}
    return FeedforwardModel(config, dpca_r, dpca_f, students, novelty), report


def _train_linear_variant(dpca_r, n_l_r, dpca_f, n_l_f, R, F, fit, val, cfg, tail_cfg,
                          report, on_epoch) -> TailIlc:
    """Ridge map between the latent spaces (alpha chosen on held-out data), then the MLP
    on its residual, kept only where it lowers the held-out eta."""
    lin = TailIlc(dpca_r, n_l_r, dpca_f, n_l_f, cfg.tail_hidden, linear=True)
    t0 = time.perf_counter()
    best_alpha, best_eta = cfg.ridge_alphas[0], np.inf
    rl_fit = dpca_r.encode(R[fit], n_l_r)
    fl_fit = dpca_f.encode(F[fit], n_l_f)
    mean_r, std_r = rl_fit.mean(0), np.where(rl_fit.std(0) > 0, rl_fit.std(0), 1.0)
    mean_f, std_f = fl_fit.mean(0), np.where(fl_fit.std(0) > 0, fl_fit.std(0), 1.0)
    Xf, Yf = (rl_fit - mean_r) / std_r, (fl_fit - mean_f) / std_f
    Xv = (dpca_r.encode(R[val], n_l_r) - mean_r) / std_r
    for alpha in cfg.ridge_alphas:
        W = ridge(Xf, Yf, alpha)
        e = eta(F[val], dpca_f.decode(apply_ridge(W, Xv) * std_f + mean_f))
        if e < best_eta:
            best_alpha, best_eta = alpha, e
    lin.ridge_alpha = best_alpha
    log = lin.fit(R[fit], F[fit], tail_cfg, (R[val], F[val]) if val is not fit else None,
                  on_epoch)
    scores = {}
    for scale in (0.0, 1.0):  # keep the residual MLP only if it helps on held-out data
        lin.residual_scale = scale
        scores[scale] = eta(F[val], lin.predict(R[val]))
    lin.residual_scale = min(scores, key=scores.get)
    report["t_train_s"]["tail_ilc_lin"] = time.perf_counter() - t0
    report["curves"]["tail_ilc_lin"] = {"train": log.train_loss, "val": log.val_loss}
    report["tail_ilc_lin"] = {"ridge_alpha": best_alpha, "residual_mlp_kept":
                              lin.residual_scale == 1.0, "val_eta_by_residual_scale":
                              {str(k): v for k, v in scores.items()}}
    return lin


def prediction_errors(model: FeedforwardModel, data: ExpertDataset, n: int, seed: int
                      ) -> dict[str, float]:
    """eta of every student over ``n`` random trajectories of ``data`` [N]."""
    idx = np.sort(np.random.default_rng(seed).permutation(len(data.records))[:n])
    sig, F = signals_of(data, idx), data.stack("learned")[idx]
    return {name: eta(F, model.predict(name, sig)) for name in model.students}


def prediction_times(model: FeedforwardModel, data: ExpertDataset, repeat: int = 20
                     ) -> dict[str, dict[str, float]]:
    """T_predict of every policy: the full signal, and per sample (full / n_d), with one
    compute thread as the server runs them (compute_threads: 1)."""
    sig = signals_of(data, [0])
    n_d = sig["position"].shape[1]
    with compute_threads(1):
        return _prediction_times(model, sig, n_d, repeat)


def _prediction_times(model, sig, n_d: int, repeat: int) -> dict[str, dict[str, float]]:
    out = {}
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
