"""The study report's figures (PNG): Figure 5 (the error during the scans of a training
task r1 and an unseen r2), the test-set distribution per policy, the ILC convergence,
the novelty of test and out-of-class tasks, the wrench error E(x, y) over the stroke
(the plant's, what the default student learned, and the difference), and the served
error over a lab day."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from tail_ilc_core.trajectory import windows_mask


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def figure5(path: Path, train, test, sample_time: float) -> None:
    """The error of the first axis of r1 (a training task) and r2 (an unseen one) in
    their scanning windows, every policy (the applied sums, as the paper's Figure 5)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    for ax, ev, title in ((axes[0], train, "r1 (training)"), (axes[1], test, "r2 (unseen)")):
        task_id = ev.ids[0]
        order = [p for p in ev.errors if p != "ilc"] + ["ilc"]
        for policy in order:
            errors = ev.errors.get(policy, {}).get(task_id)
            if not errors:
                continue
            axis = sorted(errors)[0]
            error = errors[axis]
            t = np.arange(len(error)) * sample_time
            shown = np.where(windows_mask(len(error), sample_time, ev.windows[task_id]),
                             error * 1e9, np.nan)
            ax.plot(t, shown, lw=0.8, label=f"{policy} (expert re-learned)"
                    if policy == "ilc" and ev is test else policy)
        ax.set_title(f"{title}: {task_id}, axis {axis}")
        ax.set_xlabel("time [s]")
        ax.set_yscale("symlog", linthresh=2.0)  # linear within the noise, log beyond
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("tracking error in the scanning windows [nm]\n(symlog, linear below 2)")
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
    ax.set_ylabel("peak error in the scanning windows [nm]")
    ax.set_title(f"test set ({len(ids)} unseen tasks), every policy through the sim")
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
    ax.set_ylabel("peak error in the scanning windows [nm]")
    ax.set_title(f"ILC convergence, {len(histories)} tasks")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def lab_day_plot(path: Path, log: list[dict], events: list[tuple[int, str]],
                 drift_factor: float | None = None) -> None:
    """The served error of every task of a lab day in sequence (log scale), colored by
    phase, the drift monitor's ratio beside it (and its warning level), the events as
    vertical lines."""
    plt = _plt()
    fig, (ax, rx) = plt.subplots(2, 1, figsize=(11, 5.6), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1]})
    phases = list(dict.fromkeys(r["phase"] for r in log))
    for k, phase in enumerate(phases):
        rows = [r for r in log if r["phase"] == phase]
        ax.semilogy([r["index"] for r in rows], [r["peak_m"] * 1e9 for r in rows], "o",
                    ms=3.5, color=f"C{k}", label=phase)
        ratios = [(r["index"], r["ratio"]) for r in rows if r["ratio"] is not None]
        if ratios:
            rx.semilogy(*zip(*ratios, strict=True), ".", color=f"C{k}")
    at: dict[int, list[str]] = {}
    for index, text in events:
        at.setdefault(index, []).append(text)
    for index, texts in at.items():
        for a in (ax, rx):
            a.axvline(index - 0.5, color="k", lw=0.8, ls="--")
        ax.annotate(", ".join(texts), (index - 0.5, 0.98), xycoords=("data", "axes fraction"),
                    rotation=90, va="top", ha="right", fontsize=8)
    ax.set_ylabel("served: peak error in\nthe scanning windows [nm]")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(True, which="both", alpha=0.3)
    if drift_factor:
        rx.axhline(drift_factor, color="r", lw=0.8, label="drift_factor")
        rx.legend(fontsize=8, loc="upper left")
    rx.set_ylabel("measured / expected")
    rx.set_xlabel("served task, in the order of the day")
    rx.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def novelty_plot(path: Path, inside: dict[str, float], outside: dict[str, float]) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.semilogy(range(len(inside)), list(inside.values()), "o", label="test set (in class)")
    x0 = len(inside)
    for i, (label, value) in enumerate(outside.items()):
        ax.semilogy([x0 + i], [value], "s", label=label)
    ax.axhline(1.0, color="k", lw=0.8, label="in-distribution threshold")
    ax.set_ylabel("novelty")
    ax.set_xlabel("request")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def wrench_error_maps(params, basis, n: int = 401) -> dict:
    """The plant's E_xx(x, y) and E_xz(x, y) (the levitation leaking into x) over the
    stroke, and what a basis_ff student of x learned of them: the acceleration_x columns'
    position dependence over -m (m = m_nominal + its acceleration coefficient, the mass it
    found) and the levitation columns' over -m g. E_xz's constant part cannot be learned
    (the integrator holds any constant force); both maps are shown without their mean."""
    from mmpa_model.true_wrench import TrueWrench
    from mmpa_model.wrench_error import STANDARD_GRAVITY

    x0, x1, y0, y1 = params.stroke
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    E = TrueWrench(params).matrix(X, Y)
    mass = params.nominal_inertia()[0] + basis.base_coefficient("acceleration_x")
    learned = {"E_xx": -basis.modulation("acceleration_x", X, Y) / mass,
               "E_xz": -basis.modulation("levitation", X, Y) / (mass * STANDARD_GRAVITY)}
    out = {}
    for name, true in (("E_xx", E[0, 0]), ("E_xz", E[0, 2])):
        t, g = true - true.mean(), learned[name] - learned[name].mean()
        out[name] = {"true": t, "learned": g, "extent": (x0, x1, y0, y1),
                     "rms_true": float(np.sqrt(np.mean(t**2))),
                     "rms_residual": float(np.sqrt(np.mean((g - t) ** 2)))}
    return out


