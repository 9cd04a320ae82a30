"""``ros2 run tail_ilc_ff train --dataset datasets/expert-train [--dataset ...]
[--test-dataset ...]``: train every student of every axis the expert datasets learned
(TAIL-ILC, its variant, LTI-ILC, basis_ff, NN-ILC and its planar form, the sequence
model); write the model directory, one model per axis (``<output>/<axis>/``: model.json,
tensors.pt, metrics.json with paper Table II, loss curves and DPCA reconstruction as
PNG). The peak tracking error comes from running the predicted signals of every axis of
a task through the simulator of the plant (``--sim-params``, default mmpa_model's
config/mmpa.yaml); the models' default policy is the applied policy with the lowest
median of it on the held-out part of the training tasks (the validation split)."""
from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from expert_dataset.dataset import ExpertDataset, merge_datasets
from expert_dataset.loader import load_expert_dataset
from mmpa_model.parameters import MMPAParameters, load_parameters
from tail_ilc_common.threads import free_cores, limit_compute_threads
from tail_ilc_core.config import config_file
from tail_ilc_core.trajectory import AXES
from tail_ilc_ff.errors import ModelError
from tail_ilc_ff.models.model import FeedforwardModel
from tail_ilc_ff.models.model_config import ModelConfig
from tail_ilc_ff.models.model_set import save_models
from tail_ilc_ff.students.registry import STUDENTS
from tail_ilc_ff.training.plots import plot_curves, plot_reconstruction
from tail_ilc_ff.training.training import axis_metrics, choose_default, train_students
from tail_ilc_ff.training.training_config import TrainingConfig


