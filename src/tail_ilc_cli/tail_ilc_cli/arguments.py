"""The arguments several verbs share, as ros2cli jazzy has them (names, short forms,
defaults, help), plus three of this front end's own (``--spin-time`` discovery,
``--wait-timeout``, ``--duration``). Each verb's own are in its module (topic_verb.py,
service_verb.py, ...)."""
from __future__ import annotations

import argparse


def common(p, wait=False):
    p.add_argument("--spin-time", type=float, default=2.0,
                   help="Spin time in seconds to wait for discovery (no daemon here; "
                   "longer on a loaded machine or a large graph)")
    p.add_argument("-s", "--use-sim-time", action="store_true",
                   help="Enable ROS simulation time")
    p.add_argument("--no-daemon", action="store_true", help="Do not spawn nor use an "
                   "already running daemon (there is none here)")
    if wait:  # this front end's: ros2cli waits for the service or server forever
        p.add_argument("--wait-timeout", type=float, default=None, help="give up waiting "
                       "for the service or action server after this long [s] (default: wait)")
    elif "--timeout" not in p._option_string_actions:
        p.add_argument("--timeout", type=float, default=10.0, help=argparse.SUPPRESS)


def listing(p, noun: str, hidden: bool = True) -> None:
    """The list verbs' options as ros2cli has them: -t, -c (only the count) and, where
    the graph can hide them, --include-hidden-<noun>s."""
    p.add_argument("-t", "--show-types", action="store_true",
                   help=f"Additionally show the {noun} type")
    p.add_argument("-c", f"--count-{noun}s", action="store_true",
                   help=f"Only display the number of {noun}s discovered")
    if hidden:
        p.add_argument(f"--include-hidden-{noun}s", action="store_true",
                       help=f"Consider hidden {noun}s as well")


def unsigned(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is not an unsigned integer")
    return value


def positive_int(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive integer")
    return value


def positive(text: str) -> float:
    value = float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive float")
    return value


def qos(p):
    """ros2cli's add_qos_arguments for a subscription (preset sensor_data)."""
    p.add_argument("--qos-profile", choices=["system_default", "sensor_data",
                                             "services_default", "parameters",
                                             "parameter_events"], default="sensor_data",
                   help="Quality of service preset profile to subscribe with (default: "
                   "sensor_data)")
    p.add_argument("--qos-depth", metavar="N", type=int, default=None,
                   help="Queue size setting to subscribe with (overrides depth value of "
                   "--qos-profile option)")
    p.add_argument("--qos-history", choices=["system_default", "keep_last", "keep_all"],
                   default=None, help="History of samples setting to subscribe with")
    p.add_argument("--qos-reliability", choices=["system_default", "reliable", "best_effort"],
                   default=None, help="Quality of service reliability setting to subscribe "
                   "with")
    p.add_argument("--qos-durability", choices=["system_default", "transient_local",
                                                "volatile"], default=None,
                   help="Quality of service durability setting to subscribe with")


def target(p, name: tuple[str, str], kind: tuple[str, str], values: tuple[str, str],
            stdin_help: str) -> None:
    """NAME TYPE [VALUES | --stdin]: what pub, service call and send_goal share (the
    values as YAML, default '{}')."""
    p.add_argument(name[0], help=name[1])
    p.add_argument(kind[0], help=kind[1])
    group = p.add_mutually_exclusive_group()
    group.add_argument(values[0], nargs="?", default="{}", help=values[1])
    group.add_argument("--stdin", action="store_true", help=stdin_help)


def node_argument(p) -> None:
    """node_name and --include-hidden-nodes of the param verbs that name one node."""
    p.add_argument("node", metavar="node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true",
                   help="Consider hidden nodes as well")


def node_timeout(p) -> None:
    p.add_argument("--timeout", metavar="N", type=int, default=1, help="Wait for N seconds "
                   "until node becomes available (default %(default)s sec)")
    common(p)
