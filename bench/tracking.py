"""The tracking benchmark of the planar stage: every policy through the sim against the
ILC re-learned on each task, on every evaluated set of the study: (a) the class's test
set, (b) single-axis moves of both signs from random starts with the other axis at a
random offset, (c) planar moves, (d) step-and-scan sequences of 3 to 5 scans, (e) other
durations, (f) the whole stroke. Median and 90th percentile of the peak error over the
scanning windows of every axis per policy, and the medians of the true error's MA and
MSD; targets: the default's median within 1.5x of the re-learned ILC's on each and
below 1/100 of mass feedforward's, its MA and MSD within 2x the ILC's; on the default
plant and on a plant of other values (bench/plants/skewed_lattice.yaml: terms off x, y
and the diagonals above the 3rd harmonic, another coil grid, tolerances, cable).
Beside it: T_train of the default's student per axis, and
T_predict of the default for every axis of a 20833-sample task (one thread, both axes'
models, as the server runs them).

    python bench/tracking.py                              (two studies: the default plant
                                                           and bench/plants/skewed_lattice.yaml)
    python bench/tracking.py --sim-params FILE [...]      (the study on each plant named)
    python bench/tracking.py --run-dir reports/<run> ...  (reads finished runs)

The numbers are the study's (``make demo``): this runs it, through the ROS graph, in a
run of its own per plant, or reads runs, and reports the numbers.json the report is made
of.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from benchlib import report

from mmpa_model.parameters import load_parameters
from tail_ilc_bringup.tracking import TARGETS, policy_table

ROOT = Path(__file__).resolve().parents[1]
OTHER_PLANT = ROOT / "bench" / "plants" / "skewed_lattice.yaml"


TABLE_II = ("T_train_s", "T_predict", "e_train_N", "e_test_N", "peak_tracking_train_m",
            "peak_tracking_test_m")   # what Table II shows (train_cli.table)


def run_study(preset: str, plant: str | None) -> Path | None:
    run = time.strftime("bench-tracking-%Y%m%dT%H%M%SZ", time.gmtime())
    if plant:
        run += "-" + Path(plant).stem
    cmd = ["ros2", "run", "tail_ilc_bringup", "demo", "--preset", preset, "--run", run]
    if plant:
        cmd += ["--sim-params", str(plant)]
    if subprocess.run(cmd, cwd=ROOT).returncode != 0:
        return None
    return ROOT / "reports" / run


def predict_time(model_dir: Path, repeat: int = 50) -> float:
    """Median wall time [s] of the default of every axis for one 20833-sample task."""
    from benchlib import timings

    from tail_ilc_common.threads import compute_threads
    from tail_ilc_ff.models.model_set import load_models
    from trajectory_server.trajectory_class import class_file, load_class

    models = load_models(model_dir)
    task = load_class(class_file("planar_class.yaml")).task("test-0000")

    def predict():
        refs = {t.axis: {k: v[None] for k, v in t.signals().items()} for t in task}
        for axis in models.axes:
            models.for_axis(axis).predict("", refs)

    with compute_threads(1):
        return float(np.median(timings(predict, repeat)))


def study_rows(run_dir: Path, label: str) -> tuple[list, dict]:
    numbers = json.loads((run_dir / "numbers.json").read_text())
    plant = load_parameters(run_dir / "plant.yaml")
    rows, out = [], {"run": str(run_dir), "plant_fingerprint": plant.fingerprint,
                     "sets": numbers["tracking"],
                     "table_ii": {k: numbers["table_ii"][k] for k in TABLE_II
                                  if k in numbers["table_ii"]}}
    for key, stats in numbers["tracking"].items():
        verdict = stats["default"]
        ilc = stats["policies"]["ilc"]
        rows.append((f"{label} {key}: ILC re-learned, median / p90",
                     f"{ilc['median_m'] * 1e9:.2f} / {ilc['p90_m'] * 1e9:.2f} nm", "", ""))
        shown = dict.fromkeys((verdict["policy"], "mass+nn_planar", "mass+seq_ilc",
                               "mass+tail_ilc", "mass+nn_ilc", "mass"))
        for policy in shown:
            r = stats["policies"].get(policy)
            if r is None:
                continue
            is_default = policy == verdict["policy"]
            target = (f"<= {TARGETS['to_ilc']}x ILC, < {TARGETS['to_mass']}x mass"
                      if is_default else "")
            ok = ("yes" if verdict["met"] else "NO") if is_default else ""
            rows.append((f"  {policy}{' (default)' if is_default else ''}: median / p90",
                         f"{r['median_m'] * 1e9:.3g} / {r['p90_m'] * 1e9:.3g} nm "
                         f"({r['to_ilc']:.2f}x ILC, {r['to_mass']:.4f}x mass, n {r['n']})",
                         target, ok))
            if is_default:
                litho = ", ".join(f"{k.upper()} {r.get(f'{k}_median_m', 0) * 1e9:.3g} nm "
                                  f"({verdict.get(f'{k}_to_ilc', float('nan')):.2f}x ILC)"
                                  for k in ("ma", "msd"))
                rows.append(("    its true error's MA, MSD (medians)", litho,
                             f"<= {TARGETS['litho_to_ilc']}x ILC", ""))
    student = numbers["tracking"][next(iter(numbers["tracking"]))]["default"]["policy"]
    student = student.split("+")[-1]
    for axis in ("x", "y"):
        metrics = json.loads((run_dir / "model" / axis / "metrics.json").read_text())
        t_train = metrics["T_train_s"].get(student)
        if t_train is not None:
            out[f"T_train_{student}_{axis}_s"] = t_train
            n = metrics["students"].get(student, {}).get("fit_samples", "?")
            rows.append((f"{label}: T_train {student} ({axis}, {n} samples)",
                         f"{t_train:.1f} s", "< 60 s", "yes" if t_train < 60 else "NO"))
    t_predict = predict_time(run_dir / "model")
    out["T_predict_default_every_axis_s"] = t_predict
    rows.append((f"{label}: T_predict of the default, every axis of a 20833-sample task",
                 f"{t_predict * 1e3:.2f} ms", "< 5 ms", "yes" if t_predict < 5e-3 else "NO"))
    return rows, out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="default")
    p.add_argument("--sim-params", action="append", default=None,
                   help="a plant file; repeat for several (default: the default plant and "
                   f"{OTHER_PLANT.relative_to(ROOT)})")
    p.add_argument("--run-dir", action="append", default=None, help="finished study runs")
    args = p.parse_args()
    if args.run_dir:
        runs = [(Path(r).name, Path(r)) for r in args.run_dir]
    else:
        plants = args.sim_params or [None, str(OTHER_PLANT)]
        runs = []
        for plant in plants:
            run_dir = run_study(args.preset, plant)
            if run_dir is None:
                print(f"bench/tracking: the study on {plant or 'the default plant'} failed",
                      file=sys.stderr)
                return 1
            runs.append((Path(plant).stem if plant else "default plant", run_dir))
    rows, results = [], {}
    for label, run_dir in runs:
        r, out = study_rows(run_dir, label)
        rows += r
        results[label] = out
    for label, run_dir in runs:
        print(f"\n{label} ({run_dir}): median / p90 of the peak error [nm]\n")
        print(policy_table(json.loads((run_dir / "numbers.json").read_text())["tracking"]))
    report("tracking", results, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