def wrench_error(path: Path, maps: dict) -> None:
    """Per map: the plant's over the stroke, the learned one on the same colour scale,
    and their difference on a scale of its own (printed in the title)."""
    plt = _plt()
    fig, axes = plt.subplots(len(maps), 3, figsize=(13, 4.0 * len(maps)),
                             layout="constrained")
    for row, (name, m) in zip(np.atleast_2d(axes), maps.items(), strict=True):
        scale = max(np.abs(m["true"]).max(), 1e-12)
        diff = m["learned"] - m["true"]
        dscale = max(np.abs(diff).max(), 1e-15)
        for ax, (label, field, lim) in zip(row, (
                ("in the plant", m["true"], scale), ("learned", m["learned"], scale),
                (f"learned - plant (scale +-{dscale:.2g})", diff, dscale)), strict=True):
            im = ax.imshow(field, origin="lower", extent=m["extent"], cmap="RdBu_r",
                           vmin=-lim, vmax=lim, interpolation="nearest")
            ax.set_title(f"{name} {label}", fontsize=9)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            fig.colorbar(im, ax=ax, shrink=0.8)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_figures(run_dir: Path, model_dir: Path, study) -> dict:
    """The report's PNGs; the test set's ratios and the wrench-error maps' numbers."""
    from mmpa_model.parameters import load_parameters
    from tail_ilc_ff.model import read_model

    recon = model_dir / "x" / "reconstruction.png"
    if recon.exists():
        (run_dir / "reconstruction.png").write_bytes(recon.read_bytes())
    train, test = study.evaluations["train"], study.evaluations[study.test_key]
    figure5(run_dir / "figure5.png", train, test, study.sample_time)
    ratios = distribution(run_dir / "test_distribution.png", test.peaks, test.ids)
    convergence(run_dir / "ilc_convergence.png", study.train_histories, study.noise_floor)
    novelty_plot(run_dir / "novelty.png", dict(test.novelty), study.out_of_class_novelty)
    model = read_model(model_dir / "x")
    out = {"test_ratios": ratios, "wrench_error": {"markdown": ""}}
    if "basis_ff" in model.students:
        maps = wrench_error_maps(load_parameters(study.plant), model.students["basis_ff"])
        wrench_error(run_dir / "wrench_error.png", maps)
        default = model.default_policy
        text = [f"basis_ff of x (the default is `{default}`) over the stroke: pitch "
                f"{(model.students['basis_ff'].pitch_m or 0) * 1e3:.4f} mm, wavevectors "
                f"{model.students['basis_ff'].waves}."]
        text += [f"{name}: rms {m['rms_true']:.3g} in the plant, rms of learned - true "
                 f"{m['rms_residual']:.3g}" + (f" ({m['rms_residual'] / m['rms_true']:.1%})"
                                              if m["rms_true"] > 1e-9 else " (no such term)")
                 for name, m in maps.items()]
        text.append("Where the training tasks never went (a class of one-axis moves leaves y "
                    "at 0), the maps extrapolate what was never measured.")
        out["wrench_error"] = {"markdown": " ".join(text),
                               **{k: {"rms_true": m["rms_true"],
                                      "rms_residual": m["rms_residual"]}
                                  for k, m in maps.items()}}
    return out
