"""``ros2 run tail_ilc_ff train --dataset datasets/expert-train [--test-dataset ...]``:
train TAIL-ILC, its linear-latent variant and NN-ILC from an expert dataset; write the
model directory with the loss curves (PNG), the DPCA reconstruction curve, and the
metrics of paper Table II (metrics.json), the peak tracking error from running the
predicted signals through the simulator."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from mmpa_sim.closed_loop import ClosedLoopSimulator
from mmpa_sim.parameters import load_parameters
from tqdm import tqdm

from tail_ilc_common.dataset import load_expert_dataset
from tail_ilc_common.metrics import error_metrics
from tail_ilc_common.trajectory import constant_velocity_mask
from tail_ilc_ff.model import STUDENTS, FeedforwardModel
from tail_ilc_ff.plots import plot_curves, plot_reconstruction
from tail_ilc_ff.training import (
    TrainingConfig,
    prediction_errors,
    prediction_times,
    signals_of,
    train_students,
)


def default_config_path() -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("tail_ilc_ff")) / "config" / "train.yaml"
    except (ImportError, LookupError, ValueError):
        return Path(__file__).resolve().parents[1] / "config" / "train.yaml"


def tracking_errors(model: FeedforwardModel, data, n: int, seed: int) -> dict[str, float]:
    """Mean peak constant-velocity error [m] of each applied policy on n random
    trajectories, run through the simulator core; 'ilc' is the expert's own result."""
    params = load_parameters()
    sim = ClosedLoopSimulator(params)
    idx = np.sort(np.random.default_rng(seed).permutation(len(data.records))[:n])
    sig = signals_of(data, idx)
    applied = [p for p in model.policies if p == "mass" or p.startswith("mass+")] \
        if model.config["mode"] == "correction" else model.policies
    out = {name: [] for name in applied}
    out["ilc"] = [data.records[i].final_peak_error for i in idx]
    for name in applied:
        forces = model.predict(name, sig)
        for row, i in enumerate(idx):
            rec = data.records[i]
            r = np.zeros((6, len(rec.signals["position"])))
            r[0] = rec.signals["position"]
            f = np.zeros_like(r)
            f[0] = forces[row]
            s = sim.run(r, f, 50_000 + int(i))
            window = constant_velocity_mask(r.shape[1], params.sample_time,
                                            *rec.constant_velocity_window)
            out[name].append(error_metrics(s.error[0], window).peak_error_constant_velocity)
    return {k: float(np.mean(v)) for k, v in out.items()}


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_ff train", description=__doc__)
    p.add_argument("--dataset", required=True, help="expert dataset of the training set")
    p.add_argument("--test-dataset", default=None, help="expert dataset of the test set")
    p.add_argument("--output", default=None, help="model directory (default models/<time>)")
    p.add_argument("--policy", default="all", help="comma-separated students to train: "
                   f"{', '.join(STUDENTS)} (default all)")
    p.add_argument("--config", default=None, help="training settings (default config/train.yaml)")
    p.add_argument("--epochs", type=int, default=None, help="TAIL-ILC epochs (Table I: 5000)")
    p.add_argument("--nn-epochs", type=int, default=None, help="NN-ILC epochs")
    p.add_argument("--n-l", type=int, default=None, help="fixed latent size (0 = choose)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    try:
        cfg = TrainingConfig.from_yaml(args.config or default_config_path(),
                                       tail_epochs=args.epochs, nn_epochs=args.nn_epochs,
                                       n_l=args.n_l, seed=args.seed)
        data = load_expert_dataset(args.dataset)
        test = load_expert_dataset(args.test_dataset) if args.test_dataset else None
    except (OSError, ValueError) as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    which = STUDENTS if args.policy == "all" else tuple(args.policy.split(","))
    params = load_parameters()
    model_config = {"mode": data.manifest["mode"], "sample_time": params.sample_time,
                    "n_samples": int(data.records[0].learned.shape[0]) if data.records else 0,
                    "axis": data.records[0].axis if data.records else "x",
                    "mass": float(params.nominal_inertia()[0]),
                    "delay_samples": int(params.delay_samples),
                    "dataset": str(args.dataset), "dataset_ids": len(data.records),
                    "dataset_fingerprint": fingerprint(data)}
    bars = {}

    def progress(name, total):
        bar = tqdm(total=total, desc=f"train {name}", unit="epoch", file=sys.stderr,
                   disable=args.no_progress, mininterval=0.5)
        bars[name] = bar

        def update(epoch, loss, val_loss):
            bar.update(1)
            if epoch % 10 == 0:
                bar.set_postfix(loss=f"{loss:.3g}", val=f"{val_loss:.3g}")
            if epoch == total - 1:
                bar.close()
        return update

    t0 = time.perf_counter()
    try:
        model, report = train_students(data, cfg, model_config, progress, which)
    except ValueError as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    metrics = {"T_train_s": report["t_train_s"], "n_l_r": report["n_l_r"],
               "eval_trajectories": cfg.eval_trajectories,
               "n_l_f": report["n_l_f"],
               "T_predict": prediction_times(model, data),
               "e_train_N": prediction_errors(model, data, cfg.eval_trajectories, cfg.seed + 1),
               "peak_tracking_train_m": tracking_errors(model, data, cfg.eval_trajectories,
                                                        cfg.seed + 2)}
    if test is not None:
        metrics["e_test_N"] = prediction_errors(model, test, cfg.eval_trajectories, cfg.seed + 3)
        metrics["peak_tracking_test_m"] = tracking_errors(model, test, cfg.eval_trajectories,
                                                          cfg.seed + 4)
        metrics["novelty_test"] = model.novelty_score(signals_of(test, slice(None))).tolist()
    metrics["novelty_train"] = model.novelty_score(signals_of(data, slice(None))).tolist()
    metrics["linear_variant"] = report.get("tail_ilc_lin", {})
    metrics["wall_s"] = time.perf_counter() - t0
    model.metrics = metrics
    out = Path(args.output or f"models/{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}")
    model.save(out)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    (out / "reconstruction.json").write_text(json.dumps(
        {k: report[k] for k in ("reconstruction_r", "reconstruction_f",
                                "reconstruction_f_val")}))
    plot_curves(out / "training_curves.png", report["curves"])
    plot_reconstruction(out / "reconstruction.png", report)
    print(table(metrics))
    print(f"wrote {out}")
    return 0


def fingerprint(data) -> str:
    import hashlib
    h = hashlib.sha256()
    for rec in data.records:
        h.update(rec.id.encode())
        h.update(np.ascontiguousarray(rec.learned).tobytes())
    return h.hexdigest()[:16]


def table(m: dict) -> str:
    """Paper Table II for this model (students as columns)."""
    students = list(m["e_train_N"])
    lines = ["| criterion | " + " | ".join(students) + " |",
             "|---|" + "---|" * len(students)]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(s) for s in students) + " |")

    row("T_train [s]", lambda s: f"{m['T_train_s'][s]:.1f}")
    row("T_predict per sample [s]", lambda s: f"{m['T_predict'][s]['per_sample_s']:.2e}")
    row("T_predict full signal [s]", lambda s: f"{m['T_predict'][s]['full_signal_s']:.2e}")
    row("e_train [N]", lambda s: f"{m['e_train_N'][s]:.4g}")
    if "e_test_N" in m:
        row("e_test [N]", lambda s: f"{m['e_test_N'][s]:.4g}")
    key = lambda s: s if s in m["peak_tracking_train_m"] else f"mass+{s}"  # noqa: E731
    row("e_peak tracking, train [m]", lambda s: f"{m['peak_tracking_train_m'][key(s)]:.3g}")
    if "peak_tracking_test_m" in m:
        row("e_peak tracking, test [m]", lambda s: f"{m['peak_tracking_test_m'][key(s)]:.3g}")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
