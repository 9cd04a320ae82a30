"""``ros2 run tail_ilc_ff request --displacement 0.12 --max-velocity 0.3 ... [--run]``:
a user's request from the shell. Asks trajectory_server for the trajectory, the
feedforward server for the signal, optionally mmpa_sim for a trial with it, and prints
the result (CSV and PNG when asked)."""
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
    p.add_argument("--axis", default="x")
    p.add_argument("--policy", default="", help="default: the server's default_policy")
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


def request(node, args) -> int:
    gen = call_service(node, node.create_client(GenerateTrajectory, "/trajectory_server/generate"),
                       GenerateTrajectory.Request(profile=MotionProfile(
                           displacement=args.displacement, max_velocity=args.max_velocity,
                           max_acceleration=args.max_acceleration, max_jerk=args.max_jerk,
                           max_snap=args.max_snap), axis=args.axis, start_time=args.start_time),
                       args.timeout)
    if not gen.success:
        print(f"trajectory refused: {gen.message}", file=sys.stderr)
        return 2
    traj = gen.trajectory
    ff = call_service(node, node.create_client(GetFeedforward, "/tail_ilc_ff/get_feedforward"),
                      GetFeedforward.Request(reference=traj, policy=args.policy), args.timeout)
    if not ff.success:
        print(f"feedforward refused: {ff.message}", file=sys.stderr)
        return 2
    force = from_float64_field(ff.feedforward.force)
    print(f"trajectory {traj.id}: {len(traj.position)} samples, move {traj.move_time:.3f} s, "
          f"scan window {traj.constant_velocity_start:.3f}-{traj.constant_velocity_end:.3f} s")
    print(f"feedforward {ff.feedforward.policy}: peak {np.max(np.abs(force)):.4g} N, computed in "
          f"{ff.compute_time * 1e3:.2f} ms; novelty {ff.novelty:.3g} "
          f"({'in' if ff.in_distribution else 'OUT OF'} distribution)")
    error = None
    if args.run:
        res = call_service(node, node.create_client(RunTrial, "/mmpa_sim/run_trial"),
                           RunTrial.Request(references=[traj], feedforward=[ff.feedforward],
                                            policy=ff.feedforward.policy), args.timeout)
        if not res.success:
            print(f"trial refused: {res.message}", file=sys.stderr)
            return 2
        axis = res.result.axes[0]
        error = from_float64_field(axis.error)
        print(f"trial: peak error in the scan window {axis.peak_error_constant_velocity:.3e} m, "
              f"rms {axis.rms_error_constant_velocity:.3e} m, overall peak {axis.peak_error:.3e} m")
    t = np.arange(len(force)) * traj.sample_time
    position = from_float64_field(traj.position)
    if args.csv:
        cols = [t, position, force] + ([error] if error is not None else [])
        header = "time_s,position_m,feedforward_N" + (",error_m" if error is not None else "")
        np.savetxt(args.csv, np.column_stack(cols), delimiter=",", header=header, comments="")
        print(f"wrote {args.csv}")
    if args.png:
        plot(args.png, t, position, force, error, traj)
        print(f"wrote {args.png}")
    return 0


def plot(path, t, position, force, error, traj) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 3 if error is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(8, 2.4 * rows), sharex=True)
    ax[0].plot(t, position)
    ax[0].set_ylabel("reference [m]")
    ax[1].plot(t, force)
    ax[1].set_ylabel("feedforward [N]")
    if error is not None:
        ax[2].plot(t, error * 1e9, lw=0.7)
        ax[2].axvspan(traj.constant_velocity_start, traj.constant_velocity_end, alpha=0.15)
        ax[2].set_ylabel("error [nm]")
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
