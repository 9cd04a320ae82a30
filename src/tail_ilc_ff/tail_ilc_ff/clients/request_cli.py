"""``ros2 run tail_ilc_ff request --displacement 0.12 --max-velocity 0.3 ... [--run]``:
a user's request from the shell. Asks trajectory_server for the trajectory of every axis
(any duration; 0 = the shortest that holds the moves), the feedforward server for the
signals of the whole task in one request (by default the whole feedforward training
measured best), optionally mmpa_sim for a trial with them, and prints the result (CSV
and PNG when asked). ``--axis x,y`` moves both planar axes at once, each with its own
profile (comma-separated values, one per axis; one value for all) and start
(``--start X,Y``); displacement 0 holds an axis at its start. ``--sequence N`` makes each
axis go back and forth N times with ``--dwell`` between the moves. ``--refine NAME``
then has the expert learn the task warm-started from the answer and append it to its
dataset NAME (where a server with ``dataset:=`` refits from)."""
from __future__ import annotations

import argparse
import re
import sys

import numpy as np
import rclpy
from rclpy.utilities import remove_ros_args

from tail_ilc_common.conversions import from_float64_field
from tail_ilc_common.service_call import ServiceTimeout, call_service, shared_service_qos
from tail_ilc_ff.errors import Refused
from tail_ilc_msgs.msg import MotionProfile
from tail_ilc_msgs.srv import GenerateSequence, GetFeedforward, RunTrial

PER_AXIS = ("displacement", "max_velocity", "max_acceleration", "max_jerk", "max_snap",
            "start", "start_time")


def floats(text: str) -> list[float]:
    """An argparse type: comma-separated numbers."""
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: comma-separated numbers expected") \
            from None


def attached(argv: list[str]) -> list[str]:
    """``--start -0.05,0.1`` as ``--start=-0.05,0.1``: argparse would take a value that
    starts with '-' and holds a comma for an option."""
    flags = {f"--{name.replace('_', '-')}" for name in PER_AXIS}
    out: list[str] = []
    for arg in argv:
        if out and out[-1] in flags and re.fullmatch(r"-[\d.][\d.eE+\-,]*", arg):
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


def parse_args(argv):
    argv = attached(list(argv))
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_ff request", description=__doc__)
    p.add_argument("--displacement", type=floats, default=[0.2], help="[m], per axis")
    p.add_argument("--max-velocity", type=floats, default=[0.3], help="[m/s], per axis")
    p.add_argument("--max-acceleration", type=floats, default=[7.5], help="[m/s^2], per axis")
    p.add_argument("--max-jerk", type=floats, default=[375.0], help="[m/s^3], per axis")
    p.add_argument("--max-snap", type=floats, default=[3.5e4], help="[m/s^4], per axis")
    p.add_argument("--start", type=floats, default=[0.0], help="start positions [m], per axis")
    p.add_argument("--start-time", type=floats, default=[0.1], help="[s], per axis")
    p.add_argument("--sequence", type=int, default=1,
                   help="moves per axis, back and forth (default 1)")
    p.add_argument("--dwell", type=float, default=0.1, help="rest between the moves [s]")
    p.add_argument("--duration", type=float, default=0.0,
                   help="trial length [s]; 0 = the shortest that holds every axis' moves")
    p.add_argument("--axis", default="x", help="x, y, ... or several at once: x,y")
    p.add_argument("--policy", default="", help="default: the whole feedforward the "
                   "training measured best (the server's default_policy)")
    p.add_argument("--run", action="store_true", help="run a trial on /mmpa_sim/run_trial")
    p.add_argument("--refine", default=None, metavar="DATASET",
                   help="then learn the task on /ilc_expert/learn, warm-started from this "
                   "answer, and append it to the expert's dataset DATASET")
    p.add_argument("--refine-trials", type=int, default=3, help="trials of --refine")
    p.add_argument("--csv", default=None, help="write time, reference, feedforward[, error]")
    p.add_argument("--png", default=None, help="plot reference, feedforward[, error]")
    p.add_argument("--timeout", type=float, default=20.0, help="per service call [s]")
    args = p.parse_args(argv)
    args.axes = [a.strip() for a in args.axis.split(",") if a.strip()]
    if not args.axes or len(set(args.axes)) != len(args.axes):
        p.error(f"--axis {args.axis!r}: name each axis once (x, y or x,y)")
    for name in PER_AXIS:
        values = getattr(args, name)
        if len(values) not in (1, len(args.axes)):
            p.error(f"--{name.replace('_', '-')}: {len(values)} values for {len(args.axes)} "
                    "axes (one per axis, or one for all)")
        setattr(args, name, values * len(args.axes) if len(values) == 1 else values)
    if not 1 <= args.sequence <= 100:
        p.error(f"--sequence {args.sequence}: 1..100 moves")
    return args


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



