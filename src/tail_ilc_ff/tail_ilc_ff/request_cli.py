"""``ros2 run tail_ilc_ff request --displacement 0.12 --max-velocity 0.3 ... [--run]``:
a user's request from the shell. Asks trajectory_server for the trajectory (of any
duration; 0 = the shortest that holds the move), the feedforward server for the signal
(by default the whole feedforward training measured best), optionally mmpa_sim for a
trial with it, and prints the result (CSV and PNG when asked). ``--axis x,y`` moves both
planar axes at once (a diagonal move): one reference and one feedforward per axis, one
trial."""
from __future__ import annotations

import argparse
import sys

import numpy as np
import rclpy
from rclpy.utilities import remove_ros_args

from tail_ilc_common.conversions import from_float64_field
from tail_ilc_common.service_call import ServiceTimeout, call_service
from tail_ilc_msgs.msg import MotionProfile
from tail_ilc_msgs.srv import GenerateTrajectory, GetFeedforward, RunTrial


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_ff request", description=__doc__)
    p.add_argument("--displacement", type=float, default=0.2, help="[m]")
    p.add_argument("--max-velocity", type=float, default=0.3, help="[m/s]")
    p.add_argument("--max-acceleration", type=float, default=7.5, help="[m/s^2]")
    p.add_argument("--max-jerk", type=float, default=375.0, help="[m/s^3]")
    p.add_argument("--max-snap", type=float, default=3.5e4, help="[m/s^4]")
    p.add_argument("--start-time", type=float, default=0.1, help="[s]")
    p.add_argument("--duration", type=float, default=0.0,
                   help="trial length [s]; 0 = the shortest that holds the move (default)")
    p.add_argument("--axis", default="x", help="x, y, ... or several at once: x,y")
    p.add_argument("--policy", default="", help="default: the whole feedforward the "
                   "training measured best (the server's default_policy)")
    p.add_argument("--run", action="store_true", help="run a trial on /mmpa_sim/run_trial")
    p.add_argument("--csv", default=None, help="write time, reference, feedforward[, error]")
    p.add_argument("--png", default=None, help="plot reference, feedforward[, error]")
    p.add_argument("--timeout", type=float, default=20.0, help="per service call [s]")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = rclpy.create_node("tail_ilc_ff_request")
    try:
        return request(node, args)
    except ServiceTimeout as exc:
        print(f"request: {exc} (is the node running?)", file=sys.stderr)
        return 3
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class Refused(Exception):
    """A service said no: its message, and exit code 2."""


def axis_feedforward(node, clients, axis: str, args):
    """Generate the trajectory of ``axis`` and ask the server for its feedforward."""
    gen_client, ff_client = clients
    gen = call_service(node, gen_client, GenerateTrajectory.Request(
        profile=MotionProfile(displacement=args.displacement, max_velocity=args.max_velocity,
                              max_acceleration=args.max_acceleration,
                              max_jerk=args.max_jerk, max_snap=args.max_snap),
        axis=axis, start_time=args.start_time, duration=args.duration), args.timeout)
    if not gen.success:
        raise Refused(f"trajectory refused: {gen.message}")
    traj = gen.trajectory
    ff = call_service(node, ff_client, GetFeedforward.Request(reference=traj,
                                                              policy=args.policy), args.timeout)
    if not ff.success:
        raise Refused(f"feedforward refused ({axis}): {ff.message}")
    force = from_float64_field(ff.feedforward.force)
    print(f"trajectory {traj.id} ({axis}): {len(traj.position)} samples "
          f"({len(traj.position) * traj.sample_time:.3f} s), move {traj.move_time:.3f} s, "
          f"scan window {traj.constant_velocity_start:.3f}-{traj.constant_velocity_end:.3f} s")
    print(f"feedforward {ff.feedforward.policy} ({axis}): peak {np.max(np.abs(force)):.4g} N, "
          f"computed in {ff.compute_time * 1e3:.2f} ms; novelty {ff.novelty:.3g} "
          f"({'in' if ff.in_distribution else 'OUT OF'} distribution)")
    return traj, ff


def run_trial(node, refs, answers, timeout: float) -> dict[str, np.ndarray]:
    """One trial of the references with the answers on the sim; the error per axis [m]."""
    policy = "+".join(sorted({a.feedforward.policy for a in answers}))
    res = call_service(node, node.create_client(RunTrial, "mmpa_sim/run_trial"),
                       RunTrial.Request(references=refs,
                                        feedforward=[a.feedforward for a in answers],
                                        policy=policy), timeout)
    if not res.success:
        raise Refused(f"trial refused: {res.message}")
    errors = {}
    for axis in res.result.axes:
        errors[axis.axis] = from_float64_field(axis.error)
        print(f"trial ({axis.axis}): peak error in the scan window "
              f"{axis.peak_error_constant_velocity:.3e} m, rms "
              f"{axis.rms_error_constant_velocity:.3e} m, overall peak "
              f"{axis.peak_error:.3e} m")
    return errors


def write_csv(path: str, t: np.ndarray, refs, answers, errors) -> None:
    """time, then per axis position [m], feedforward [N] (and error [m] after --run)."""
    cols, header = [t], ["time_s"]
    for ref, ans in zip(refs, answers, strict=True):
        cols += [from_float64_field(ref.position), from_float64_field(ans.feedforward.force)]
        header += [f"position_{ref.axis}_m", f"feedforward_{ref.axis}_N"]
        if errors is not None:
            cols.append(errors[ref.axis])
            header.append(f"error_{ref.axis}_m")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(header),
               comments="")


def request(node, args) -> int:
    axes = [a.strip() for a in args.axis.split(",") if a.strip()]
    if not axes or len(set(axes)) != len(axes):
        print(f"--axis {args.axis!r}: name each axis once (x, y or x,y)", file=sys.stderr)
        return 2
    clients = (node.create_client(GenerateTrajectory, "trajectory_server/generate"),
               node.create_client(GetFeedforward, "tail_ilc_ff/get_feedforward"))
    try:
        pairs = [axis_feedforward(node, clients, axis, args) for axis in axes]
        refs, answers = [p[0] for p in pairs], [p[1] for p in pairs]
        errors = run_trial(node, refs, answers, args.timeout) if args.run else None
    except Refused as exc:
        print(exc, file=sys.stderr)
        return 2
    t = np.arange(len(refs[0].position)) * refs[0].sample_time
    if args.csv:
        write_csv(args.csv, t, refs, answers, errors)
        print(f"wrote {args.csv}")
    if args.png:
        plot(args.png, t, refs, answers, errors)
        print(f"wrote {args.png}")
    return 0


def plot(path, t, refs, answers, errors) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 3 if errors is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(8, 2.4 * rows), sharex=True)
    for ref, ans in zip(refs, answers, strict=True):
        ax[0].plot(t, from_float64_field(ref.position), label=ref.axis)
        ax[1].plot(t, from_float64_field(ans.feedforward.force),
                   label=f"{ref.axis}: {ans.feedforward.policy}")
        if errors is not None:
            ax[2].plot(t, errors[ref.axis] * 1e9, lw=0.7, label=ref.axis)
    ax[0].set_ylabel("reference [m]")
    ax[1].set_ylabel("feedforward [N]")
    ax[1].legend(fontsize=7)
    if errors is not None:
        ax[2].axvspan(refs[0].constant_velocity_start, refs[0].constant_velocity_end, alpha=0.15)
        ax[2].set_ylabel("error [nm]")
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
