"""``ros2 run tail_ilc_bags foxglove [--port 8765] [TOPIC ... | --all]``: the graph's
topics, live, to Foxglove (or Lichtblick) over the Foxglove WebSocket protocol, with the
``foxglove-sdk`` package: each topic a channel with its ``ros2msg`` schema (the full
definition, nested types appended, as in the project's bags), each message the CDR
bytes as they come off DDS (no deserialization). In Foxglove: Open connection ->
Foxglove WebSocket -> ws://localhost:8765. Topics that appear later are discovered (the
recorder's discovery, with this sink instead of a bag). A topic is subscribed to only
while a client subscribes to its channel; hidden topics only with
--include-hidden-topics. Clients may speak ``foxglove.sdk.v1`` or the ws-protocol
spec's ``foxglove.websocket.v1`` (foxglove_relay.py). The parameters capability shows
and sets the graph's ROS parameters as ``<node>.<name>`` (foxglove_parameters.py); the
services capability calls the graph's ROS services (foxglove_services.py); clients
publish to ROS topics, see the connection graph and get the time (the ROS /clock when
there is one) (foxglove_graph.py)."""
from __future__ import annotations

import argparse
import collections
import sys
import threading

import foxglove
import foxglove.websocket
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.utilities import remove_ros_args

from tail_ilc_bags.foxglove_graph import ClientPublishing, GraphAndTime
from tail_ilc_bags.foxglove_parameters import RosParameters
from tail_ilc_bags.foxglove_relay import ProtocolRelay
from tail_ilc_bags.foxglove_services import RosServices
from tail_ilc_bags.recorder import Recorder
from tail_ilc_bags.ros2msg import message_definition
from tail_ilc_bags.topic_selection import TopicSelection
from tail_ilc_common.node_main import init_without_signal_handlers, spin_until_signal


class FoxgloveSink:
    """What the recorder writes to: a foxglove channel per topic, on the SDK's WebSocket
    server (loopback, a port of its own) behind the relay that speaks both protocol
    names on the user's port; which topics clients subscribe to (``wanted``)."""

    flush_period = 1.0

    def __init__(self, host: str, port: int):
        self.context = foxglove.Context()
        self._lock = threading.Lock()
        self._subscribers: collections.Counter[str] = collections.Counter()
        self.parameters = None  # RosParameters, once the bridge's node exists
        self.publishing = None  # ClientPublishing, likewise
        self.graph_time = None  # GraphAndTime, likewise
        self.server = foxglove.start_server(
            name="tail_ilc_testbed", host="127.0.0.1", port=0, context=self.context,
            server_listener=self, supported_encodings=["cdr"],
            capabilities=[foxglove.websocket.Capability.Parameters,
                          foxglove.websocket.Capability.Services,
                          foxglove.websocket.Capability.ClientPublish,
                          foxglove.websocket.Capability.ConnectionGraph,
                          foxglove.websocket.Capability.Time])
        try:
            self.relay = ProtocolRelay(host, port, self.server.port)
        except OSError:
            self.server.stop()
            raise
        self.channels: dict[str, foxglove.Channel] = {}

    @property
    def port(self) -> int:
        return self.relay.port

    # foxglove.websocket.ServerListener (called on the SDK's threads)
    def on_subscribe(self, client, channel) -> None:
        with self._lock:
            self._subscribers[channel.topic] += 1

    def on_unsubscribe(self, client, channel) -> None:
        with self._lock:
            self._subscribers[channel.topic] -= 1
            if self._subscribers[channel.topic] <= 0:
                del self._subscribers[channel.topic]

    def on_get_parameters(self, client, param_names, request_id=None):
        return self.parameters.get(list(param_names)) if self.parameters else []

    def on_set_parameters(self, client, parameters, request_id=None):
        return self.parameters.set(list(parameters)) if self.parameters else []

    def on_client_advertise(self, client, channel) -> None:
        if self.publishing is not None:
            self.publishing.advertise(client, channel)

    def on_client_unadvertise(self, client, client_channel_id) -> None:
        if self.publishing is not None:
            self.publishing.unadvertise(client, client_channel_id)

    def on_message_data(self, client, client_channel_id, data) -> None:
        if self.publishing is not None:
            self.publishing.message(client, client_channel_id, data)

    def on_connection_graph_subscribe(self) -> None:
        if self.graph_time is not None:
            self.graph_time.graph_wanted = True

    def on_connection_graph_unsubscribe(self) -> None:
        if self.graph_time is not None:
            self.graph_time.graph_wanted = False

    def wanted(self) -> set[str]:
        """Topics at least one client subscribes to now."""
        with self._lock:
            return set(self._subscribers)

    def add_topic(self, name: str, type_name: str, qos=None) -> None:
        if name not in self.channels:
            schema = foxglove.Schema(name=type_name, encoding="ros2msg",
                                     data=message_definition(type_name).encode())
            self.channels[name] = foxglove.Channel(name, schema=schema,
                                                   message_encoding="cdr",
                                                   context=self.context)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        self.channels[topic].log(bytes(data), log_time=log_time_ns)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.relay.stop()
        self.server.stop()


def parse_args(argv):
    p = argparse.ArgumentParser(prog="ros2 run tail_ilc_bags foxglove", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("topics", nargs="*", help="topics to serve (or --all)")
    p.add_argument("-a", "--all", action="store_true", help="every topic, also later ones")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1: "
                   "this machine only; 0.0.0.0: every interface)")
    p.add_argument("--port", type=int, default=8765, help="WebSocket port (0 = any free)")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="serve hidden topics (a name token starting with '_') too")
    p.add_argument("--discovery-period", type=float, default=0.5, help="[s]")
    args = p.parse_args(argv)
    if not args.topics and not args.all:
        p.error("name topics to serve, or --all")
    return args


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_args(remove_ros_args(argv)[1:])
    try:
        sink = FoxgloveSink(args.host, args.port)
    except (RuntimeError, OSError) as exc:
        print(f"foxglove: cannot serve on {args.host}:{args.port}: {exc}", file=sys.stderr)
        return 2
    init_without_signal_handlers(argv)
    node = None
    try:
        selection = TopicSelection(frozenset(args.topics), args.all,
                                   include_hidden=args.include_hidden_topics)
        node = Recorder(sink, selection, args.discovery_period, name="tail_ilc_foxglove",
                        on_demand=True)
        sink.parameters = RosParameters(node)
        sink.publishing = ClientPublishing(node, lambda: sink.server)
        sink.graph_time = GraphAndTime(node, sink.server, args.include_hidden_topics)
        services = RosServices(node, sink.server, args.include_hidden_topics)
        node.create_timer(args.discovery_period, services.refresh)
        node.create_timer(args.discovery_period, sink.graph_time.tick_graph)
        node.create_timer(0.1, sink.graph_time.tick_time)
        print(f"serving on ws://{args.host}:{sink.port}", flush=True)
        spinner = SingleThreadedExecutor()
        spinner.add_node(node)
        spin_until_signal(spinner)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.queue.close()
        if sink.publishing is not None:
            sink.publishing.close()
        sink.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
