"""The study's report: ``reports/<run>/report.md`` with Table II beside the paper's,
Figure 5 (error in the scanning window for r1 and r2), the test-set distribution per
policy with ratios to ILC and mass feedforward, the ILC convergence curves, the DPCA
reconstruction curve, the novelty of test and out-of-class trajectories; PNG figures
and ``numbers.json`` with every number."""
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
    evaluations: dict              # set key -> Evaluation: train, test, random, durations, test-y
    train_histories: list          # peak error per ILC trial of every training trajectory [m]
    noise_floor: float             # peak error of repeated trials with no learning to do [m]
    out_of_class_novelty: dict[str, float]   # request label -> novelty score
    notes: list[str]               # the report's opening lines
    sample_time: float             # [s]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def table_ii(metrics: dict) -> str:
    """Table II (paper beside this project's students)."""
    from tail_ilc_ff.train_cli import table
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


def figure5(path: Path, evaluation, r1: str, r2: str, sample_time: float) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    # The applied feedforward of each approach (the students learned the correction on
    # top of mass feedforward): the sums, as in the paper's Figure 5.
    order = [p for p in evaluation.errors if p != "ilc"] + ["ilc"]
    for ax, traj_id, title in ((axes[0], r1, "r1 (training)"), (axes[1], r2, "r2 (unseen)")):
        start, end = evaluation.windows[traj_id]
        for policy in order:
            error = evaluation.errors.get(policy, {}).get(traj_id)
            if error is None:
                continue
            t = np.arange(len(error)) * sample_time
            window = (t >= start) & (t < end)
            ax.plot(t[window], error[window] * 1e9, lw=0.8,
                    label=f"{policy} (expert re-learned)" if policy == "ilc" and traj_id == r2
                    else policy)
        ax.set_title(f"{title}: {traj_id}")
        ax.set_xlabel("time [s]")
        ax.set_yscale("symlog", linthresh=2.0)  # linear within the noise, log beyond
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("tracking error in the scanning window [nm]\n(symlog, linear below 2)")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def distribution(path: Path, peaks: dict[str, dict[str, float]], ids: list[str]) -> dict:
    plt = _plt()
    policies = [p for p in peaks if all(i in peaks[p] for i in ids)]
    data = [np.array([peaks[p][i] for i in ids]) * 1e9 for p in policies]
    fig, ax = plt.subplots(figsize=(11, 4.2))
    ax.boxplot(data, tick_labels=policies, showfliers=True)
    ax.set_yscale("log")
    ax.set_ylabel("peak error in the scanning window [nm]")
    ax.set_title(f"test set ({len(ids)} unseen trajectories), every policy through the sim")
    ax.tick_params(axis="x", rotation=30)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    med = {p: float(np.median(d)) / 1e9 for p, d in zip(policies, data, strict=True)}
    return {p: {"median_m": med[p], "to_ilc": med[p] / med["ilc"] if "ilc" in med else None,
                "to_mass": med[p] / med["mass"] if "mass" in med else None} for p in med}


def convergence(path: Path, histories: list[np.ndarray], floor: float | None) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for h in histories:
        ax.semilogy(np.arange(len(h)), np.array(h) * 1e9, color="C0", alpha=0.15, lw=0.8)
    if floor:
        ax.axhline(floor * 1e9, color="k", ls="--", label="noise floor")
        ax.legend()
    ax.set_xlabel("trial")
    ax.set_ylabel("peak error in the scanning window [nm]")
    ax.set_title(f"ILC convergence, {len(histories)} trajectories")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def novelty_plot(path: Path, inside: dict[str, float], outside: dict[str, float]) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.semilogy(range(len(inside)), list(inside.values()), "o", label="test set (in class)")
    x0 = len(inside)
    ax.semilogy(range(x0, x0 + len(outside)), list(outside.values()), "s", color="C3",
                label="out of class")
    ax.axhline(1.0, color="k", lw=0.8, label="in-distribution threshold")
    ax.set_ylabel("novelty")
    ax.set_xlabel("request")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(run_dir: Path, model_dir: Path, study: StudyResults) -> dict:
    """The report's PNGs; the test set's ratios to ILC and mass feedforward."""
    recon = model_dir / "x" / "reconstruction.png"
    if recon.exists():
        (run_dir / "reconstruction.png").write_bytes(recon.read_bytes())
    train, test = study.evaluations["train"], study.evaluations["test"]
    figure5(run_dir / "figure5.png", _merged(train, test), train.ids[0], test.ids[0],
            study.sample_time)
    ratios = distribution(run_dir / "test_distribution.png", test.peaks, test.ids)
    convergence(run_dir / "ilc_convergence.png", study.train_histories, study.noise_floor)
    novelty_plot(run_dir / "novelty.png", dict(test.novelty), study.out_of_class_novelty)
    return ratios