def trajectories(node, client, args, duration: float, axes=None) -> list:
    """The trajectory of every axis (of ``axes``, default all) of the task, of
    ``duration`` (0: each its shortest)."""
    out = []
    for i, axis in enumerate(args.axes):
        if axes is not None and axis not in axes:
            continue
        d = args.displacement[i]
        moves = [MotionProfile(displacement=d * (-1) ** m, max_velocity=args.max_velocity[i],
                               max_acceleration=args.max_acceleration[i],
                               max_jerk=args.max_jerk[i], max_snap=args.max_snap[i])
                 for m in range(args.sequence)]
        res = call_service(node, client, GenerateSequence.Request(
            moves=moves, dwell_times=[args.dwell] * args.sequence, axis=axis,
            start_position=args.start[i], start_time=args.start_time[i], duration=duration),
            args.timeout)
        if not res.success:
            raise Refused(f"trajectory refused ({axis}): {res.message}")
        out.append(res.trajectory)
    return out


def task(node, clients, args):
    """The trajectories of every axis (of one length) and the server's answer for them."""
    gen_client, ff_client = clients
    duration = args.duration
    if duration == 0.0:  # the shortest that holds every moving axis' moves
        moving = [a for a, d in zip(args.axes, args.displacement, strict=True) if d != 0.0]
        if not moving:
            raise Refused("every axis is held (displacement 0): give a --duration")
        shortest = trajectories(node, gen_client, args, 0.0, moving)
        duration = max(len(r.position) for r in shortest) * shortest[0].sample_time
    refs = trajectories(node, gen_client, args, duration)
    ff = call_service(node, ff_client, GetFeedforward.Request(references=refs,
                                                              policy=args.policy), args.timeout)
    if not ff.success:
        raise Refused(f"feedforward refused: {ff.message}")
    for traj, signal in zip(refs, ff.feedforwards, strict=True):
        force = from_float64_field(signal.force)
        windows = from_float64_field(traj.constant_velocity_windows).reshape(-1, 2)
        scans = ", ".join(f"{a:.3f}-{b:.3f}" for a, b in windows if b > a)
        print(f"trajectory {traj.id} ({traj.axis}): {len(traj.position)} samples "
              f"({len(traj.position) * traj.sample_time:.3f} s), from {traj.position[0]:.4g} "
              f"to {traj.position[-1]:.4g} m, scan windows "
              + (f"{scans} s" if scans else "none (held)"))
        print(f"feedforward {signal.policy} ({traj.axis}): peak {np.max(np.abs(force)):.4g} N")
    print(f"computed in {ff.compute_time * 1e3:.2f} ms; novelty {ff.novelty:.3g} "
          f"({'in' if ff.in_distribution else 'OUT OF'} distribution)")
    if "WARNING" in ff.message:   # the training's: the model is far from the expert
        print(ff.message[ff.message.index("WARNING"):])
    return refs, ff


def run_trial(node, refs, answer, timeout: float) -> dict[str, np.ndarray]:
    """One trial of the references with the answer's signals on the sim; the error per
    axis [m]."""
    res = call_service(node, node.create_client(RunTrial, "mmpa_sim/run_trial"),
                       RunTrial.Request(references=refs, feedforward=answer.feedforwards,
                                        policy=answer.feedforward.policy), timeout)
    if not res.success:
        raise Refused(f"trial refused: {res.message}")
    errors = {}
    for axis in res.result.axes:
        errors[axis.axis] = from_float64_field(axis.error)
        print(f"trial ({axis.axis}): peak error in the scan windows "
              f"{axis.peak_error_constant_velocity:.3e} m, rms "
              f"{axis.rms_error_constant_velocity:.3e} m; true position error "
              f"{axis.peak_true_error_constant_velocity:.3e} m, MA {axis.moving_average_peak:.3e}"
              f" m, MSD {axis.moving_std_peak:.3e} m; overall peak {axis.peak_error:.3e} m")
    return errors


