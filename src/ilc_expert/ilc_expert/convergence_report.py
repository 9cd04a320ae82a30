"""``ros2 run ilc_expert convergence [--trajectory train-0100] [-o FILE.png]``: the ILC of
one class trajectory against the simulator core, trial by trial, beside mass feedforward
and the sensor-noise floor, with the certificate curve |Q (1 - J L)|; a table on stdout
and a figure. An offline design check: the node and build_dataset run the same ILC
through the sim's ROS service."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from ilc_expert.certificate import convergence_curves
from ilc_expert.frequency_ilc import ILCSettings
from ilc_expert.learning import Learner
from ilc_expert.offline import core_trial_runner
from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.parameters import load_parameters


def noise_floor(sim: ClosedLoopSimulator, traj, seeds=range(10)) -> float:
    """Mean peak |e| in the scanning window of a stage at rest: what noise alone gives."""
    window = traj.constant_velocity_mask()
    rest = np.zeros(traj.n_samples)
    return float(np.mean([sim.axis_trial(0, rest, None, window, s)[1]
                          .peak_error_constant_velocity for s in seeds]))


def run_ilc(params, traj, settings: ILCSettings, mode: str, max_trials: int):
    sim = ClosedLoopSimulator(params)
    learner = Learner(params, {0: traj}, settings, mode)
    trial = core_trial_runner(sim, traj, seed_base=10_000)
    return sim, learner, learner.learn(trial, max_trials, tolerance=0.0, patience=max_trials)


def main(argv: list[str] | None = None) -> int:
    from trajectory_server.trajectory_class import class_trajectory

    parser = argparse.ArgumentParser(prog="ros2 run ilc_expert convergence", description=__doc__)
    parser.add_argument("--trajectory", type=class_trajectory, default="train-0100",
                        help="id of a class member")
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--q-cutoff", type=float, default=ILCSettings.defaults().q_cutoff_hz,
                        help="[Hz]")
    parser.add_argument("--mode", default="correction", choices=("correction", "total"))
    parser.add_argument("-o", "--output", default=None, help="PNG to write")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    traj = args.trajectory
    params = load_parameters()
    settings = ILCSettings.defaults(q_cutoff_hz=args.q_cutoff)
    try:
        sim, learner, result = run_ilc(params, traj, settings, args.mode, args.trials)
    except ValueError as exc:
        parser.error(str(exc))
    floor = noise_floor(sim, traj)
    peaks = [h[0] for h in result.history]
    cert = learner.certificates[0]
    print(f"ILC of {traj.id} in x ({args.mode} mode), Q cutoff {args.q_cutoff:g} Hz: "
          f"certificate max|Q(1-JL)| = {cert.value:.3f} at {cert.frequency_hz:.0f} Hz; "
          f"|1-JL| reaches 1 at {cert.first_unity_hz:.0f} Hz")
    print("| trial | peak error in the constant-velocity window [nm] | / noise floor |")
    print("|---|---|---|")
    for k, p in enumerate(peaks):
        label = f"{k} (mass feedforward)" if k == 0 and args.mode == "correction" else str(k)
        print(f"| {label} | {p * 1e9:.2f} | {p / floor:.2f} |")
    print(f"noise floor (stage at rest, mean of 10 seeds): {floor * 1e9:.2f} nm; best trial "
          f"{result.best_trial}: {min(peaks) * 1e9:.2f} nm = {peaks[0] / min(peaks):.0f}x "
          f"below trial 0")
    if args.output:
        plot(args.output, params, settings, peaks, floor, result, traj)
        print(f"wrote {args.output}")
    return 0


def plot(path, params, settings, peaks, floor, result, traj) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(16, 4.2))
    ax[0].semilogy(range(len(peaks)), np.array(peaks) * 1e9, "o-", label="ILC")
    ax[0].axhline(floor * 1e9, color="k", ls="--", label="noise floor")
    ax[0].set_xlabel("trial")
    ax[0].set_ylabel("peak |e| in scan window [nm]")
    ax[0].legend()
    ax[0].grid(True, which="both", alpha=0.3)
    t = traj.time
    window = traj.constant_velocity_mask()
    ax[1].plot(t[window], result.error[0][window] * 1e9, lw=0.8, label="best ILC trial")
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("error in scan window [nm]")
    ax[1].legend()
    curves = convergence_curves(params, 0, settings)
    ax[2].loglog(curves["freqs_hz"], curves["one_minus_JL"], label="|1 - J L| (true J)")
    ax[2].loglog(curves["freqs_hz"], curves["Q"], label="|Q|")
    ax[2].loglog(curves["freqs_hz"], curves["QJL"], label="|Q (1 - J L)|")
    ax[2].axhline(1.0, color="k", lw=0.6)
    ax[2].set_ylim(1e-4, 20)
    ax[2].set_xlabel("frequency [Hz]")
    ax[2].legend(fontsize=8)
    ax[2].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
