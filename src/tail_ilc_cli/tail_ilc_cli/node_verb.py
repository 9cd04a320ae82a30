"""``ros2 node list|info``: each sub-verb's arguments (as ros2node has them) and its
main."""
from __future__ import annotations

from tail_ilc_cli import graph
from tail_ilc_cli.arguments import common
from tail_ilc_common.graph_names import node_names

NEEDS_NODE = True


def add_arguments(verbs) -> None:
    node = verbs.add_parser("node").add_subparsers(dest="sub", required=True)
    p = node.add_parser("list")
    p.set_defaults(main=list_verb)
    p.add_argument("-a", "--all", action="store_true",
                   help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true",
                   help="Only display the number of nodes discovered")
    common(p)
    p = node.add_parser("info")
    p.set_defaults(main=info_verb)
    p.add_argument("node_name", help="Node name to request information")
    p.add_argument("--include-hidden", action="store_true",
                   help="Display hidden topics, services, and actions as well")
    common(p)


def list_verb(node, executor, args) -> int:
    names = node_names(node, args.all)
    print(len(names) if args.count_nodes else "\n".join(names))
    return 0


def info_verb(node, executor, args) -> int:
    print(graph.node_info(node, args.node_name, args.include_hidden))
    return 0
