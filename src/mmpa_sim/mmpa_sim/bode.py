"""``ros2 run mmpa_sim bode [-o FILE.png]``: Bode plot of the nominal and the true plant
with the controller and the loop, and a table of the model's main numbers."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from mmpa_model.frequency_response import (
    margin_grid,
    mode_gain,
    nominal_frf,
    nominal_margins,
    true_frf,
    true_loops,
    true_margins,
)
from mmpa_model.parameters import load_parameters
from tail_ilc_core.trajectory import AXES


def model_table(params) -> str:
    """Markdown table of mass, inertias, modes, noise, and the loops' margins."""
    inertia_n, inertia_t = params.nominal_inertia(), params.true_inertia()
    lines = ["| DOF | nominal / true inertia | crossover nominal / true [Hz] | "
             "phase margin [deg] | modulus margin | noise rms |",
             "|---|---|---|---|---|---|"]
    units = ["kg", "kg", "kg", "kg m²", "kg m²", "kg m²"]
    noise_units = ["nm", "nm", "nm", "nrad", "nrad", "nrad"]
    for i, (mn, mt) in enumerate(zip(nominal_margins(params), true_margins(params),
                                     strict=True)):
        lines.append(
            f"| {AXES[i]} | {inertia_n[i]:.4g} / {inertia_t[i]:.4g} {units[i]} | "
            f"{mn.crossover_hz:.1f} / {mt.crossover_hz:.1f} | {mn.phase_margin_deg:.1f} / "
            f"{mt.phase_margin_deg:.1f} | {mn.modulus_margin:.2f} / {mt.modulus_margin:.2f} | "
            f"{params.noise_rms[i] * 1e9:.2g} {noise_units[i]} |")
    modes = ", ".join(f"{f:.0f} Hz (ζ = {z:g})" for f, z in
                      zip(params.mode_frequencies, params.mode_damping, strict=True))
    lines.append("")
    lines.append(f"Flexible modes: {modes}; commutation error ε = {params.commutation_eps:g} "
                 f"at pitch {params.magnet_pitch * 1e3:g} mm; delay {params.delay_samples} "
                 f"sample(s) of {params.sample_time * 1e6:g} µs.")
    return "\n".join(lines)


def notch_table(params) -> str:
    """The true loops' margins without and with the notches of ``notch_frequencies``,
    and 1 / max |L| near each flexible mode (the gain margin the mode leaves)."""
    freqs = margin_grid(params)
    modes = list(params.mode_frequencies)
    lines = ["| DOF | controller | crossover [Hz] | phase margin [deg] | modulus margin | "
             "gain margin above crossover | " + " | ".join(f"margin at the {f:.0f} Hz mode"
                                                           for f in modes) + " |",
             "|---|---|---|---|---|---|" + "---|" * len(modes)]
    for label, variant in (("no notch", params.replace(notch=False)),
                           (f"notch at {', '.join(f'{f:g}' for f in params.notch_frequencies)}"
                            f" Hz (depth {params.notch_depth:g}, width "
                            f"{params.notch_width:g})", params.replace(notch=True))):
        loops = true_loops(variant, freqs)
        for i, m in enumerate(true_margins(variant)[:2]):
            gains = [20 * np.log10(1 / mode_gain(loops[i], freqs, f)) for f in modes]
            lines.append(f"| {AXES[i]} | {label} | {m.crossover_hz:.1f} | "
                         f"{m.phase_margin_deg:.1f} | {m.modulus_margin:.2f} | "
                         f"{20 * np.log10(m.gain_margin):.1f} dB | "
                         + " | ".join(f"{g:.1f} dB" for g in gains) + " |")
    return "\n".join(lines)


def plot(params, axes: list[str], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    freqs = margin_grid(params, 3000)
    nom = nominal_frf(params, freqs)
    tru = true_frf(params, freqs)
    fig, ax = plt.subplots(2, len(axes), figsize=(6.5 * len(axes), 7), sharex=True,
                           squeeze=False)
    for col, name in enumerate(axes):
        i = AXES.index(name)
        curves = [("nominal plant $\\hat P$", nom.P[i], "C0", "--"),
                  ("true plant $P$", tru["P"][:, i, i], "C0", "-"),
                  ("controller $K$", nom.K[i], "C1", "-"),
                  ("true loop $P z^{-d} K$", tru["P"][:, i, i] * nom.delay[i] * nom.K[i],
                   "C2", "-"),
                  ("true $J$", tru["J"][:, i, i], "C3", "-")]
        for label, h, color, style in curves:
            ax[0, col].loglog(freqs, np.abs(h), style, color=color, label=label, lw=1.2)
            phase = np.degrees(np.unwrap(np.angle(h)))
            phase -= 360.0 * np.ceil((phase[0] - 90.0) / 360.0)  # start in (-270, 90]
            ax[1, col].semilogx(freqs, phase, style, color=color, lw=1.2)
        ax[0, col].axhline(1.0, color="k", lw=0.5)
        ax[0, col].set_title(f"{name}: MMPA plant, controller, loop")
        ax[0, col].set_ylabel("magnitude [m/N | N/m]" if i < 3 else "magnitude [rad/(N m)]")
        ax[1, col].set_ylabel("phase [deg]")
        ax[1, col].set_xlabel("frequency [Hz]")
        ax[0, col].grid(True, which="both", alpha=0.3)
        ax[1, col].grid(True, which="both", alpha=0.3)
        ax[0, col].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ros2 run mmpa_sim bode", description=__doc__)
    parser.add_argument("-o", "--output", default="mmpa_bode.png", help="PNG to write")
    parser.add_argument("--config", default=None,
                        help="params file (default mmpa_model's config/mmpa.yaml)")
    parser.add_argument("--axes", default="x,z", help="comma-separated DOFs to plot")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    axes = args.axes.split(",")
    unknown = [a for a in axes if a not in AXES]
    if unknown:
        parser.error(f"--axes: unknown {unknown}; choose from {' '.join(AXES)}")
    params = load_parameters(args.config)
    plot(params, axes, args.output)
    print(model_table(params))
    print("\nThe true plant's loops without and with the notch (`notch` in mmpa_model's "
          f"config/mmpa.yaml, now {'on' if params.notch else 'off'}):\n")
    print(notch_table(params))
    print(f"\nwrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
