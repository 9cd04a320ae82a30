"""The running graph as ros2cli shows it: nodes, topics, services, actions, with their
types and endpoints. A short-lived node of its own discovers the graph (ros2cli's
``--no-daemon`` mode: there is no daemon here) for ``spin_time`` seconds."""
from __future__ import annotations

import os
import time
from contextlib import contextmanager

import rclpy
from rclpy.executors import SingleThreadedExecutor

from tail_ilc_common.graph_names import node_names, split_node_name


def settle(node, executor, spin_time: float, quiet: float = 0.8) -> None:
    """Spin ``spin_time`` s, then on until the graph (nodes, topics, services) has not
    changed for ``quiet`` s, at most 3 x ``spin_time`` in all: discovery of a graph of
    many nodes can take longer than a fixed wait."""
    def snapshot():
        return (tuple(sorted(node.get_node_names_and_namespaces())),
                tuple(sorted(n for n, _ in node.get_topic_names_and_types())),
                tuple(sorted(n for n, _ in node.get_service_names_and_types())))

    start = time.monotonic()
    spin(executor, spin_time)
    last, since = snapshot(), time.monotonic()
    while time.monotonic() - since < quiet and time.monotonic() - start < 3 * spin_time:
        spin(executor, 0.1)
        now = snapshot()
        if now != last:
            last, since = now, time.monotonic()


@contextmanager
def cli_node(spin_time: float = 1.0, name: str | None = None):
    """(node, executor): an rclpy node ``name`` (default ``_ros2cli_<pid>``, as
    ros2cli's DirectNode) whose view of the graph has settled (``settle``), and its
    executor."""
    context = rclpy.context.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(name or f"_ros2cli_{os.getpid()}", context=context,
                             start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        settle(node, executor, spin_time)
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def spin(executor, seconds: float, until=None) -> bool:
    """Spin for ``seconds`` or until ``until()`` is true (then True)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if until is not None and until():
            return True
        executor.spin_once(timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))
    return bool(until and until())


def hidden(name: str) -> bool:
    """A name with a part that starts with '_' (ros2cli hides those by default)."""
    return any(part.startswith("_") for part in name.split("/") if part)


def topics(node, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
    return sorted((n, t) for n, t in node.get_topic_names_and_types()
                  if include_hidden or not hidden(n))


def services(node, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
    return sorted((n, t) for n, t in node.get_service_names_and_types()
                  if include_hidden or not hidden(n))


def actions(node) -> list[tuple[str, list[str]]]:
    """rclpy's get_action_names_and_types."""
    from rclpy.action import get_action_names_and_types
    return sorted((n, list(t)) for n, t in get_action_names_and_types(node))


def node_info(node, full: str, include_hidden: bool = False) -> str:
    """ros2 node info: subscribers, publishers, service servers and clients, action
    servers and clients (rclpy's graph queries; hidden names with --include-hidden)."""
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )
    name, ns = split_node_name(full)
    if full not in node_names(node):
        raise LookupError(f"Unable to find node '{full}'")

    def block(title, pairs):
        lines = [f"  {title}:"]
        lines += [f"    {n}: {', '.join(t)}" for n, t in sorted(pairs)
                  if include_hidden or not hidden(n)]
        return lines

    lines = [full,
             *block("Subscribers", node.get_subscriber_names_and_types_by_node(name, ns)),
             *block("Publishers", node.get_publisher_names_and_types_by_node(name, ns)),
             *block("Service Servers", node.get_service_names_and_types_by_node(name, ns)),
             *block("Service Clients", node.get_client_names_and_types_by_node(name, ns)),
             *block("Action Servers", get_action_server_names_and_types_by_node(node, name,
                                                                                ns)),
             *block("Action Clients", get_action_client_names_and_types_by_node(node, name,
                                                                                ns))]
    return "\n".join(lines)


def topic_info(node, topic: str, verbose: bool = False) -> str:
    """ros2 topic info [-v]: type, publisher and subscription counts, and with -v each
    endpoint as rclpy's TopicEndpointInfo prints it (type hash, GID, QoS)."""
    types = dict(node.get_topic_names_and_types()).get(topic)
    if types is None:
        raise LookupError(f"Unknown topic '{topic}'")
    end = "\n\n" if verbose else "\n"
    text = f"Type: {types[0] if len(types) == 1 else types}{end}"
    text += f"Publisher count: {node.count_publishers(topic)}{end}"
    if verbose:
        text += "".join(f"{info}{end}" for info in node.get_publishers_info_by_topic(topic))
    text += f"Subscription count: {node.count_subscribers(topic)}{end}"
    if verbose:
        text += "".join(f"{info}{end}" for info in node.get_subscriptions_info_by_topic(topic))
    return text   # (as ros2topic prints it: with -v, a blank line after every entry)


def names_of_type(pairs, type_name: str) -> list[str]:
    """topic find / service find: the names one of whose types is ``type_name``."""
    return [n for n, types in pairs if type_name in types]


def action_info(node, action: str, show_types: bool, count_only: bool) -> str:
    """ros2 action info: the action's clients and servers."""
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )
    clients, servers = [], []
    for name, ns in node.get_node_names_and_namespaces():
        full = (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name
        for found, query in ((clients, get_action_client_names_and_types_by_node),
                             (servers, get_action_server_names_and_types_by_node)):
            for a, types in query(node, name, ns):
                if a == action:
                    found.append((full, types))
    lines = [f"Action: {action}"]
    for title, found in (("Action clients", clients), ("Action servers", servers)):
        lines.append(f"{title}: {len(found)}")
        if not count_only:
            lines += [f"    {n} [{', '.join(t)}]" if show_types else f"    {n}"
                      for n, t in sorted(found)]
    return "\n".join(lines)


def print_names(pairs, show_types: bool, count_only: bool = False) -> None:
    """``NAME`` or ``NAME [TYPE, ...]`` per line, as the list verbs print them, or only
    their count (-c)."""
    if count_only:
        print(len(pairs))
        return
    for name, types in pairs:
        print(f"{name} [{', '.join(types)}]" if show_types else name)


def topic_endpoints(node, pairs, publishers: bool) -> str:
    """``topic list -v``'s block: "Published topics:" (or "Subscribed topics:") and
    `` * NAME [TYPES] N publisher(s)`` per topic that has any, as ros2topic prints it
    (the block ends in a newline, and print adds the blank line after it)."""
    kind = "publisher" if publishers else "subscriber"
    out = ("Published" if publishers else "Subscribed") + " topics:\n"
    for name, types in pairs:
        count = node.count_publishers(name) if publishers else node.count_subscribers(name)
        if count:
            out += f" * {name} [{', '.join(types)}] {count} {kind}{'s' if count > 1 else ''}\n"
    return out


def print_found(names: list[str], count_only: bool) -> None:
    """What the find verbs print: the names, or their count (-c)."""
    if count_only:
        print(len(names))
    elif names:
        print("\n".join(names))