def write_csv(path: str, t: np.ndarray, refs, answer, errors) -> None:
    """time, then per axis position [m], feedforward [N] (and error [m] after --run)."""
    cols, header = [t], ["time_s"]
    for ref, signal in zip(refs, answer.feedforwards, strict=True):
        cols += [from_float64_field(ref.position), from_float64_field(signal.force)]
        header += [f"position_{ref.axis}_m", f"feedforward_{ref.axis}_N"]
        if errors is not None:
            cols.append(errors[ref.axis])
            header.append(f"error_{ref.axis}_m")
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(header),
               comments="")


def refine(node, refs, answer, args) -> None:
    """The served task learned by the expert from the served signal, appended to the
    dataset ``args.refine``."""
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    from tail_ilc_msgs.action import LearnFeedforward
    client = ActionClient(node, LearnFeedforward, "ilc_expert/learn")
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        if not client.wait_for_server(timeout_sec=args.timeout):
            raise Refused("refine: action ilc_expert/learn not available")
        goal = LearnFeedforward.Goal(references=refs, max_trials=args.refine_trials,
                                     tolerance=0.0, initial_feedforward=answer.feedforwards,
                                     dataset=args.refine)
        sent = client.send_goal_async(goal)
        executor.spin_until_future_complete(sent, timeout_sec=args.timeout)
        if not sent.done() or not sent.result().accepted:
            raise Refused("refine: goal rejected (see the expert's log)")
        done = sent.result().get_result_async()
        executor.spin_until_future_complete(done, timeout_sec=60 * args.refine_trials)
        if not done.done():
            raise Refused("refine: no result in time")
        result = done.result().result
        print(f"refine: {result.trials} trials from {result.initial_policy}: "
              f"{result.message}")
        if not result.appended:
            raise Refused(f"refine: not appended to {args.refine}")
    finally:
        executor.remove_node(node)
        executor.shutdown()


def request(node, args) -> int:
    clients = (node.create_client(GenerateSequence, "trajectory_server/generate_sequence"),
               node.create_client(GetFeedforward, "tail_ilc_ff/get_feedforward",
                                  qos_profile=shared_service_qos()))
    try:
        refs, answer = task(node, clients, args)
        errors = run_trial(node, refs, answer, args.timeout) if args.run else None
        if args.refine:
            refine(node, refs, answer, args)
    except Refused as exc:
        print(exc, file=sys.stderr)
        return 2
    t = np.arange(len(refs[0].position)) * refs[0].sample_time
    if args.csv:
        write_csv(args.csv, t, refs, answer, errors)
        print(f"wrote {args.csv}")
    if args.png:
        plot(args.png, t, refs, answer, errors)
        print(f"wrote {args.png}")
    return 0


def plot(path, t, refs, answer, errors) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 3 if errors is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(8, 2.4 * rows), sharex=True)
    for ref, signal in zip(refs, answer.feedforwards, strict=True):
        ax[0].plot(t, from_float64_field(ref.position), label=ref.axis)
        ax[1].plot(t, from_float64_field(signal.force), label=f"{ref.axis}: {signal.policy}")
        if errors is not None:
            ax[2].plot(t, errors[ref.axis] * 1e9, lw=0.7, label=ref.axis)
    ax[0].set_ylabel("reference [m]")
    ax[1].set_ylabel("feedforward [N]")
    ax[1].legend(fontsize=7)
    if errors is not None:
        for ref in refs:
            windows = from_float64_field(ref.constant_velocity_windows).reshape(-1, 2)
            for start, end in windows[windows[:, 1] > windows[:, 0]]:
                ax[2].axvspan(start, end, alpha=0.15)
        ax[2].set_ylabel("error [nm]")
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
