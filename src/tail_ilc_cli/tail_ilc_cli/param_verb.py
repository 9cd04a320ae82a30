"""``ros2 param list|get|set|dump|describe|delete|load``: each sub-verb's arguments (as
ros2param has them) and its main; the parameter services' calls are calls.py's."""
from __future__ import annotations

import re
import sys

import yaml

from tail_ilc_cli import calls
from tail_ilc_cli.arguments import common, node_argument, node_timeout
from tail_ilc_common.graph_names import node_names

NEEDS_NODE = True


def add_arguments(verbs) -> None:
    param = verbs.add_parser("param").add_subparsers(dest="param_verb", required=True)
    p = param.add_parser("list")
    p.set_defaults(main=list_verb)
    p.add_argument("node", metavar="node_name", nargs="?", default=None,
                   help="Name of the ROS node")
    p.add_argument("--filter", nargs=1, help="Only parameters matching the regex "
                   "expression will be showed. Supports `re` regex syntax.")
    p.add_argument("--include-hidden-nodes", action="store_true",
                   help="Consider hidden nodes as well")
    p.add_argument("--param-prefixes", nargs="+", default=[],
                   help="Only list parameters with the provided prefixes")
    p.add_argument("--param-type", action="store_true",
                   help="Print parameter types with parameter names")
    common(p)
    p = param.add_parser("get")
    p.set_defaults(main=_on_named_node(calls.param_get))
    node_argument(p)
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("--hide-type", action="store_true", help="Hide the type information")
    node_timeout(p)
    p = param.add_parser("set")
    p.set_defaults(main=_on_named_node(calls.param_set))
    p.add_argument("node", metavar="node_name", help="Name of the ROS node")
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    p.add_argument("value", help="Value of the parameter")
    common(p)
    p = param.add_parser("describe")
    p.set_defaults(main=_on_named_node(calls.param_describe))
    node_argument(p)
    p.add_argument("names", metavar="parameter_names", nargs="+",
                   help="Names of the parameters")
    node_timeout(p)
    p = param.add_parser("delete")
    p.set_defaults(main=_on_named_node(calls.param_delete))
    node_argument(p)
    p.add_argument("name", metavar="parameter_name", help="Name of the parameter")
    node_timeout(p)
    p = param.add_parser("load")
    p.set_defaults(main=_on_named_node(calls.param_load))
    node_argument(p)
    p.add_argument("parameter_file", help="Parameter file")
    p.add_argument("--no-use-wildcard", action="store_true",
                   help="Do not load parameters in the '/**' namespace into the node")
    node_timeout(p)
    p = param.add_parser("dump")
    p.set_defaults(main=_on_named_node(dump))
    p.add_argument("node")
    common(p)


def _on_named_node(call):
    """``call`` with the node the verb names made absolute first, as ros2param does."""
    def verb(node, executor, args) -> int:
        args.node = calls.absolute(args.node)
        return call(node, executor, args)
    return verb


def list_verb(node, executor, args) -> int:
    """The parameters of the node named (no header), or of every node of the graph
    (each under ``/node:`` when it has any), as ros2param lists them: sorted, those
    matching --filter (re.match), under --param-prefixes, with --param-type their types."""
    names = node_names(node, args.include_hidden_nodes)
    if args.node:
        target = calls.absolute(args.node)
        if target not in names:
            print("Node not found", file=sys.stderr)
            return 1
        names = [target]
    try:
        pattern = re.compile(args.filter[0]) if args.filter else None
    except re.error as exc:
        raise ValueError(f"--filter: {args.filter[0]!r} is not a regular expression "
                         f"({exc})") from None
    for target in sorted(names):
        found = calls.list_parameters(node, executor, target, args.timeout,
                                      args.param_prefixes)
        if pattern is not None:
            found = [n for n in found if pattern.match(n)]
        if not args.node and found:
            print(f"{target}:")
        types = (calls.parameter_types(node, executor, target, found, args.timeout)
                 if args.param_type else {})
        for name in found:
            print(f"  {name} (type: {types[name]})" if args.param_type else f"  {name}")
    return 0


def dump(node, executor, args) -> int:
    """A params file of the node, reusable with --params-file."""
    names = calls.list_parameters(node, executor, args.node, args.timeout)
    values = calls.get_parameters(node, executor, args.node, names, args.timeout)
    print(yaml.safe_dump({args.node: {"ros__parameters": values}}, sort_keys=True))  # (+ a
    #  blank line: ros2param prints yaml.dump's text)
    return 0
