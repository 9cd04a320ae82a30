"""The everyday ros2cli verbs for the project's pip environment (the ROS 2 Jazzy wheels
have no ros2cli): ``topic list|info|echo|hz``, ``service list|type|call``, ``action
list|send_goal``, ``param list|get|set|dump``, ``node list|info``, ``interface show``,
with ros2cli's arguments and output formats as far as they apply. ``tools/ros2`` (the
``ros2`` front end) hands them here; ``run``, ``pkg`` and ``bag`` it does itself."""
from __future__ import annotations

import argparse
import sys

VERBS = ("topic", "service", "action", "param", "node", "interface")


def _common(p, spin=True):
    if spin:
        p.add_argument("--spin-time", type=float, default=2.0,
                       help="discovery time before answering [s] (no daemon here; "
                       "longer on a loaded machine or a large graph)")
    p.add_argument("--timeout", type=float, default=10.0, help="wait this long [s]")


def _printing(p):
    p.add_argument("--no-arr", action="store_true", help="do not print array fields")
    p.add_argument("--truncate-length", type=int, default=None,
                   help="truncate arrays and strings to this length")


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
    p.add_argument("topic")
    p.add_argument("type", nargs="?", default=None)
    p.add_argument("--once", action="store_true", help="print the first message and exit")
    p.add_argument("--times", "-n", type=int, default=0, help="exit after this many")
    p.add_argument("--field", default=None, help="print only this field, e.g. axes")
    p.add_argument("--duration", type=float, default=0.0, help="exit after this long [s]")
    p.add_argument("--qos-reliability", choices=("reliable", "best_effort"))
    p.add_argument("--qos-durability", choices=("volatile", "transient_local"))
    _printing(p)
    _common(p)
    p = topic.add_parser("hz")
    p.add_argument("topic")
    p.add_argument("type", nargs="?", default=None)
    p.add_argument("--window", "-w", type=int, default=10000)
    p.add_argument("--duration", type=float, default=0.0, help="exit after this long [s]")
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
    p.add_argument("service")
    p.add_argument("type")
    p.add_argument("values", nargs="?", default="", help="request fields as YAML")
    _printing(p)
    _common(p)

    action = verbs.add_parser("action").add_subparsers(dest="sub", required=True)
    p = action.add_parser("list")
    p.add_argument("-t", "--show-types", action="store_true")
    _common(p)
    p = action.add_parser("send_goal")
    p.add_argument("action")
    p.add_argument("type")
    p.add_argument("goal", nargs="?", default="", help="goal fields as YAML")
    p.add_argument("-f", "--feedback", action="store_true", help="print the feedback")
    p.add_argument("--result-timeout", type=float, default=600.0)
    _printing(p)
    _common(p)

    param = verbs.add_parser("param").add_subparsers(dest="param_verb", required=True)
    p = param.add_parser("list")
    p.add_argument("node", nargs="?", default=None)
    _common(p)
    for name in ("get", "set"):
        p = param.add_parser(name)
        p.add_argument("node")
        p.add_argument("name")
        if name == "set":
            p.add_argument("value")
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
