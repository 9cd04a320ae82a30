"""The Foxglove bridge's capabilities beside topics, parameters and services, as ROS's
foxglove_bridge gives them:

* ``clientPublish``: a client advertises a channel (a ROS topic, its type as the schema
  name, CDR encoding: Foxglove's Publish and Teleop panels) and the bridge publishes
  what it sends, the CDR bytes as they come, on that topic; the publisher is removed
  when the client unadvertises or leaves. Another encoding, or a type not installed,
  is refused with a status message to the client.
* ``connectionGraph``: while a client subscribes to it, the graph's topics with their
  publishing and subscribing nodes, and its services with their servers, every
  discovery period (Foxglove's Topic Graph panel).
* ``time``: the server's time for Foxglove's clock: the ROS /clock when one is published
  (``ros2 bag play --clock``), the wall clock otherwise.

What the SDK calls on its threads only records; publishing to ROS happens there (rclpy's
publish is thread-safe), the graph and the time are sent from the node's timer.
"""
from __future__ import annotations

import threading
import time

import foxglove.websocket as fw
from rclpy.qos import QoSProfile

from tail_ilc_bags.recorder import message_class
from tail_ilc_bags.topic_selection import is_hidden

CLOCK_TOPIC = "/clock"


class ClientPublishing:
    """Client channels -> rclpy publishers of raw CDR."""

    def __init__(self, node, server_ref):
        self.node, self._server = node, server_ref      # server_ref(): the WebSocketServer
        self._lock = threading.Lock()
        self._publishers: dict[tuple[int, int], object] = {}   # (client, channel) -> pub

    def _status(self, client, text: str) -> None:
        server = self._server()
        if server is not None:
            server.publish_status(text, fw.StatusLevel.Warning, id=None)
        self.node.get_logger().warning(f"client {client.id}: {text}")

    def advertise(self, client, channel) -> None:
        if channel.encoding != "cdr":
            self._status(client, f"{channel.topic}: encoding {channel.encoding!r} refused "
                         "(this bridge publishes cdr)")
            return
        parts = channel.schema_name.split("/")
        type_name = "/".join([parts[0], "msg", parts[1]] if len(parts) == 2 else parts)
        try:
            cls = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self._status(client, f"{channel.topic}: type {channel.schema_name!r} is not "
                         "installed here")
            return
        publisher = self.node.create_publisher(cls, channel.topic, QoSProfile(depth=10))
        with self._lock:
            old = self._publishers.pop((client.id, channel.id), None)
            self._publishers[(client.id, channel.id)] = publisher
        if old is not None:
            self.node.destroy_publisher(old)

    def unadvertise(self, client, channel_id: int) -> None:
        with self._lock:
            publisher = self._publishers.pop((client.id, channel_id), None)
        if publisher is not None:
            self.node.destroy_publisher(publisher)

    def message(self, client, channel_id: int, data: bytes) -> None:
        with self._lock:
            publisher = self._publishers.get((client.id, channel_id))
        if publisher is not None:
            publisher.publish(bytes(data))      # serialized: published as it is

    def close(self) -> None:
        with self._lock:
            publishers, self._publishers = list(self._publishers.values()), {}
        for publisher in publishers:
            self.node.destroy_publisher(publisher)


class GraphAndTime:
    """The connection graph while subscribed, and the time, on the node's timer."""

    def __init__(self, node, server, include_hidden: bool = False):
        self.node, self.server, self.include_hidden = node, server, include_hidden
        self.graph_wanted = False          # set on the SDK's threads
        self._clock_ns: int | None = None
        self._clock_sub = None

    def tick_graph(self) -> None:
        """Send the graph when a client wants it; follow /clock once it is published."""
        if self._clock_sub is None and self.node.count_publishers(CLOCK_TOPIC):
            from rosgraph_msgs.msg import Clock
            self._clock_sub = self.node.create_subscription(
                Clock, CLOCK_TOPIC, self._on_clock, QoSProfile(depth=10))
        if self.graph_wanted:
            self.server.publish_connection_graph(self.graph())

    def tick_time(self) -> None:
        """The wall clock's time, while there is no /clock."""
        if self._clock_ns is None:
            self.server.broadcast_time(time.time_ns())

    def _on_clock(self, msg) -> None:
        self._clock_ns = msg.clock.sec * 10**9 + msg.clock.nanosec
        self.server.broadcast_time(self._clock_ns)

    def graph(self) -> fw.ConnectionGraph:
        """The graph's topics and services, named by their nodes' full names."""
        graph = fw.ConnectionGraph()
        node = self.node
        for name, _types in node.get_topic_names_and_types():
            if is_hidden(name) and not self.include_hidden:
                continue
            graph.set_published_topic(name, sorted(
                _full(i.node_namespace, i.node_name) for i in
                node.get_publishers_info_by_topic(name)))
            graph.set_subscribed_topic(name, sorted(
                _full(i.node_namespace, i.node_name) for i in
                node.get_subscriptions_info_by_topic(name)))
        servers: dict[str, set[str]] = {}
        for node_name, namespace in node.get_node_names_and_namespaces():
            try:
                services = node.get_service_names_and_types_by_node(node_name, namespace)
            except Exception:  # noqa: BLE001 - a node that left between the two calls
                continue
            for service, _types in services:
                if not is_hidden(service) or self.include_hidden:
                    servers.setdefault(service, set()).add(_full(namespace, node_name))
        for service, providers in servers.items():
            graph.set_advertised_service(service, sorted(providers))
        return graph


def _full(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"
