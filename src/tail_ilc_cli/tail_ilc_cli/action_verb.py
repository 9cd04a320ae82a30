"""``ros2 action list|info|type|send_goal``: each sub-verb's arguments (as ros2action has
them) and its main; the goal itself is calls.py's."""
from __future__ import annotations

from tail_ilc_cli import calls, graph
from tail_ilc_cli.arguments import common, listing, target

NEEDS_NODE = True


def add_arguments(verbs) -> None:
    action = verbs.add_parser("action").add_subparsers(dest="sub", required=True)
    p = action.add_parser("type")
    p.set_defaults(main=type_verb)
    p.add_argument("action_name", help="Name of the ROS action to get info (e.g. "
                   "'/fibonacci')")
    common(p)
    p = action.add_parser("info")
    p.set_defaults(main=info_verb)
    p.add_argument("action_name", help="Name of the ROS action to get info (e.g. "
                   "'/fibonacci')")
    p.add_argument("-t", "--show-types", action="store_true",
                   help="Additionally show the action type")
    p.add_argument("-c", "--count", action="store_true",
                   help="Only display the number of action clients and action servers")
    common(p)
    p = action.add_parser("list")
    p.set_defaults(main=list_verb)
    listing(p, "action", hidden=False)
    common(p)
    p = action.add_parser("send_goal")
    p.set_defaults(main=calls.send_goal)
    target(p, ("action_name", "Name of the ROS action (e.g. '/fibonacci')"),
            ("action_type", "Type of the ROS action (e.g. "
             "'example_interfaces/action/Fibonacci')"),
            ("goal", "Goal request values in YAML format (e.g. '{order: 10}')"),
            "Read goal from standard input")
    p.add_argument("-f", "--feedback", action="store_true",
                   help="Echo feedback messages for the goal")
    common(p, wait=True)


def type_verb(node, executor, args) -> int:
    types = dict(graph.actions(node)).get(args.action_name)
    print("\n".join(types or []))
    return 0 if types else 1


def info_verb(node, executor, args) -> int:
    print(graph.action_info(node, args.action_name, args.show_types, args.count))
    return 0


def list_verb(node, executor, args) -> int:
    graph.print_names(graph.actions(node), args.show_types, args.count_actions)
    return 0
