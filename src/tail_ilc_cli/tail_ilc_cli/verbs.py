"""The everyday ros2cli verbs for the project's pip environment (the ROS 2 Jazzy wheels
have no ros2cli): ``topic list|info|echo|hz|bw|delay|pub|type|find``, ``service
list|info|type|call|find``, ``action list|info|type|send_goal``, ``param
list|get|set|dump|describe|delete|load``,
``node list|info``, ``interface show|list|packages|package|proto``,
with ros2cli's arguments and output formats as far as they apply. ``front_end.py`` (the
``ros2`` command) hands them here; ``run``, ``pkg`` and ``bag`` it does itself."""
from __future__ import annotations

import signal
import sys

from tail_ilc_cli.arguments import parser


def main(argv: list[str]) -> int:
    # Ctrl-C (or a SIGINT sent by a script) ends a verb with KeyboardInterrupt, also when
    # the process was started with SIGINT ignored (a background job of a shell script)
    signal.signal(signal.SIGINT, signal.default_int_handler)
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


def _print_found(names: list[str], count_only: bool) -> None:
    if count_only:
        print(len(names))
    elif names:
        print("\n".join(names))


def dispatch(args) -> int:
    if args.verb == "interface":
        from tail_ilc_cli import interface
        return interface.main(args)
    from tail_ilc_cli import calls, graph, topic
    from tail_ilc_common.graph_names import node_names
    with graph.cli_node(args.spin_time) as (node, executor):
        if args.verb == "param":
            return calls.param(node, executor, args)
        key = (args.verb, args.sub)
        if key == ("topic", "list"):
            _print_names(graph.topics(node, args.include_hidden_topics), args.show_types)
        elif key == ("topic", "info"):
            print(graph.topic_info(node, args.topic_name, args.verbose), end="")
        elif key == ("topic", "echo"):
            return topic.echo(node, executor, args)
        elif key == ("topic", "hz"):
            return topic.hz(node, executor, args)
        elif key == ("topic", "bw"):
            return topic.bw(node, executor, args)
        elif key == ("topic", "delay"):
            return topic.delay(node, executor, args)
        elif key == ("topic", "pub"):
            return topic.pub(node, executor, args)
        elif key == ("topic", "type"):
            types = dict(graph.topics(node, args.include_hidden_topics)).get(args.topic_name)
            print("\n".join(types or []))
            return 0 if types else 1
        elif key == ("topic", "find"):
            _print_found(graph.names_of_type(graph.topics(node, args.include_hidden_topics),
                                             args.topic_type), args.count_topics)
        elif key == ("service", "find"):
            _print_found(graph.names_of_type(graph.services(node,
                                                            args.include_hidden_services),
                                             args.service_type), args.count_services)
        elif key == ("action", "type"):
            types = dict(graph.actions(node)).get(args.action_name)
            print("\n".join(types or []))
            return 0 if types else 1
        elif key == ("action", "info"):
            print(graph.action_info(node, args.action_name, args.show_types, args.count))
        elif key == ("service", "list"):
            _print_names(graph.services(node, args.include_hidden_services), args.show_types)
        elif key == ("service", "type"):
            types = dict(graph.services(node, True)).get(args.service_name)
            if not types:
                raise LookupError(f"Unknown service {args.service_name!r}")
            print("\n".join(types))
        elif key == ("service", "info"):
            types = dict(graph.services(node, args.include_hidden_services)).get(
                args.service_name)
            if not types:
                raise LookupError(f"Unknown service '{args.service_name}'")
            print(f"Type: {types[0] if len(types) == 1 else types}")
            print(f"Clients count: {node.count_clients(args.service_name)}")
            print(f"Services count: {node.count_services(args.service_name)}")
        elif key == ("service", "call"):
            return calls.service_call(node, executor, args)
        elif key == ("action", "list"):
            _print_names(graph.actions(node), args.show_types)
        elif key == ("action", "send_goal"):
            return calls.send_goal(node, executor, args)
        elif key == ("node", "list"):
            names = node_names(node, args.all)
            print(len(names) if args.count_nodes else "\n".join(names))
        elif key == ("node", "info"):
            print(graph.node_info(node, args.node_name, args.include_hidden))
    return 0