def report_markdown(notes: list[str], stats: dict, metrics: dict, measures_md: str) -> str:
    """report.md: the notes, the tracking table, Table II and the figures."""
    from tail_ilc_bringup.tracking import markdown

    lines = ["# TAIL-ILC study report", "", *[f"- {n}" for n in notes], "",
             "## Tracking: every policy through the sim, against the ILC re-learned on each "
             "trajectory", "", "Peak error in the scanning window, every policy on a "
             "trajectory with the same sensor noise. The default is what the feedforward "
             "server answers when a request names no policy.", "", markdown(stats),
             "## Table II (x axis)", "", "Paper values beside this project's. e_train and "
             "e_test are eta (eq. 16) over "
             f"{metrics.get('eval_trajectories', 10)} random trajectories of each set; "
             "e_peak tracking is the mean peak error in the constant-velocity window of as "
             "many trajectories, run through the sim with mass feedforward plus the student "
             "(correction mode).", "", table_ii(metrics), "",
             "### What the paper's e values measure", "", measures_md, "",
             "## Figure 5: tracking error during constant velocity", "",
             "![figure 5](figure5.png)", "",
             "## Test set: distribution per policy", "",
             "![test distribution](test_distribution.png)", "",
             "## ILC convergence", "", "![convergence](ilc_convergence.png)", "",
             "## DPCA reconstruction", "", "![reconstruction](reconstruction.png)", "",
             "## Novelty", "", "Test trajectories (in class) and out-of-class requests; "
             "above 1 the server flags `in_distribution=false`.", "",
             "![novelty](novelty.png)", ""]
    return "\n".join(lines)


def write_report(run_dir: Path, model_dir: Path, study: StudyResults) -> Path:
    """report.md, its figures and numbers.json from the model's metrics (the x axis's)
    and what the study measured."""
    from tail_ilc_bringup.tracking import set_stats

    metrics = json.loads((model_dir / "x" / "metrics.json").read_text())
    ratios = write_figures(run_dir, model_dir, study)
    evaluations = study.evaluations
    train, test = evaluations["train"], evaluations["test"]
    stats = {key: set_stats(evaluations[key].peaks, evaluations[key].default)
             for key in ("test", "random", "durations", "test-y") if key in evaluations}
    measures_md, measures = error_measures(metrics)
    numbers = {"table_ii": metrics, "tracking": stats, "test_ratios": ratios,
               "train_median_peak_m": set_stats(train.peaks, train.default)["policies"],
               "error_measures": measures, "novelty_test": dict(test.novelty),
               "novelty_out_of_class": study.out_of_class_novelty,
               "noise_floor_m": study.noise_floor,
               "peaks_m": {k: e.peaks for k, e in evaluations.items()}}
    (run_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    path = run_dir / "report.md"
    path.write_text(report_markdown(study.notes, stats, metrics, measures_md))
    return path


def _merged(train, test):
    """One Evaluation with the kept errors and the windows of both (for figure 5)."""
    from tail_ilc_bringup.evaluate import Evaluation
    return Evaluation(errors={p: {**train.errors.get(p, {}), **test.errors.get(p, {})}
                              for p in [*train.errors, *(p for p in test.errors
                                                         if p not in train.errors)]},
                      windows={**train.windows, **test.windows})
