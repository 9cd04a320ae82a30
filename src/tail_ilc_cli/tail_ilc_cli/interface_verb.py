"""``ros2 interface show|list|packages|package|proto``: each sub-verb's arguments (as
ros2interface has them) and its main; reading the interface files is interface.py's."""
from __future__ import annotations

import sys

from tail_ilc_cli.interface import interfaces, prototype, show

NEEDS_NODE = False   # the ament index and the files alone


def add_arguments(verbs) -> None:
    interface = verbs.add_parser("interface").add_subparsers(dest="sub", required=True)
    p = interface.add_parser("show")
    p.set_defaults(main=show_verb)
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
    p.set_defaults(main=list_verb)
    p.add_argument("-m", "--only-msgs", action="store_true",
                   help="Print out only the message types")
    p.add_argument("-s", "--only-srvs", action="store_true",
                   help="Print out only the service types")
    p.add_argument("-a", "--only-actions", action="store_true",
                   help="Print out only the action types")
    p = interface.add_parser("proto")
    p.set_defaults(main=proto_verb)
    p.add_argument("type", help="Show an interface definition (e.g. "
                   "'example_interfaces/msg/String')")
    p.add_argument("--no-quotes", action="store_true",
                   help="if true output has no outer quotes.")
    interface.add_parser("packages").set_defaults(main=packages_verb)
    p = interface.add_parser("package")
    p.set_defaults(main=package_verb)
    p.add_argument("package_name", help="Name of the ROS package")


def show_verb(args) -> int:
    name = sys.stdin.readline().strip() if args.type == "-" else args.type
    print(show(name, not args.no_comments, args.all_comments))
    return 0


def proto_verb(args) -> int:
    text = prototype(args.type)
    print(text if args.no_quotes else f'"{text}"')
    return 0


def packages_verb(args) -> int:
    print("\n".join(sorted(interfaces())))
    return 0


def package_verb(args) -> int:
    known = interfaces()
    if args.package_name not in known:
        raise LookupError(f"Unknown package '{args.package_name}'")
    print("\n".join(known[args.package_name]))
    return 0


def list_verb(args) -> int:
    known = interfaces()
    kinds = [(flag, title, kind) for flag, title, kind in (
        (args.only_msgs, "Messages:", "msg"), (args.only_srvs, "Services:", "srv"),
        (args.only_actions, "Actions:", "action"))]
    chosen = [k for k in kinds if k[0]] or kinds
    for _flag, title, kind in chosen:
        print(title)
        for package in sorted(known):
            for name in known[package]:
                if name.split("/")[1] == kind:
                    print(f"    {name}")
    return 0
