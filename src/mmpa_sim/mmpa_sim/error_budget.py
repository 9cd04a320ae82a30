"""``ros2 run mmpa_sim budget [--tasks 8] [--config plant.yaml]``: where the tracking
error of the planar class's test tasks comes from (the peak over every DOF of a task
in its scanning windows, median over the tasks): feedback alone, mass feedforward, mass
feedforward with each effect of the plant/model gap removed and with each alone on the
nominal plant (mmpa_model.effects), and with the whole gap removed (the noise floor)."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.effects import EFFECTS, only, without
from mmpa_model.feedforward import mass_feedforward
from mmpa_model.parameters import MMPAParameters, load_parameters
from tail_ilc_core.trajectory import AXES, task_windows, windows_mask


def peak_errors(params: MMPAParameters, task, feedforward: bool, seed: int = 0,
                sim: ClosedLoopSimulator | None = None) -> tuple[float, float]:
    """Peak |e| of x and y of a task (a trajectory, or the trajectories of its axes) in
    its scanning windows and over the whole trial, one trial with mass feedforward (or
    none) [m]."""
    task = task if isinstance(task, list) else [task]
    window = windows_mask(task[0].n_samples, task[0].sample_time, task_windows(task))
    dofs = {AXES.index(t.axis): t for t in task}
    forces = {d: mass_feedforward(params, d, t.acceleration, t.jerk, t.snap)
              if feedforward else None for d, t in dofs.items()}
    signals, _ = (sim or ClosedLoopSimulator(params)).task_trial(
        {d: t.position for d, t in dofs.items()}, forces, window, seed)
    return (float(np.max(np.abs(signals.error[:2, window]))),
            float(np.max(np.abs(signals.error[:2]))))


def peak_cv_error(params: MMPAParameters, task, feedforward: bool, seed: int = 0) -> float:
    """Peak |e| of x and y of a task in its scanning windows, one trial [m]."""
    return peak_errors(params, task, feedforward, seed)[0]


def budget(params: MMPAParameters, tasks: list) -> list[tuple[str, tuple[float, float]]]:
    """(case, (median peak error in the scanning windows, over the whole trial) [m]) over
    ``tasks``."""
    def median(p: MMPAParameters, feedforward: bool = True) -> tuple[float, float]:
        sim = ClosedLoopSimulator(p)
        peaks = np.array([peak_errors(p, t, feedforward, i, sim) for i, t in enumerate(tasks)])
        return float(np.median(peaks[:, 0])), float(np.median(peaks[:, 1]))

    rows = [("feedback only", median(params, False)), ("mass feedforward", median(params))]
    rows += [(f"mass feedforward, without {name}", median(without(params, [name])))
             for name in EFFECTS]
    rows += [(f"mass feedforward, {name} alone", median(only(params, name)))
             for name in EFFECTS]
    rows.append(("mass feedforward, no gap at all (noise floor)",
                 median(without(params, EFFECTS))))
    return rows


def main(argv: list[str] | None = None) -> int:
    from trajectory_server.trajectory_class import class_file, load_class

    parser = argparse.ArgumentParser(prog="ros2 run mmpa_sim budget", description=__doc__)
    parser.add_argument("--tasks", type=int, default=8,
                        help="the first N tasks of the planar class's test set (default 8)")
    parser.add_argument("--task", default="", help="one task id instead (test-0003, ...)")
    parser.add_argument("--config", default=None,
                        help="params file (default mmpa_model's config/mmpa.yaml)")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    if not 1 <= args.tasks <= 1000:
        parser.error(f"--tasks {args.tasks}: must be in 1..1000")
    try:
        params = load_parameters(args.config)
    except (OSError, ValueError) as exc:
        parser.error(str(exc))
    planar = load_class(class_file("planar_class.yaml"), params.stroke)
    ids = [args.task] if args.task else [f"test-{i:04d}" for i in range(args.tasks)]
    try:
        tasks = [planar.task(i) for i in ids]
    except KeyError as exc:
        parser.error(exc.args[0])
    rows = budget(params, tasks)
    print(f"peak |e| of x and y in the scanning windows, median over {len(tasks)} task(s) "
          f"of the planar class ({', '.join(ids[:4])}{', ...' if len(ids) > 4 else ''})")
    mass = rows[1][1]
    print("| case | scanning [nm] | / mass feedforward | whole trial [nm] | / mass "
          "feedforward |\n|---|---|---|---|---|")
    for name, (scan, whole) in rows:
        print(f"| {name} | {scan * 1e9:.2f} | {scan / mass[0]:.3g} | {whole * 1e9:.1f} | "
              f"{whole / mass[1]:.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
