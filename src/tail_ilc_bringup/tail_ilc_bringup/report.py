"""The study's report: ``reports/<run>/report.md`` with the tracking tables of every
evaluated set, Table II beside the paper's, the learned wrench error beside the true
one, Figure 5, the test-set distribution, the ILC convergence, the DPCA reconstruction
and the novelty of test and out-of-class tasks (figures.py draws them); ``numbers.json``
with every number."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PAPER = {"T_train": ("2.5 h", "20 min"), "T_predict per sample": ("0.005 s", "0.064 s"),
         "T_predict full signal": ("86 s", "0.064 s"), "e_train": ("0.0055 N", "0.0011 N"),
         "e_test": ("0.0013 N", "0.0064 N"), "e_peak tracking": ("1.3e-7 m", "8.3e-8 m")}
ERROR_MEASURES = {"eta_N": "eta (eq. 16) [N]", "rms_N": "per-sample rms [N]",
                  "mean_square_N2": "mean square [N^2]"}


@dataclass
class StudyResults:
    """What the study measured, for the report."""
    evaluations: dict              # set key -> Evaluation: train and every evaluated set
    train_histories: list          # peak error per ILC trial of every training task [m]
    noise_floor: float             # peak error of repeated trials with no learning to do [m]
    out_of_class_novelty: dict[str, float]   # request label -> novelty score
    notes: list[str]               # the report's opening lines
    sample_time: float             # [s]
    titles: dict[str, str]         # evaluated set key -> the title of its table
    train_key: str                 # the training dataset
    test_key: str                  # the test set (the distribution figure)
    plant: str                     # the plant's params file (the true wrench error)


def table_ii(metrics: dict) -> str:
    """Table II (paper beside this project's students)."""
    from tail_ilc_ff.training.train_cli import table
    return table(metrics, PAPER)


def error_measures(metrics: dict) -> tuple[str, dict]:
    """e_train and e_test of every student as eta (eq. 16), per-sample rms and mean
    square; and which of the three the paper's Table II values are: the mean distance in
    decades between its four values (NN-ILC and TAIL-ILC, train and test) and ours."""
    sets = [k for k in ("e_train", "e_test") if k in metrics]
    students = list(metrics["e_train"])
    lines = ["| measure of f - f_hat | " + " | ".join(students) + " |",
             "|---|" + "---|" * len(students)]
    for key, label in ERROR_MEASURES.items():
        for name in sets:
            values = [metrics[name][s][key] for s in students]
            lines.append(f"| {name}: {label} | " + " | ".join(f"{v:.3g}" for v in values)
                         + " |")
    decades = {}
    for key in ERROR_MEASURES:
        pairs = [(metrics[name][ours][key], float(PAPER[name][col].split()[0]))
                 for name in sets for col, ours in enumerate(("nn_ilc", "tail_ilc"))
                 if ours in metrics[name]]
        if pairs:
            decades[key] = float(np.mean([abs(np.log10(a / b)) for a, b in pairs]))
    if not decades:
        return "\n".join(lines), {}
    match = min(decades, key=decades.get)
    text = ("Against the paper's four values (NN-ILC and TAIL-ILC, e_train and e_test), "
            "the mean distance in decades of this run's nn_ilc and tail_ilc is "
            + ", ".join(f"{d:.2f} as {ERROR_MEASURES[k]}" for k, d in decades.items())
            + f": the paper's values are of the size of a {ERROR_MEASURES[match]}"
            + (" (its \"N\" would be N^2)." if match == "mean_square_N2" else "."))
    return "\n".join(lines) + "\n\n" + text, {"decades": decades, "paper_match": match}


def budget_markdown(plant: str, tasks: int = 8) -> tuple[str, list]:
    """``ros2 run mmpa_sim budget``'s table for the study's plant: where mass
    feedforward's error comes from, effect by effect (median over test tasks)."""
    from mmpa_model.parameters import load_parameters
    from mmpa_sim.error_budget import budget
    from trajectory_server.trajectory_class import class_file, load_class

    params = load_parameters(plant)
    planar = load_class(class_file("planar_class.yaml"), params.stroke)
    rows = budget(params, [planar.task(f"test-{i:04d}") for i in range(tasks)])
    mass = rows[1][1]
    lines = [f"Median over the planar class's first {tasks} test tasks of the peak error of x "
             "and y, one trial each (`ros2 run mmpa_sim budget --config <the plant>`):", "",
             "| case | scanning [nm] | / mass feedforward | whole trial [nm] |",
             "|---|---|---|---|"]
    lines += [f"| {name} | {scan * 1e9:.2f} | {scan / mass[0]:.3g} | {whole * 1e9:.1f} |"
              for name, (scan, whole) in rows]
    return "\n".join(lines), [[name, scan, whole] for name, (scan, whole) in rows]


def report_markdown(study: StudyResults, stats: dict, metrics: dict, measures_md: str,
                    wrench_md: str, budget_md: str) -> str:
    """report.md: the warning if the model is far off, the notes, the tracking tables,
    the wrench error, the budget, Table II and the figures."""
    from tail_ilc_bringup.tracking import markdown

    warning = (metrics.get("quality") or {}).get("warning", "")
    lines = ["# TAIL-ILC study report", "", *([f"**{warning}**", ""] if warning else []),
             *[f"- {n}" for n in study.notes], "",
             "## Tracking: every policy through the sim, against the ILC re-learned on each "
             "task", "", "Peak error over the scanning windows of every axis of a task, every "
             "policy on a task with the same sensor noise; beside it the median of the true "
             "position error (the mover, no sensor noise) and of its moving average (MA) and "
             "moving standard deviation (MSD) over the exposure time. The default is what "
             "the feedforward server answers when a request names no policy.", "",
             markdown(stats, study.titles),
             "## What the default learned: the wrench error over the stroke", "", wrench_md,
             "", "![wrench error](wrench_error.png)", "",
             "## Where the training tasks scanned", "", "The cells of the stroke the "
             "training tasks' scanning windows passed over; a task that scans outside them "
             "and their neighbours raises its novelty (the coverage view).", "",
             "![coverage](coverage.png)", "",
             "## The error budget per effect", "", budget_md, "",
             "## Table II (x axis)", "", "Paper values beside this project's. e_train and "
             "e_test are eta (eq. 16) over "
             f"{metrics.get('eval_trajectories', 10)} random tasks of each set; "
             "e_peak tracking is the mean peak error in the scanning windows of as many "
             "tasks, run through the sim with mass feedforward plus the student on every "
             "axis (correction mode).", "", table_ii(metrics), "",
             "### What the paper's e values measure", "", measures_md, "",
             "## Figure 5: tracking error during the scans", "",
             "![figure 5](figure5.png)", "",
             "## Test set: distribution per policy", "",
             "![test distribution](test_distribution.png)", "",
             "## ILC convergence", "", "![convergence](ilc_convergence.png)", "",
             "## DPCA reconstruction", "", "![reconstruction](reconstruction.png)", "",
             "## Novelty", "", "Test tasks (in class) and tasks outside it; above 1 the "
             "server flags `in_distribution=false`.", "", "![novelty](novelty.png)", ""]
    return "\n".join(lines)


def write_report(run_dir: Path, model_dir: Path, study: StudyResults) -> Path:
    """report.md, its figures and numbers.json from the model's metrics (the x axis's)
    and what the study measured."""
    from tail_ilc_bringup.figures import write_figures
    from tail_ilc_bringup.tracking import set_stats

    metrics = json.loads((model_dir / "x" / "metrics.json").read_text())
    figures = write_figures(run_dir, model_dir, study)
    evaluations = study.evaluations
    train, test = evaluations["train"], evaluations[study.test_key]
    stats = {key: set_stats(evaluations[key], evaluations[key].default)
             for key in study.titles if key in evaluations}
    measures_md, measures = error_measures(metrics)
    budget_md, budget_rows = budget_markdown(study.plant)
    numbers = {"table_ii": metrics, "tracking": stats, **figures, "budget_m": budget_rows,
               "quality": metrics.get("quality"),
               "train_median_peak_m": set_stats(train, train.default)["policies"],
               "error_measures": measures, "novelty_test": dict(test.novelty),
               "novelty_out_of_class": study.out_of_class_novelty,
               "noise_floor_m": study.noise_floor,
               "peaks_m": {k: e.peaks for k, e in evaluations.items()}}
    (run_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    path = run_dir / "report.md"
    path.write_text(report_markdown(study, stats, metrics, measures_md,
                                    figures["wrench_error"]["markdown"], budget_md))
    return path
