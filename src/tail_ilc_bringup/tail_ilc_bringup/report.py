"""The study's report: ``reports/<run>/report.md`` with Table II beside the paper's,
Figure 5 (error in the scanning window for r1 and r2), the test-set distribution per
policy with ratios to ILC and mass feedforward, the ILC convergence curves, the DPCA
reconstruction curve, the novelty of test and out-of-class trajectories; PNG figures
and ``numbers.json`` with every number."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

PAPER = {"T_train": ("2.5 h", "20 min"), "T_predict per sample": ("0.005 s", "0.064 s"),
         "T_predict full signal": ("86 s", "0.064 s"), "e_train": ("0.0055 N", "0.0011 N"),
         "e_test": ("0.0013 N", "0.0064 N"), "e_peak tracking": ("1.3e-7 m", "8.3e-8 m")}
STUDENTS = ("nn_ilc", "tail_ilc", "tail_ilc_lin", "lti_ilc")


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def table_ii(metrics: dict) -> str:
    cols = [s for s in STUDENTS if s in metrics["e_train_N"]]
    head = "| criterion | paper NN-ILC | paper TAIL-ILC | " + " | ".join(cols) + " |"
    lines = [head, "|---|---|---|" + "---|" * len(cols)]

    def key(s, table):
        return s if s in table else f"mass+{s}"

    rows = [("T_train", lambda s: f"{metrics['T_train_s'][s]:.1f} s"),
            ("T_predict per sample",
             lambda s: f"{metrics['T_predict'][s]['per_sample_s']:.1e} s"),
            ("T_predict full signal",
             lambda s: f"{metrics['T_predict'][s]['full_signal_s'] * 1e3:.2f} ms"),
            ("e_train", lambda s: f"{metrics['e_train_N'][s]:.4g} N"),
            ("e_test", lambda s: f"{metrics['e_test_N'][s]:.4g} N"),
            ("e_peak tracking", lambda s: "{:.2e} m".format(
                metrics["peak_tracking_train_m"][key(s, metrics["peak_tracking_train_m"])]))]
    for label, fn in rows:
        nn, tail = PAPER[label]
        lines.append(f"| {label} | {nn} | {tail} | " + " | ".join(fn(s) for s in cols) + " |")
    return "\n".join(lines)


def figure5(path: Path, evaluation, r1: str, r2: str, sample_time: float) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    # The applied feedforward of each approach (the students learned the correction on
    # top of mass feedforward): the sums, as in the paper's Figure 5.
    order = ["mass", "mass+nn_ilc", "mass+tail_ilc", "mass+tail_ilc_lin", "mass+lti_ilc",
             "ilc"]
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
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("tracking error in the scanning window [nm]")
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


def write_report(run_dir: Path, model_dir: Path, evaluation, train_ids, test_ids,
                 histories, floor, outside: dict[str, float], preset: dict, notes: list[str],
                 sample_time: float) -> Path:
    metrics = json.loads((model_dir / "metrics.json").read_text())
    recon = model_dir / "reconstruction.png"
    if recon.exists():
        (run_dir / "reconstruction.png").write_bytes(recon.read_bytes())
    figure5(run_dir / "figure5.png", evaluation, train_ids[0], test_ids[0], sample_time)
    ratios = distribution(run_dir / "test_distribution.png", evaluation.peaks, test_ids)
    convergence(run_dir / "ilc_convergence.png", histories, floor)
    inside = {i: evaluation.novelty[i] for i in test_ids if i in evaluation.novelty}
    novelty_plot(run_dir / "novelty.png", inside, outside)
    train_med = {p: float(np.median([v[i] for i in train_ids if i in v]))
                 for p, v in evaluation.peaks.items()}
    numbers = {"preset": preset, "table_ii": metrics, "test_ratios": ratios,
               "train_median_peak_m": train_med, "novelty_test": inside,
               "novelty_out_of_class": outside, "noise_floor_m": floor,
               "peaks_m": evaluation.peaks}
    (run_dir / "numbers.json").write_text(json.dumps(numbers, indent=2))
    lines = ["# TAIL-ILC study report", "", *[f"- {n}" for n in notes], "",
             "## Table II (x axis)", "", "Paper values beside this project's. e_train and "
             "e_test are eta (eq. 16) over "
             f"{metrics.get('eval_trajectories', 10)} random trajectories of each set; "
             "e_peak tracking is the mean peak error in the constant-velocity window of as "
             "many training trajectories, run through the sim with mass feedforward plus "
             "the student (correction mode).", "",
             table_ii(metrics), "", "## Figure 5: tracking error during constant velocity",
             "", "![figure 5](figure5.png)", "",
             "## Test set: peak error per policy (median, and ratios)", "",
             "| policy | median peak error [nm] | / re-learned ILC | / mass feedforward |",
             "|---|---|---|---|"]
    for p, r in sorted(ratios.items(), key=lambda kv: kv[1]["median_m"]):
        lines.append(f"| {p} | {r['median_m'] * 1e9:.2f} | {r['to_ilc']:.2f} | "
                     f"{r['to_mass']:.3f} |")
    lines += ["", "![test distribution](test_distribution.png)", "",
              "## ILC convergence", "", "![convergence](ilc_convergence.png)", "",
              "## DPCA reconstruction", "", "![reconstruction](reconstruction.png)", "",
              "## Novelty", "", "Test trajectories (in class) and out-of-class requests; "
              "above 1 the server flags `in_distribution=false`.", "",
              "![novelty](novelty.png)", ""]
    path = run_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
