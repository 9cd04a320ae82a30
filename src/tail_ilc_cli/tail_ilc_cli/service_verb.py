"""``ros2 service list|info|type|find|call``: each sub-verb's arguments (as ros2service
has them) and its main; the call itself is calls.py's."""
from __future__ import annotations

from tail_ilc_cli import calls, graph
from tail_ilc_cli.arguments import common, listing, target

NEEDS_NODE = True


def add_arguments(verbs) -> None:
    service = verbs.add_parser("service").add_subparsers(dest="sub", required=True)
    p = service.add_parser("find")
    p.set_defaults(main=find_verb)
    p.add_argument("service_type", help="Name of the ROS service type to filter for")
    p.add_argument("-c", "--count-services", action="store_true",
                   help="Only display the number of services discovered")
    p.add_argument("--include-hidden-services", action="store_true",
                   help="Consider hidden services as well")
    common(p)
    p = service.add_parser("info")
    p.set_defaults(main=info_verb)
    p.add_argument("service_name", help="Name of the ROS service to get info (e.g. "
                   "'/add_two_ints')")
    p.add_argument("--include-hidden-services", action="store_true",
                   help="Consider hidden services as well")
    common(p)
    p = service.add_parser("list")
    p.set_defaults(main=list_verb)
    listing(p, "service")
    common(p)
    p = service.add_parser("type")
    p.set_defaults(main=type_verb)
    p.add_argument("service_name")
    common(p)
    p = service.add_parser("call")
    p.set_defaults(main=calls.service_call)
    target(p, ("service_name", "Name of the ROS service to call to (e.g. '/add_two_ints')"),
            ("service_type", "Type of the ROS service (e.g. 'std_srvs/srv/Empty')"),
            ("values", "Values to fill the service request with in YAML format (e.g. "
             "'{a: 1, b: 2}')"), "Read values from standard input")
    p.add_argument("-r", "--rate", metavar="N", type=float,
                   help="Repeat the call at a specific rate in Hz")
    common(p, wait=True)


def find_verb(node, executor, args) -> int:
    graph.print_found(graph.names_of_type(graph.services(node, args.include_hidden_services),
                                          args.service_type), args.count_services)
    return 0


def info_verb(node, executor, args) -> int:
    types = dict(graph.services(node, args.include_hidden_services)).get(args.service_name)
    if not types:
        raise LookupError(f"Unknown service '{args.service_name}'")
    print(f"Type: {types[0] if len(types) == 1 else types}")
    print(f"Clients count: {node.count_clients(args.service_name)}")
    print(f"Services count: {node.count_services(args.service_name)}")
    return 0


def list_verb(node, executor, args) -> int:
    graph.print_names(graph.services(node, args.include_hidden_services), args.show_types,
                      args.count_services)
    return 0


def type_verb(node, executor, args) -> int:
    types = dict(graph.services(node, True)).get(args.service_name)
    if not types:
        raise LookupError(f"Unknown service {args.service_name!r}")
    print("\n".join(types))
    return 0
