"""The ros2cli jazzy arguments of every verb the front end implements: names, short
forms, defaults and help as ros2cli has them, plus three of this front end's own
(``--spin-time`` discovery, ``--wait-timeout``, ``--duration``)."""
from __future__ import annotations

import argparse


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


def _target(p, name: tuple[str, str], kind: tuple[str, str], values: tuple[str, str],
            stdin_help: str) -> None:
    """NAME TYPE [VALUES | --stdin]: what pub, service call and send_goal share (the
    values as YAML, default '{}')."""
    p.add_argument(name[0], help=name[1])
    p.add_argument(kind[0], help=kind[1])
    group = p.add_mutually_exclusive_group()
    group.add_argument(values[0], nargs="?", default="{}", help=values[1])
    group.add_argument("--stdin", action="store_true", help=stdin_help)


def _node_argument(p) -> None:
    """node_name and --include-hidden-nodes of the param verbs that name one node."""
    p.add_argument("node", metavar="node_name", help="Name of the ROS node")
    p.add_argument("--include-hidden-nodes", action="store_true",
                   help="Consider hidden nodes as well")


def _node_timeout(p) -> None:
    p.add_argument("--timeout", metavar="N", type=int, default=1, help="Wait for N seconds "
                   "until node becomes available (default %(default)s sec)")
    _common(p)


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

    p = topic.add_parser("bw")
    p.add_argument("topic_name", metavar="topic",
                   help="Topic name to monitor for bandwidth utilization")
    p.add_argument("--window", "-w", type=_positive_int, default=100, metavar="WINDOW",
                   help="maximum window size, in # of messages, for calculating rate "
                   "(default: 100)")
    p.add_argument("--duration", type=float, default=0.0, help=argparse.SUPPRESS)
    _common(p)
    p = topic.add_parser("delay")
    p.add_argument("topic_name", metavar="topic",
                   help="Topic name to calculate the delay for")
    p.add_argument("--window", "-w", type=_positive_int, default=10000,
                   help="window size, in # of messages, for calculating rate, string to "
                   "(default: 10000)")
    p.add_argument("--duration", type=float, default=0.0, help=argparse.SUPPRESS)
    _common(p)
    p = topic.add_parser("type")
    p.add_argument("topic_name", help="Name of the ROS topic to get type (e.g. '/chatter')")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Consider hidden topics as well")
    _common(p)
    p = topic.add_parser("find")
    p.add_argument("topic_type", help="Name of the ROS topic type to filter for (e.g. "
                   "'std_msgs/msg/String')")
    p.add_argument("-c", "--count-topics", action="store_true",
                   help="Only display the number of topics discovered")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Consider hidden topics as well")
    _common(p)
    p = topic.add_parser("pub")
    _target(p, ("topic_name", "Name of the ROS topic to publish to (e.g. '/chatter')"),
            ("message_type", "Type of the ROS message (e.g. 'std_msgs/String')"),
            ("values", "Values to fill the message with in YAML format (e.g. 'data: Hello "
             "World')"), "Read values from standard input")
    p.add_argument("-r", "--rate", metavar="N", type=_positive, default=1.0,
                   help="Publishing rate in Hz (default: 1)")
    p.add_argument("-p", "--print", metavar="N", type=int, default=1,
                   help="Only print every N-th published message (default: 1)")
    times = p.add_mutually_exclusive_group()
    times.add_argument("-1", "--once", action="store_true",
                       help="Publish one message and exit")
    times.add_argument("-t", "--times", type=_unsigned, default=0,
                       help="Publish this number of times and then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=_unsigned, default=None,
                   help="Wait until finding the specified number of matching subscriptions. "
                   "Defaults to 1 when using \"-1\"/\"--once\"/\"--times\", otherwise "
                   "defaults to 0.")
    p.add_argument("--max-wait-time-secs", type=_positive, default=None,
                   help="Maximum time in seconds to wait for matching subscriptions")
    p.add_argument("--keep-alive", metavar="N", type=_positive, default=0.1,
                   help="Keep publishing node alive for N seconds after the last msg "
                   "(default: 0.1)")
    p.add_argument("--qos-profile", choices=["system_default", "sensor_data",
                                             "services_default", "parameters",
                                             "parameter_events"], default="system_default",
                   help="Quality of service preset profile to publish with (default: "
                   "system_default)")
    p.add_argument("--qos-depth", metavar="N", type=int, default=None)
    p.add_argument("--qos-history", choices=["system_default", "keep_last", "keep_all"])
    p.add_argument("--qos-reliability", choices=["system_default", "reliable",
                                                 "best_effort"])
    p.add_argument("--qos-durability", choices=["system_default", "transient_local",
                                                "volatile"])
    _common(p)

    service = verbs.add_parser("service").add_subparsers(dest="sub", required=True)
    p = service.add_parser("find")
    p.add_argument("service_type", help="Name of the ROS service type to filter for")
    p.add_argument("-c", "--count-services", action="store_true",
                   help="Only display the number of services discovered")
    p.add_argument("--include-hidden-services", action="store_true",
                   help="Consider hidden services as well")
    _common(p)
    p = service.add_parser("info")
    p.add_argument("service_name", help="Name of the ROS service to get info (e.g. "
                   "'/add_two_ints')")
    p.add_argument("--include-hidden-services", action="store_true",
                   help="Consider hidden services as well")
    _common(p)
    p = service.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--include-hidden-services", action="store_true")
    _common(p)
    p = service.add_parser("type")
    p.add_argument("service_name")
    _common(p)
    p = service.add_parser("call")
    _target(p, ("service_name", "Name of the ROS service to call to (e.g. '/add_two_ints')"),
            ("service_type", "Type of the ROS service (e.g. 'std_srvs/srv/Empty')"),
            ("values", "Values to fill the service request with in YAML format (e.g. "
             "'{a: 1, b: 2}')"), "Read values from standard input")
    p.add_argument("-r", "--rate", metavar="N", type=float,
                   help="Repeat the call at a specific rate in Hz")
    _common(p, wait=True)

    action = verbs.add_parser("action").add_subparsers(dest="sub", required=True)
    p = action.add_parser("type")
    p.add_argument("action_name", help="Name of the ROS action to get info (e.g. "
                   "'/fibonacci')")
    _common(p)
    p = action.add_parser("info")
    p.add_argument("action_name", help="Name of the ROS action to get info (e.g. "
                   "'/fibonacci')")
    p.add_argument("-t", "--show-types", action="store_true",
                   help="Additionally show the action type")
    p.add_argument("-c", "--count", action="store_true",
                   help="Only display the number of action clients and action servers")
    _common(p)
    p = action.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    _common(p)
    p = action.add_parser("send_goal")
    _target(p, ("action_name", "Name of the ROS action (e.g. '/fibonacci')"),
            ("action_type", "Type of the ROS action (e.g. "
             "'example_interfaces/action/Fibonacci')"),
            ("goal", "Goal request values in YAML format (e.g. '{order: 10}')"),
            "Read goal from standard input")
    p.add_argument("-f", "--feedback", action="store_true",
                   help="Echo feedback messages for the goal")
    _common(p, wait=True)

    param = verbs.add_parser("param").add_subparsers(dest="param_verb", required=True)
    p = param.add_parser("list")
    p.add_argument("node", nargs="?", default=None)
    _common(p)
    p = param.add_parser("get")
    _node_argument(p)
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("--hide-type", action="store_true", help="Hide the type information")
    _node_timeout(p)
    p = param.add_parser("set")
    p.add_argument("node", metavar="node_name", help="Name of the ROS node")
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("value", help="Value of the parameter")
    _common(p)
    p = param.add_parser("describe")
    _node_argument(p)
    p.add_argument("names", metavar="parameter_names", nargs="+",
                   help="Names of the parameters")
    _node_timeout(p)
    p = param.add_parser("delete")
    _node_argument(p)
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    _node_timeout(p)
    p = param.add_parser("load")
    _node_argument(p)
    p.add_argument("parameter_file", help="Parameter file")
    p.add_argument("--no-use-wildcard", action="store_true",
                   help="Do not load parameters in the '/**' namespace into the node")
    _node_timeout(p)
    p = param.add_parser("dump")
    p.add_argument("node")
    _common(p)

    node = verbs.add_parser("node").add_subparsers(dest="sub", required=True)
    p = node.add_parser("list")
    p.add_argument("-a", "--all", action="store_true",
                   help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true",
                   help="Only display the number of nodes discovered")
    _common(p)
    p = node.add_parser("info")
    p.add_argument("node_name", help="Node name to request information")
    p.add_argument("--include-hidden", action="store_true",
                   help="Display hidden topics, services, and actions as well")
    _common(p)

    interface = verbs.add_parser("interface").add_subparsers(dest="sub", required=True)
    p = interface.add_parser("show")
    comments = p.add_mutually_exclusive_group()
    comments.add_argument("--all-comments", action="store_true",
                          help="Show all comments, including for nested interface "
                          "definitions")
    comments.add_argument("--no-comments", action="store_true",
                          help="Show no comments or whitespace")
    p.add_argument("type", help="Show an interface definition (e.g. "
                   "'example_interfaces/msg/String'). Passing '-' reads the argument from "
                   "stdin.")
    p = interface.add_parser("list")
    p.add_argument("-m", "--only-msgs", action="store_true",
                   help="Print out only the message types")
    p.add_argument("-s", "--only-srvs", action="store_true",
                   help="Print out only the service types")
    p.add_argument("-a", "--only-actions", action="store_true",
                   help="Print out only the action types")
    p = interface.add_parser("proto")
    p.add_argument("type", help="Show an interface definition (e.g. "
                   "'example_interfaces/msg/String')")
    p.add_argument("--no-quotes", action="store_true",
                   help="if true output has no outer quotes.")
    interface.add_parser("packages")
    p = interface.add_parser("package")
    p.add_argument("package_name", help="Name of the ROS package")
    return root
