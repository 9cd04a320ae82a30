"""Figures of training: loss curves per student, DPCA reconstruction against n_l."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _label(ax, xlabel: str, ylabel: str, title: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()


def _save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_curves(path: Path, curves: dict) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(curves), figsize=(5 * len(curves), 3.6), squeeze=False)
    for ax, (name, c) in zip(axes[0], curves.items(), strict=True):
        ax.semilogy(c["train"], label="train")
        val = np.array(c["val"], dtype=float)
        ok = np.isfinite(val)
        ax.semilogy(np.nonzero(ok)[0], val[ok], "o-", ms=2, label="validation")
        _label(ax, "epoch", "MSE (standardized)", name)
    _save(plt, fig, path)


def plot_reconstruction(path: Path, report: dict) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.8))
    for key, label in (("reconstruction_f", "feedforward, training"),
                       ("reconstruction_f_val", "feedforward, held out")):
        curve = np.array(report[key])
        ax.semilogy(np.arange(len(curve)), np.maximum(curve, 1e-12), label=label)
    ax.axvline(report["n_l_f"], color="k", ls="--", lw=0.8, label=f"n_l = {report['n_l_f']}")
    _label(ax, "n_l", "mean ||f - T_D T_E f|| [N]", "DPCA reconstruction (eta, first term)")
    _save(plt, fig, path)
