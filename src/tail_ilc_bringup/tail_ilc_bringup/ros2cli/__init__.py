"""The everyday ros2cli verbs for the project's pip environment (the ROS 2 Jazzy wheels
have no ros2cli): ``topic list|info|echo|hz``, ``service list|type|call``, ``action
list|send_goal``, ``param list|get|set|dump``, ``node list|info``, ``interface show``,
with ros2cli's arguments and output formats as far as they apply. ``tools/ros2`` (the
``ros2`` front end) hands them here; ``run``, ``pkg`` and ``bag`` it does itself."""
from __future__ import annotations

import argparse
import sys

VERBS = ("topic", "service", "action", "param", "node", "interface")


def _common(p, wait=False):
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


def _unsigned(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is not an unsigned integer")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive integer")
    return value


def _positive(text: str) -> float:
    value = float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive float")
    return value


def _qos(p):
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


def parser() -> argparse.ArgumentParser:
    root = argparse.ArgumentParser(prog="ros2")
    verbs = root.add_subparsers(dest="verb", required=True)

    topic = verbs.add_parser("topic").add_subparsers(dest="sub", required=True)
    p = topic.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--include-hidden-topics", action="store_true")
    _common(p)
    p = topic.add_parser("info")
    p.add_argument("topic_name")
    p.add_argument("-v", "--verbose", action="store_true")
    _common(p)
    p = topic.add_parser("echo")
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?",
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    _qos(p)
    p.add_argument("--csv", action="store_true", help="Output all recursive fields "
                   "separated by commas (e.g. for plotting).")
    p.add_argument("--field", default=None, help="Echo a selected field of a message. Use "
                   "'.' to select sub-fields.")
    p.add_argument("--full-length", "-f", action="store_true", help="Output all elements "
                   "for arrays, bytes, and string with a length > '--truncate-length'")
    p.add_argument("--truncate-length", "-l", type=_unsigned, default=128,
                   help="The length to truncate arrays, bytes, and string to (default: 128)")
    p.add_argument("--no-arr", action="store_true", help="Don't print array fields of "
                   "messages")
    p.add_argument("--no-str", action="store_true", help="Don't print string fields of "
                   "messages")
    p.add_argument("--flow-style", action="store_true", help="Print collections in the "
                   "block style (not available with csv format)")
    p.add_argument("--no-lost-messages", action="store_true", help="Don't report when a "
                   "message is lost")
    p.add_argument("--raw", action="store_true", help="Echo the raw binary representation")
    p.add_argument("--filter", dest="filter_expr", help="Python expression to filter "
                   "messages that are printed (m: the message)")
    p.add_argument("--once", action="store_true", help="Print the first message received "
                   "and then exit.")
    p.add_argument("--timeout", metavar="N", type=_positive, default=None,
                   help="Set a timeout in seconds for waiting")
    p.add_argument("--include-message-info", "-i", action="store_true",
                   help="Shows the associated message info.")
    _common(p)
    p = topic.add_parser("hz")
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("--window", "-w", dest="window_size", type=_positive_int, default=10000,
                   metavar="WINDOW", help="window size, in # of messages, for calculating "
                   "rate (default: 10000)")
    p.add_argument("--filter", dest="filter_expr", default=None, metavar="EXPR",
                   help="only measure messages matching the specified Python expression")
    p.add_argument("--wall-time", dest="use_wtime", action="store_true",
                   help="calculates rate using wall time (always, here)")
    p.add_argument("--duration", type=float, default=0.0, help=argparse.SUPPRESS)
    _common(p)

    service = verbs.add_parser("service").add_subparsers(dest="sub", required=True)
    p = service.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--include-hidden-services", action="store_true")
    _common(p)
    p = service.add_parser("type")
    p.add_argument("service_name")
    _common(p)
    p = service.add_parser("call")
    p.add_argument("service_name", help="Name of the ROS service to call to (e.g. "
                   "'/add_two_ints')")
    p.add_argument("service_type", help="Type of the ROS service (e.g. "
                   "'std_srvs/srv/Empty')")
    group = p.add_mutually_exclusive_group()
    group.add_argument("values", nargs="?", default="{}", help="Values to fill the service "
                       "request with in YAML format (e.g. '{a: 1, b: 2}')")
    group.add_argument("--stdin", action="store_true", help="Read values from standard input")
    p.add_argument("-r", "--rate", metavar="N", type=float,
                   help="Repeat the call at a specific rate in Hz")
    _common(p, wait=True)

    action = verbs.add_parser("action").add_subparsers(dest="sub", required=True)
    p = action.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    _common(p)
    p = action.add_parser("send_goal")
    p.add_argument("action_name", help="Name of the ROS action (e.g. '/fibonacci')")
    p.add_argument("action_type", help="Type of the ROS action (e.g. "
                   "'example_interfaces/action/Fibonacci')")
    group = p.add_mutually_exclusive_group()
    group.add_argument("goal", nargs="?", default="{}", help="Goal request values in YAML "
                       "format (e.g. '{order: 10}')")
    group.add_argument("--stdin", action="store_true", help="Read goal from standard input")
    p.add_argument("-f", "--feedback", action="store_true",
                   help="Echo feedback messages for the goal")
    _common(p, wait=True)

    param = verbs.add_parser("param").add_subparsers(dest="param_verb", required=True)
    p = param.add_parser("list")
    p.add_argument("node", nargs="?", default=None)
    _common(p)
    p = param.add_parser("get")
    p.add_argument("node", metavar="node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true",
                   help="Consider hidden nodes as well")
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("--hide-type", action="store_true", help="Hide the type information")
    p.add_argument("--timeout", metavar="N", type=int, default=1, help="Wait for N seconds "
                   "until node becomes available (default %(default)s sec)")
    _common(p)
    p = param.add_parser("set")
    p.add_argument("node", metavar="node_name", help="Name of the ROS node")
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("value", help="Value of the parameter")
    _common(p)
    p = param.add_parser("dump")
    p.add_argument("node")
    _common(p)

    node = verbs.add_parser("node").add_subparsers(dest="sub", required=True)
    _common(node.add_parser("list"))
    p = node.add_parser("info")
    p.add_argument("node_name")
    _common(p)

    interface = verbs.add_parser("interface").add_subparsers(dest="sub", required=True)
    p = interface.add_parser("show")
    p.add_argument("type")
    return root


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        return dispatch(args)
    except (LookupError, ValueError, TimeoutError) as exc:
        print(exc.args[0] if exc.args else str(exc), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


def _print_names(pairs, show_types: bool) -> None:
    for name, types in pairs:
        print(f"{name} [{', '.join(types)}]" if show_types else name)


def dispatch(args) -> int:
    if args.verb == "interface":
        from tail_ilc_bringup.ros2cli.interface import show
        print(show(args.type))
        return 0
    from tail_ilc_bringup.ros2cli import calls, graph, topic
    with graph.cli_node(args.spin_time) as (node, executor):
        if args.verb == "param":
            return calls.param(node, executor, args)
        key = (args.verb, args.sub)
        if key == ("topic", "list"):
            _print_names(graph.topics(node, args.include_hidden_topics), args.show_types)
        elif key == ("topic", "info"):
            print(graph.topic_info(node, args.topic_name, args.verbose))
        elif key == ("topic", "echo"):
            return topic.echo(node, executor, args)
        elif key == ("topic", "hz"):
            return topic.hz(node, executor, args)
        elif key == ("service", "list"):
            _print_names(graph.services(node, args.include_hidden_services), args.show_types)
        elif key == ("service", "type"):
            types = dict(graph.services(node, True)).get(args.service_name)
            if not types:
                raise LookupError(f"Unknown service {args.service_name!r}")
            print("\n".join(types))
        elif key == ("service", "call"):
            return calls.service_call(node, executor, args)
        elif key == ("action", "list"):
            _print_names(graph.actions(node), args.show_types)
        elif key == ("action", "send_goal"):
            return calls.send_goal(node, executor, args)
        elif key == ("node", "list"):
            print("\n".join(graph.node_names(node)))
        elif key == ("node", "info"):
            print(graph.node_info(node, args.node_name))
    return 0
