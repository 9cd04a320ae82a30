"""``ros2 topic list|info|echo|hz|bw|delay|type|find|pub``: each sub-verb's arguments
(as ros2topic has them) and its main; what they subscribe, publish and print is
topic.py's, the graph's answers graph.py's."""
from __future__ import annotations

import argparse

from tail_ilc_cli import graph, topic
from tail_ilc_cli.arguments import (
    common,
    listing,
    positive,
    positive_int,
    qos,
    target,
    unsigned,
)

NEEDS_NODE = True


def add_arguments(verbs) -> None:
    topics = verbs.add_parser("topic").add_subparsers(dest="sub", required=True)
    p = topics.add_parser("list")
    p.set_defaults(main=list_verb)
    listing(p, "topic")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="List full details about each topic")
    common(p)
    p = topics.add_parser("info")
    p.set_defaults(main=info_verb)
    p.add_argument("topic_name")
    p.add_argument("-v", "--verbose", action="store_true")
    common(p)
    p = topics.add_parser("echo")
    p.set_defaults(main=topic.echo)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?",
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    qos(p)
    p.add_argument("--csv", action="store_true", help="Output all recursive fields "
                   "separated by commas (e.g. for plotting).")
    p.add_argument("--field", default=None, help="Echo a selected field of a message. Use "
                   "'.' to select sub-fields.")
    p.add_argument("--full-length", "-f", action="store_true", help="Output all elements "
                   "for arrays, bytes, and string with a length > '--truncate-length'")
    p.add_argument("--truncate-length", "-l", type=unsigned, default=128,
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
    p.add_argument("--timeout", metavar="N", type=positive, default=None,
                   help="Set a timeout in seconds for waiting")
    p.add_argument("--include-message-info", "-i", action="store_true",
                   help="Shows the associated message info.")
    common(p)
    p = topics.add_parser("hz")
    p.set_defaults(main=topic.hz)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("--window", "-w", dest="window_size", type=positive_int, default=10000,
                   metavar="WINDOW", help="window size, in # of messages, for calculating "
                   "rate (default: 10000)")
    p.add_argument("--filter", dest="filter_expr", default=None, metavar="EXPR",
                   help="only measure messages matching the specified Python expression")
    p.add_argument("--wall-time", dest="use_wtime", action="store_true",
                   help="calculates rate using wall time (always, here)")
    p.add_argument("--duration", type=float, default=0.0, help=argparse.SUPPRESS)
    common(p)

    p = topics.add_parser("bw")
    p.set_defaults(main=topic.bw)
    p.add_argument("topic_name", metavar="topic",
                   help="Topic name to monitor for bandwidth utilization")
    p.add_argument("--window", "-w", type=positive_int, default=100, metavar="WINDOW",
                   help="maximum window size, in # of messages, for calculating rate "
                   "(default: 100)")
    p.add_argument("--duration", type=float, default=0.0, help=argparse.SUPPRESS)
    common(p)
    p = topics.add_parser("delay")
    p.set_defaults(main=topic.delay)
    p.add_argument("topic_name", metavar="topic",
                   help="Topic name to calculate the delay for")
    p.add_argument("--window", "-w", type=positive_int, default=10000,
                   help="window size, in # of messages, for calculating rate, string to "
                   "(default: 10000)")
    p.add_argument("--duration", type=float, default=0.0, help=argparse.SUPPRESS)
    common(p)
    p = topics.add_parser("type")
    p.set_defaults(main=type_verb)
    p.add_argument("topic_name", help="Name of the ROS topic to get type (e.g. '/chatter')")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Consider hidden topics as well")
    common(p)
    p = topics.add_parser("find")
    p.set_defaults(main=find_verb)
    p.add_argument("topic_type", help="Name of the ROS topic type to filter for (e.g. "
                   "'std_msgs/msg/String')")
    p.add_argument("-c", "--count-topics", action="store_true",
                   help="Only display the number of topics discovered")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Consider hidden topics as well")
    common(p)
    p = topics.add_parser("pub")
    p.set_defaults(main=topic.pub)
    target(p, ("topic_name", "Name of the ROS topic to publish to (e.g. '/chatter')"),
            ("message_type", "Type of the ROS message (e.g. 'std_msgs/String')"),
            ("values", "Values to fill the message with in YAML format (e.g. 'data: Hello "
             "World')"), "Read values from standard input")
    p.add_argument("-n", "--node-name", dest="cli_node_name",
                   help="Name of the created publishing node")
    p.add_argument("-r", "--rate", metavar="N", type=positive, default=1.0,
                   help="Publishing rate in Hz (default: 1)")
    p.add_argument("-p", "--print", metavar="N", type=int, default=1,
                   help="Only print every N-th published message (default: 1)")
    times = p.add_mutually_exclusive_group()
    times.add_argument("-1", "--once", action="store_true",
                       help="Publish one message and exit")
    times.add_argument("-t", "--times", type=unsigned, default=0,
                       help="Publish this number of times and then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=unsigned, default=None,
                   help="Wait until finding the specified number of matching subscriptions. "
                   "Defaults to 1 when using \"-1\"/\"--once\"/\"--times\", otherwise "
                   "defaults to 0.")
    p.add_argument("--max-wait-time-secs", type=positive, default=None,
                   help="Maximum time in seconds to wait for matching subscriptions")
    p.add_argument("--keep-alive", metavar="N", type=positive, default=0.1,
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
    common(p)


def list_verb(node, executor, args) -> int:
    pairs = graph.topics(node, args.include_hidden_topics)
    if args.verbose and not args.count_topics and pairs:
        print(graph.topic_endpoints(node, pairs, publishers=True))
        print(graph.topic_endpoints(node, pairs, publishers=False))
    else:
        graph.print_names(pairs, args.show_types, args.count_topics)
    return 0


def info_verb(node, executor, args) -> int:
    print(graph.topic_info(node, args.topic_name, args.verbose), end="")
    return 0


def type_verb(node, executor, args) -> int:
    types = dict(graph.topics(node, args.include_hidden_topics)).get(args.topic_name)
    print("\n".join(types or []))
    return 0 if types else 1


def find_verb(node, executor, args) -> int:
    graph.print_found(graph.names_of_type(graph.topics(node, args.include_hidden_topics),
                                          args.topic_type), args.count_topics)
    return 0
