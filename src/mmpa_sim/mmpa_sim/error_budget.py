"""``ros2 run mmpa_sim budget [--task test-0000]``: where the tracking error of a task of
the planar class comes from (the peak over its axes in its scanning windows): feedback
alone, mass feedforward, mass feedforward with each part of the plant/model gap removed,
and with the whole gap removed."""
from __future__ import annotations

import argparse
import sys

from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.feedforward import mass_feedforward
from mmpa_model.parameters import MMPAParameters, load_parameters
from tail_ilc_core.trajectory import AXES, task_windows, windows_mask

# What separates the true plant from the nominal model, and the value that removes it.
MODEL_GAP = {"mass_error": 0.0, "inertia_error": 0.0, "damping": (0.0,) * 6,
             "commutation_eps": 0.0, "wrench_error_terms": (0.0,) * 6, "mode_input": None,
             "force_to_torque_lever": 0.0}


def without_gap(params: MMPAParameters, names) -> MMPAParameters:
    changes = {n: (0.0,) * len(params.mode_input) if n == "mode_input" else MODEL_GAP[n]
               for n in names}
    return params.replace(**changes)


def peak_cv_error(params: MMPAParameters, task, feedforward: bool, seed: int = 0) -> float:
    """Peak |e| over the axes of a task (a trajectory, or the trajectories of its axes)
    in its scanning windows, one trial [m]."""
    task = task if isinstance(task, list) else [task]
    window = windows_mask(task[0].n_samples, task[0].sample_time, task_windows(task))
    dofs = {AXES.index(t.axis): t for t in task}
    forces = {d: mass_feedforward(params, d, t.acceleration, t.jerk, t.snap)
              if feedforward else None for d, t in dofs.items()}
    _, metrics = ClosedLoopSimulator(params).task_trial(
        {d: t.position for d, t in dofs.items()}, forces, window, seed)
    return max(m.peak_error_constant_velocity for m in metrics.values())


def budget(params: MMPAParameters, traj) -> list[tuple[str, float]]:
    rows = [("feedback only", peak_cv_error(params, traj, False)),
            ("mass feedforward", peak_cv_error(params, traj, True))]
    for name in MODEL_GAP:
        rows.append((f"mass feedforward, no {name}",
                     peak_cv_error(without_gap(params, [name]), traj, True)))
    rows.append(("mass feedforward, no gap at all (noise floor)",
                 peak_cv_error(without_gap(params, MODEL_GAP), traj, True)))
    return rows


def main(argv: list[str] | None = None) -> int:
    from trajectory_server.trajectory_class import class_file, load_class

    parser = argparse.ArgumentParser(prog="ros2 run mmpa_sim budget", description=__doc__)
    parser.add_argument("--task", default="test-0000", help="id of a planar class task")
    parser.add_argument("--config", default=None,
                        help="params file (default mmpa_model's config/mmpa.yaml)")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    params = load_parameters(args.config)
    try:
        task = load_class(class_file("planar_class.yaml"), params.stroke).task(args.task)
    except KeyError as exc:
        parser.error(exc.args[0])
    rows = budget(params, task)
    print(f"peak |e| over the axes of {args.task} in its scanning windows; " + "; ".join(
        f"{t.axis} from {t.position[0]:.3f} to {t.position[-1]:.3f} m, peak v "
        f"{abs(t.velocity).max():.3g} m/s, a {abs(t.acceleration).max():.3g} m/s^2"
        for t in task))
    print("| case | peak error [nm] | / mass feedforward |\n|---|---|---|")
    for name, value in rows:
        print(f"| {name} | {value * 1e9:.2f} | {value / rows[1][1]:.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
