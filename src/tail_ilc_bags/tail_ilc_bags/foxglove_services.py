"""The Foxglove bridge's services capability: every ROS service of the graph (hidden ones
with --include-hidden-topics) advertised to Foxglove clients with its ``ros2msg``
request and response schemas, as ROS's foxglove_bridge does; a client's call (CDR
bytes) is sent to the ROS service and the CDR bytes of its response returned. The
handler runs on the SDK's threads while the bridge's node spins on its own; an answer
not there within ``timeout`` is an error to the client, never a hung call."""
from __future__ import annotations

import threading
import time

import foxglove
import foxglove.websocket as fw
from rclpy.serialization import deserialize_message, serialize_message

from tail_ilc_bags.recorder import message_class
from tail_ilc_bags.ros2msg import UnknownType, service_definitions
from tail_ilc_bags.topic_selection import is_hidden


def foxglove_schema(type_name: str) -> fw.ServiceSchema:
    """The request and response schemas of a ROS service type, CDR-encoded ros2msg."""
    request, response = service_definitions(type_name)
    return fw.ServiceSchema(name=type_name, request=fw.MessageSchema(
        encoding="cdr", schema=foxglove.Schema(name=f"{type_name}_Request",
                                               encoding="ros2msg", data=request.encode())),
        response=fw.MessageSchema(encoding="cdr", schema=foxglove.Schema(
            name=f"{type_name}_Response", encoding="ros2msg", data=response.encode())))


class RosServices:
    """Keeps the server's services equal to the graph's (``refresh``, on the node's
    executor) and answers the clients' calls."""

    def __init__(self, node, server, include_hidden: bool = False, timeout: float = 10.0):
        self.node, self.server = node, server
        self.include_hidden, self.timeout = include_hidden, timeout
        self._clients: dict[str, object] = {}  # name -> rclpy Client
        self._lock = threading.Lock()

    def refresh(self) -> None:
        """Advertise the graph's new services, withdraw those gone."""
        own = self.node.get_fully_qualified_name() + "/"
        found = {name: types[0] for name, types in self.node.get_service_names_and_types()
                 if len(types) == 1 and not name.startswith(own)
                 and (self.include_hidden or not is_hidden(name))}
        with self._lock:
            gone = [n for n in self._clients if n not in found]
            new = [(n, t) for n, t in found.items() if n not in self._clients]
        if gone:
            with self._lock:
                clients = [self._clients.pop(name) for name in gone]
            self.server.remove_services([n for n, c in zip(gone, clients, strict=True) if c])
            for client in filter(None, clients):  # None: a service that was never served
                self.node.destroy_client(client)
        added = []
        for name, type_name in new:
            try:
                cls, schema = message_class(type_name), foxglove_schema(type_name)
            except (UnknownType, ImportError, AttributeError, ValueError) as exc:
                self.node.get_logger().warning(f"services: {name} not served: {exc}")
                with self._lock:
                    self._clients[name] = None  # not retried while it stays in the graph
                continue
            with self._lock:
                self._clients[name] = self.node.create_client(cls, name)
            added.append(fw.Service(name=name, schema=schema,
                                    handler=self._handler(name, cls)))
        if added:
            self.server.add_services(added)

    def _handler(self, name: str, cls):
        def call(request: fw.ServiceRequest) -> bytes:
            if request.encoding != "cdr":
                raise ValueError(f"{name}: encoding {request.encoding!r}, this bridge takes "
                                 "cdr")
            with self._lock:
                client = self._clients.get(name)
            if client is None:
                raise RuntimeError(f"{name}: the service is gone")
            try:
                ros_request = deserialize_message(bytes(request.payload), cls.Request)
            except Exception as exc:  # noqa: BLE001 - the C layer's errors vary
                raise ValueError(f"{name}: the request is not a CDR {cls.__name__} "
                                 f"request ({exc})") from None
            future = client.call_async(ros_request)
            deadline = time.monotonic() + self.timeout
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.002)
            if not future.done():
                client.remove_pending_request(future)
                raise TimeoutError(f"{name}: no answer within {self.timeout:g} s")
            return serialize_message(future.result())
        return call
