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


FIELD_ENTRIES = {   # map -> (the model's axis, its learned field, the plant's entry)
    "E_xx": ("x", "acceleration_x", (0, 0)), "E_xy": ("x", "acceleration_y", (0, 1)),
    "F_x static": ("x", "static", (0, 2)), "E_yx": ("y", "acceleration_x", (1, 0)),
    "E_yy": ("y", "acceleration_y", (1, 1)), "F_y static": ("y", "static", (1, 2))}


def wrench_error_maps(params, students: dict, n: int = 201) -> dict:
    """The plant's position-dependent wrench over the stroke, entry by entry, beside what
    the basis_ff students (``students``: axis -> BasisFF) learned of it: E_ij(x, y) of
    the commanded acceleration of axis j (the learned field of that acceleration over -m,
    m the true mass) and the static force on axis i [N] (the levitation force through E
    and the cable slab: the learned static field with its sign turned), each without its
    mean (a constant is the mass error's, or held by the integrator), and the plant's
    field split by effect (mmpa_model.effects: the entry with every other effect off)."""
    from mmpa_model.effects import only
    from mmpa_model.true_wrench import TrueWrench

    x0, x1, y0, y1 = params.stroke
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    mass = params.true_inertia()[0]

    def entry(p, out: int, inp: int) -> np.ndarray:
        wrench = TrueWrench(p)
        M = wrench.matrix(X, Y)
        if inp == 2:   # a static force [N]: the levitation force through M, the cable
            return M[out, 2] * p.levitation_wrench()[2] + wrench.cable(X, Y)[out]
        return M[out, inp]

    out = {}
    for name, (axis, signal, (i, j)) in FIELD_ENTRIES.items():
        if axis not in students:
            continue
        scale = 1.0 if j == 2 else -1.0 / mass
        true = entry(params, i, j)
        learned = students[axis].field(signal, X, Y) * (-1.0 if j == 2 else scale)
        t, g = true - true.mean(), learned - learned.mean()
        parts = {}
        for effect in ("magnet lattice", "array misalignment", "coil grid", "coil tolerances",
                       "cable slab"):
            part = entry(only(params, effect), i, j)
            if effect == "array misalignment":
                part = part - entry(only(params, "magnet lattice"), i, j)
            if float(np.std(part)) > 1e-12:
                parts[effect] = float(np.std(part))
        out[name] = {"true": t, "learned": g, "extent": (x0, x1, y0, y1),
                     "unit": "N" if j == 2 else "", "rms_true": float(np.sqrt(np.mean(t**2))),
                     "rms_residual": float(np.sqrt(np.mean((g - t) ** 2))),
                     "rms_by_effect": parts}
    return out


def wrench_error(path: Path, maps: dict) -> None:
    """Per map: the plant's over the stroke, the learned one on the same colour scale
    (the larger of the two: a field the plant lacks shows what was learned of it), and
    their difference on a scale of its own (printed in the title)."""
    plt = _plt()
    fig, axes = plt.subplots(len(maps), 3, figsize=(13, 4.0 * len(maps)),
                             layout="constrained")
    for row, (name, m) in zip(np.atleast_2d(axes), maps.items(), strict=True):
        scale = max(np.abs(m["true"]).max(), np.abs(m["learned"]).max(), 1e-12)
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


def coverage_map(path: Path, coverage, stroke) -> None:
    """The cells the training tasks scanned over (novelty.Coverage) on the stroke."""
    plt = _plt()
    grid = np.zeros(coverage.n_x * coverage.n_y)
    grid[np.asarray(coverage.cells, dtype=np.int64)] = 1.0
    grid = grid.reshape(coverage.n_x, coverage.n_y)
    extent = (coverage.x0, coverage.x0 + coverage.n_x * coverage.cell, coverage.y0,
              coverage.y0 + coverage.n_y * coverage.cell)
    fig, ax = plt.subplots(figsize=(5.5, 5), layout="constrained")
    ax.imshow(grid.T, origin="lower", extent=extent, cmap="Greens", vmin=0, vmax=1.5,
              interpolation="nearest")
    x0, x1, y0, y1 = stroke
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k--", lw=1, label="stroke")
    ax.set_title(f"cells of {coverage.cell * 1e3:g} mm the training tasks scanned over "
                 f"({len(coverage.cells)} of {coverage.n_x * coverage.n_y})", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_figures(run_dir: Path, model_dir: Path, study) -> dict:
    """The report's PNGs; the test set's ratios and the wrench-error maps' numbers."""
    from mmpa_model.parameters import load_parameters
    from tail_ilc_ff.models.model import read_model

    recon = model_dir / "x" / "reconstruction.png"
    if recon.exists():
        (run_dir / "reconstruction.png").write_bytes(recon.read_bytes())
    train, test = study.evaluations["train"], study.evaluations[study.test_key]
    figure5(run_dir / "figure5.png", train, test, study.sample_time)
    ratios = distribution(run_dir / "test_distribution.png", test.peaks, test.ids)
    convergence(run_dir / "ilc_convergence.png", study.train_histories, study.noise_floor)
    novelty_plot(run_dir / "novelty.png", dict(test.novelty), study.out_of_class_novelty)
    models = {a: read_model(model_dir / a) for a in ("x", "y") if (model_dir / a).exists()}
    out = {"test_ratios": ratios, "wrench_error": {"markdown": ""}}
    students = {a: m.students["basis_ff"] for a, m in models.items()
                if "basis_ff" in m.students}
    first = next(iter(models.values()), None)
    if first is not None and first.novelty.coverage is not None:
        coverage_map(run_dir / "coverage.png", first.novelty.coverage,
                     load_parameters(study.plant).stroke)
    if students:
        maps = wrench_error_maps(load_parameters(study.plant), students)
        wrench_error(run_dir / "wrench_error.png", maps)
        default = next(iter(models.values())).default_policy
        text = [f"What basis_ff learned (the default is `{default}`), over the stroke: "
                + "; ".join(f"{a}: {len(st.waves)} wavevectors (periods "
                            + ", ".join(f"{2 * np.pi / np.hypot(*k) * 1e3:.3f} mm at "
                                        f"{np.degrees(np.arctan2(k[1], k[0])):.2f} deg"
                                        for k in st.waves[:8])
                            + (", ..." if len(st.waves) > 8 else "") + "), spline "
                            + (f"{st.design.grid.h * 1e3:.1f} mm" if st.design.grid else
                               "none") for a, st in students.items()) + "."]
        text += [f"{name}: rms {m['rms_true']:.3g} {m['unit']} in the plant ("
                 + ", ".join(f"{e} {v:.2g}" for e, v in m["rms_by_effect"].items())
                 + f"), rms of learned - true {m['rms_residual']:.3g}"
                 + (f" ({m['rms_residual'] / m['rms_true']:.1%})" if m["rms_true"] > 1e-12
                    else "") for name, m in maps.items()]
        text.append("Where the training tasks never went, the maps extrapolate what was "
                    "never measured (the coverage map shows where they went).")
        out["wrench_error"] = {"markdown": " ".join(text),
                               **{k: {"rms_true": m["rms_true"],
                                      "rms_residual": m["rms_residual"],
                                      "rms_by_effect": m["rms_by_effect"]}
                                  for k, m in maps.items()}}
    return out
