"""``ros2 run mmpa_sim budget [--trajectory train-0100]``: where the tracking error of a
class trajectory in x comes from: feedback alone, mass feedforward, mass feedforward
with each part of the plant/model gap removed, and with the whole gap removed."""
from __future__ import annotations

import argparse
import sys

from mmpa_model.closed_loop import ClosedLoopSimulator
from mmpa_model.feedforward import mass_feedforward
from mmpa_model.parameters import MMPAParameters, load_parameters

# What separates the true plant from the nominal model, and the value that removes it.
MODEL_GAP = {"mass_error": 0.0, "inertia_error": 0.0, "damping": (0.0,) * 6,
             "commutation_eps": 0.0, "wrench_error_terms": (0.0,) * 6, "mode_input": None,
             "force_to_torque_lever": 0.0}


def without_gap(params: MMPAParameters, names) -> MMPAParameters:
    changes = {n: (0.0,) * len(params.mode_input) if n == "mode_input" else MODEL_GAP[n]
               for n in names}
    return params.replace(**changes)


def peak_cv_error(params: MMPAParameters, traj, feedforward: bool, seed: int = 0) -> float:
    """Peak |e_x| in the constant-velocity window of one trial of ``traj`` in x [m]."""
    f = mass_feedforward(params, 0, traj.acceleration, traj.jerk, traj.snap) \
        if feedforward else None
    _, metrics = ClosedLoopSimulator(params).axis_trial(0, traj.position, f,
                                                        traj.constant_velocity_mask(), seed)
    return metrics.peak_error_constant_velocity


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
    from trajectory_server.trajectory_class import class_trajectory

    parser = argparse.ArgumentParser(prog="ros2 run mmpa_sim budget", description=__doc__)
    parser.add_argument("--trajectory", type=class_trajectory, default="train-0100",
                        help="id of a class member")
    parser.add_argument("--config", default=None,
                        help="params file (default mmpa_model's config/mmpa.yaml)")
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    traj = args.trajectory
    rows = budget(load_parameters(args.config), traj)
    p = traj.profile
    print(f"peak |e_x| in the constant-velocity window of {traj.id}: "
          f"{p.displacement:.4g} m, v {p.max_velocity:.3g} m/s, a {p.max_acceleration:.3g} "
          f"m/s^2, j {p.max_jerk:.3g} m/s^3, d {p.max_snap:.3g} m/s^4")
    print("| case | peak error [nm] | / mass feedforward |\n|---|---|---|")
    for name, value in rows:
        print(f"| {name} | {value * 1e9:.2f} | {value / rows[1][1]:.3g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