def default_config_path() -> Path:
    return config_file("tail_ilc_ff", "train.yaml", __file__)


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_ff train", description=__doc__)
    p.add_argument("--dataset", required=True, action="append",
                   help="expert dataset (directory or bag) of the training set; repeat it "
                   "for other axes")
    p.add_argument("--test-dataset", action="append", default=[],
                   help="expert dataset of the test set (one per axis)")
    p.add_argument("--output", default=None, help="model directory (default models/<time>); "
                   "an existing model directory is replaced, anything else refused")
    p.add_argument("--students", default="all", help="comma-separated students to train: "
                   f"{', '.join(STUDENTS)} (default all)")
    p.add_argument("--sim-params", default=None, help="the plant: a ROS params file for "
                   "mmpa_sim (default mmpa_model's config/mmpa.yaml)")
    p.add_argument("--config", default=None, help="training settings (default config/train.yaml)")
    p.add_argument("--epochs", type=int, default=None, help="TAIL-ILC epochs (Table I: 5000; "
                   "--set tail_ilc.epochs)")
    p.add_argument("--nn-epochs", type=int, default=None, help="NN-ILC epochs (--set "
                   "nn_ilc.epochs)")
    p.add_argument("--n-l", type=int, default=None, help="fixed latent size (0 = choose)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   type=setting, help="any setting of config/train.yaml, a student's by "
                   "STUDENT.NAME (a YAML value: --set seq_ilc.epochs=5 --set "
                   "nn_planar.hidden=[64,64]); repeatable")
    p.add_argument("--threads", type=int, default=0, help="torch's compute threads "
                   "(default 0: the cores no other process keeps busy, at least 1)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.threads < 0:
        p.error(f"--threads {args.threads} must be >= 0")
    return args


def setting(text: str) -> tuple[str, object]:
    """An argparse type: NAME=VALUE, the value read as YAML."""
    import argparse

    import yaml

    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: NAME=VALUE expected")
    try:
        return name.strip(), yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: the value is not YAML ({exc})") from None


def by_axis(datasets: list[ExpertDataset], what: str) -> dict[str, ExpertDataset]:
    """The tasks of the datasets grouped by the axis they learned (a planar dataset
    gives each of its axes its tasks; two of one axis are merged as parts of one
    dataset, as a build resumed into another bag leaves it, or refused)."""
    out: dict[str, ExpertDataset] = {}
    for data in datasets:
        for axis in data.axes:
            part = data.of_axis(axis)   # two of an axis: parts of one dataset (a resumed build)
            out[axis] = merge_datasets(out[axis], part, f"{what}, axis {axis}") \
                if axis in out else part
    return dict(sorted(out.items(), key=lambda kv: AXES.index(kv[0])))


def model_config(data: ExpertDataset, axis: str, plant: MMPAParameters, source: str
                 ) -> ModelConfig:
    m = data.manifest
    return ModelConfig(axis=axis, mode=m["mode"], sample_time=plant.sample_time,
                       n_samples=int(data.records[0].n_samples),
                       mass=float(plant.nominal_inertia()[AXES.index(axis)]),
                       delay_samples=int(plant.delay_samples),
                       q_cutoff_hz=m.get("q_cutoff_hz"), q_order=m.get("q_order"),
                       dataset=source, dataset_ids=len(data.records),
                       dataset_fingerprint=fingerprint(data, axis))


def progress_bars(disabled: bool):
    def progress(name, total):
        bar = tqdm(total=total, desc=f"train {name}", unit="epoch", file=sys.stderr,
                   disable=disabled, mininterval=0.5)

        def update(epoch, loss, val_loss):
            bar.update(1)
            if epoch % 10 == 0:
                bar.set_postfix(loss=f"{loss:.3g}", val=f"{val_loss:.3g}")
            if epoch == total - 1:
                bar.close()
        return update
    return progress


def train_axis(axis, data, test, cfg, plant, source, which, progress
               ) -> tuple[FeedforwardModel, dict]:
    """One axis: the students and their prediction metrics (metrics.json)."""
    t0 = time.perf_counter()
    model, report = train_students(data, cfg, model_config(data, axis, plant, source),
                                   progress, which)
    model.metrics = {"T_train_s": report["t_train_s"], "n_l_r": report["n_l_r"],
                     "n_l_f": report["n_l_f"], "eval_trajectories": cfg.eval_trajectories,
                     **axis_metrics(model, data, test, cfg),
                     "students": {k: report[k] for k in STUDENTS if k in report},
                     "val_ids": report["val_ids"], "choice_ids": report["choice_ids"],
                     "wall_s": time.perf_counter() - t0}
    return model, report


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    try:
        shorthands = {"tail_ilc.epochs": args.epochs, "nn_ilc.epochs": args.nn_epochs}
        cfg = TrainingConfig.from_yaml(
            args.config or default_config_path(),
            {**dict(args.set), **{k: v for k, v in shorthands.items() if v is not None}},
            n_l=args.n_l, seed=args.seed)
        plant = load_parameters(args.sim_params)
        datasets = [load_expert_dataset(d) for d in args.dataset]
        tests = [load_expert_dataset(d) for d in args.test_dataset]
        train, test = by_axis(datasets, "--dataset"), by_axis(tests, "--test-dataset")
    except (OSError, ValueError) as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    which = STUDENTS if args.students == "all" else tuple(args.students.split(","))
    threads, cores = (args.threads, 0) if args.threads else free_cores()
    limit_compute_threads(threads)  # torch's, BLAS's and numba's pools
    print(f"train: {threads} compute thread(s)"
          + (f" ({cores} cores, {cores - threads} kept busy by other work)" if cores else ""),
          flush=True)
    models, reports = {}, {}
    try:
        for axis, data in train.items():
            print(f"train: axis {axis}, {len(data.records)} tasks"
                  + (f", {len(test[axis].records)} test" if axis in test else ""), flush=True)
            models[axis], reports[axis] = train_axis(
                axis, data, test.get(axis), cfg, plant, ",".join(args.dataset), which,
                progress_bars(args.no_progress))
            for name in STUDENTS:
                stop = reports[axis].get(name, {})
                if stop.get("stopped_early"):
                    print(f"train: axis {axis}: {name} stopped early after "
                          f"{stop['epochs_run']} epochs, keeping epoch {stop['best_epoch']} "
                          "(its lowest held-out loss)", flush=True)
        held_out = {r for rep in reports.values() for r in rep["choice_ids"]}
        print("train: tracking of every applied policy through the simulator, default "
              "chosen on the held-out training tasks no student fitted or chose on",
              flush=True)
        tracking = choose_default(models, {
            "train": [(d, d.ids) for d in datasets],
            "held_out": [(d, [i for i in d.ids if i in held_out]) for d in datasets],
            "test": [(d, d.ids) for d in tests]}, cfg, plant)
        for model in models.values():
            model.metrics.update(tracking)
            bad = non_finite(model.metrics)
            if bad:
                raise ValueError(f"axis {model.config.axis}: non-finite metrics {bad[:5]}; "
                                 "no model written")
        if tracking["quality"]["warning"]:
            print(f"train: {tracking['quality']['warning']}", flush=True)
        out = Path(args.output or f"models/{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}")

        def figures(directory: Path, axis: str) -> None:
            report = reports[axis]
            if report["curves"]:
                plot_curves(directory / "training_curves.png", report["curves"])
            plot_reconstruction(directory / "reconstruction.png", report)

        save_models(out, models, figures)
    except (ValueError, ModelError, OSError) as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    for axis, model in models.items():
        print(f"\naxis {axis}: default policy {model.default_policy}")
        print(table(model.metrics))
    print(f"wrote {out}")
    return 0


def non_finite(metrics, path: str = "") -> list[str]:
    """The keys (a.b.c) of every number in ``metrics`` that is not finite."""
    if isinstance(metrics, dict):
        return [k for key, v in metrics.items() for k in non_finite(v, f"{path}{key}.")]
    if isinstance(metrics, (list, tuple)):
        return [k for i, v in enumerate(metrics) for k in non_finite(v, f"{path}{i}.")]
    if isinstance(metrics, float) and not np.isfinite(metrics):
        return [path.rstrip(".")]
    return []


def fingerprint(data, axis: str) -> str:
    h = hashlib.sha256()
    for rec in data.records:
        h.update(rec.id.encode())
        h.update(np.ascontiguousarray(rec.learned[axis]).tobytes())
    return h.hexdigest()[:16]


def table(m: dict, paper: dict | None = None) -> str:
    """Paper Table II for this model (students as columns; the paper's beside them when
    ``paper`` maps a row label to its (NN-ILC, TAIL-ILC) values)."""
    students = list(m["e_train_N"])
    head = ["criterion", *(["paper NN-ILC", "paper TAIL-ILC"] if paper else []), *students]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---|" * (len(head) - 1)]

    def key(s, table):
        return s if s in table else f"mass+{s}"

    def row(label, fn):
        ref = list(paper.get(label, ("", ""))) if paper else []
        lines.append(f"| {label} | " + " | ".join([*ref, *(fn(s) for s in students)]) + " |")

    row("T_train", lambda s: f"{m['T_train_s'][s]:.1f} s")
    row("T_predict per sample", lambda s: f"{m['T_predict'][s]['per_sample_s']:.1e} s")
    row("T_predict full signal", lambda s: f"{m['T_predict'][s]['full_signal_s'] * 1e3:.2f} ms")
    row("e_train", lambda s: f"{m['e_train_N'][s]:.4g} N")
    if "e_test_N" in m:
        row("e_test", lambda s: f"{m['e_test_N'][s]:.4g} N")
    pt = m.get("peak_tracking_train_m", {})
    if pt:
        row("e_peak tracking", lambda s: f"{pt[key(s, pt)]:.2e} m")
    if "peak_tracking_test_m" in m:
        pt2 = m["peak_tracking_test_m"]
        row("e_peak tracking, test", lambda s: f"{pt2[key(s, pt2)]:.2e} m")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
