"""``ros2 run ilc_expert convergence [--task test-0000] [-o FILE.png]``: the ILC of one
task of the planar class (every axis at once) against the simulator core, trial by
trial, beside mass feedforward and the sensor-noise floor, with the certificate curve
|Q (1 - J L)|; a table on stdout and a figure. An offline design check: the node and
build_dataset run the same ILC through the sim's ROS service."""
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
from tail_ilc_core.trajectory import AXES, task_windows, windows_mask


def noise_floor(sim: ClosedLoopSimulator, task, seeds=range(10)) -> float:
    """Mean peak |e| over the axes in the task's scanning windows of a stage held at rest
    at its start: what noise alone gives."""
    window = windows_mask(task[0].n_samples, task[0].sample_time, task_windows(task))
    rest = {AXES.index(t.axis): np.full(t.n_samples, t.position[0]) for t in task}
    return float(np.mean([max(m.peak_error_constant_velocity for m in
                              sim.task_trial(rest, {}, window, s)[1].values())
                          for s in seeds]))


def run_ilc(params, task, settings: ILCSettings, mode: str, max_trials: int):
    sim = ClosedLoopSimulator(params)
    learner = Learner(params, {AXES.index(t.axis): t for t in task}, settings, mode)
    trial = core_trial_runner(sim, task, seed_base=10_000)
    return sim, learner, learner.learn(trial, max_trials, tolerance=0.0, patience=max_trials)


def main(argv: list[str] | None = None) -> int:
    from trajectory_server.trajectory_class import class_file, load_class

    parser = argparse.ArgumentParser(prog="ros2 run ilc_expert convergence", description=__doc__)
    parser.add_argument("--task", default="test-0000", help="id of a planar class task")
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--q-cutoff", type=float, default=ILCSettings.defaults().q_cutoff_hz,
                        help="[Hz]")
    parser.add_argument("--mode", default="correction", choices=("correction", "total"))
    parser.add_argument("-o", "--output", default=None, help="PNG to write")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    params = load_parameters()
    try:
        task = load_class(class_file("planar_class.yaml"), params.stroke).task(args.task)
    except KeyError as exc:
        parser.error(exc.args[0])
    settings = ILCSettings.defaults(q_cutoff_hz=args.q_cutoff)
    try:
        sim, learner, result = run_ilc(params, task, settings, args.mode, args.trials)
    except ValueError as exc:
        parser.error(str(exc))
    floor = noise_floor(sim, task)
    peaks = [max(h.values()) for h in result.history]
    cert = max(learner.certificates.values(), key=lambda c: c.value)
    print(f"ILC of {args.task}, axes {', '.join(t.axis for t in task)} ({args.mode} mode), "
          f"Q cutoff {args.q_cutoff:g} Hz: certificate max|Q(1-JL)| = {cert.value:.3f} at "
          f"{cert.frequency_hz:.0f} Hz; |1-JL| reaches 1 at {cert.first_unity_hz:.0f} Hz")
    print("| trial | peak error over the axes in the scanning windows [nm] | / noise floor |")
    print("|---|---|---|")
    for k, p in enumerate(peaks):
        label = f"{k} (mass feedforward)" if k == 0 and args.mode == "correction" else str(k)
        print(f"| {label} | {p * 1e9:.2f} | {p / floor:.2f} |")
    print(f"noise floor (stage at rest, mean of 10 seeds): {floor * 1e9:.2f} nm; best trial "
          f"{result.best_trial}: {min(peaks) * 1e9:.2f} nm = {peaks[0] / min(peaks):.0f}x "
          f"below trial 0")
    if args.output:
        plot(args.output, params, settings, peaks, floor, result, task)
        print(f"wrote {args.output}")
    return 0


def plot(path, params, settings, peaks, floor, result, task) -> None:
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
    t = task[0].time
    window = windows_mask(task[0].n_samples, task[0].sample_time, task_windows(task))
    for traj in task:
        shown = np.where(window, result.error[AXES.index(traj.axis)] * 1e9, np.nan)
        ax[1].plot(t, shown, lw=0.8, label=f"best ILC trial, {traj.axis}")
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
