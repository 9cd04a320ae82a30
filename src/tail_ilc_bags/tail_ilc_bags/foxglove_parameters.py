"""The Foxglove bridge's parameters capability: the graph's ROS parameters as Foxglove
parameters named ``<node>.<parameter>`` (``/mmpa_sim.mass``), as ROS's foxglove_bridge
names them; get and set go to each node's parameter services (rclpy's
AsyncParameterClient). Called on the SDK's threads while the bridge's node spins on its
own; every wait is bounded by ``timeout``."""
from __future__ import annotations

import threading
import time

import foxglove.websocket as fw
from rclpy.parameter import Parameter as RosParameter
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from tail_ilc_common.graph_names import node_names


class RosParameters:
    def __init__(self, node, timeout: float = 2.0):
        self.node, self.timeout = node, timeout
        self._clients: dict[str, AsyncParameterClient] = {}
        self._lock = threading.Lock()

    def _client(self, target: str) -> AsyncParameterClient:
        """The node's parameter client, its services matched (a request sent before
        would be lost)."""
        with self._lock:
            if target not in self._clients:
                self._clients[target] = AsyncParameterClient(self.node, target)
        client = self._clients[target]
        client.wait_for_services(timeout_sec=self.timeout)
        return client

    def _result(self, future):
        deadline = time.monotonic() + self.timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        return future.result() if future.done() else None

    def _nodes(self) -> list[str]:
        own = self.node.get_fully_qualified_name()
        return [n for n in node_names(self.node, include_hidden=False) if n != own]

    def get(self, names: list[str]) -> list[fw.Parameter]:
        """The named parameters (``[]``: every parameter of every node)."""
        wanted: dict[str, list[str] | None] = {}
        for full in names:
            target, _, name = full.rpartition(".")
            wanted.setdefault(target, []).append(name)
        if not names:
            wanted = dict.fromkeys(self._nodes())
        out = []
        for target, params in wanted.items():
            client = self._client(target)
            if params is None:
                listed = self._result(client.list_parameters())
                params = sorted(listed.result.names) if listed is not None else []
            got = self._result(client.get_parameters(params)) if params else None
            for name, value in zip(params, got.values if got is not None else [],
                                   strict=False):
                python = parameter_value_to_python(value)
                if python is not None:
                    out.append(fw.Parameter(f"{target}.{name}", value=_native(python)))
        return out

    def set(self, parameters: list[fw.Parameter]) -> list[fw.Parameter]:
        """Set each on its node; the values the nodes hold afterwards."""
        by_node: dict[str, list[RosParameter]] = {}
        for p in parameters:
            target, _, name = p.name.rpartition(".")
            value = p.get_value()
            if p.type == fw.ParameterType.Float64:
                value = float(value)
            elif p.type == fw.ParameterType.Float64Array:
                value = [float(v) for v in value]
            by_node.setdefault(target, []).append(RosParameter(name, value=value))
        for target, params in by_node.items():
            self._result(self._client(target).set_parameters(params))
        return self.get([p.name for p in parameters])


def _native(value):
    """A ROS parameter value Foxglove can carry (arrays as lists)."""
    return list(value) if isinstance(value, (tuple, list)) or hasattr(value, "tolist") \
        else value
