"""The Foxglove bridge's parameters capability: the graph's ROS parameters as Foxglove
parameters named ``<node>.<parameter>`` (``/mmpa_sim.mass``), as ROS's foxglove_bridge
names them; get and set go to each node's parameter services (rclpy's
AsyncParameterClient). Called on the SDK's threads while the bridge's node spins on its
own; every wait is bounded by ``timeout``, and a node that does not answer in it is
logged."""
from __future__ import annotations

import threading
import time

import foxglove.websocket as fw
from rclpy.parameter import Parameter as RosParameter
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from tail_ilc_common.graph_names import node_names


class RosParameters:
    def __init__(self, node, timeout: float = 5.0):
        self.node, self.timeout = node, timeout
        self._by_node: dict[str, AsyncParameterClient] = {}
        self._lock = threading.Lock()

    def _clients(self, targets, deadline: float) -> dict[str, AsyncParameterClient]:
        """The parameter clients of the nodes whose services are matched by ``deadline``
        (a request sent before would be lost), all waited for at once: a node that is
        gone but still in the graph costs the others nothing."""
        with self._lock:
            for target in targets:
                if target not in self._by_node:
                    self._by_node[target] = AsyncParameterClient(self.node, target)
            clients = {t: self._by_node[t] for t in targets}
        pending = dict(clients)
        while pending and time.monotonic() < deadline:
            pending = {t: c for t, c in pending.items() if not c.services_are_ready()}
            time.sleep(0.01)
        if pending:
            self.node.get_logger().warning(
                f"parameters: no parameter services of {', '.join(sorted(pending))} "
                f"within {self.timeout:g} s")
        return {t: c for t, c in clients.items() if t not in pending}

    def _results(self, futures: dict, deadline: float) -> dict:
        """target -> the answer of its future by ``deadline`` (None: no answer, logged)."""
        while time.monotonic() < deadline and not all(f.done() for f in futures.values()):
            time.sleep(0.005)
        silent = sorted(t for t, f in futures.items() if not f.done())
        if silent:
            self.node.get_logger().warning(
                f"parameters: no answer within {self.timeout:g} s from {', '.join(silent)}")
        return {t: f.result() if f.done() else None for t, f in futures.items()}

    def _nodes(self) -> list[str]:
        """The graph's nodes with parameter services (this one and hidden ones left out):
        by their nodes' names, and by the ``<node>/list_parameters`` services seen, which
        discovery can deliver before the node's name."""
        own = self.node.get_fully_qualified_name()
        by_service = {name.removesuffix("/list_parameters")
                      for name, types in self.node.get_service_names_and_types()
                      if name.endswith("/list_parameters")
                      and "rcl_interfaces/srv/ListParameters" in types}
        names = set(node_names(self.node, include_hidden=False)) | {
            n for n in by_service if not n.rsplit("/", 1)[-1].startswith("_")}
        return sorted(names - {own})

    def get(self, names: list[str]) -> list[fw.Parameter]:
        """The named parameters (``[]``: every parameter of every node). Every node is
        asked at once, all within one ``timeout``."""
        deadline = time.monotonic() + self.timeout
        wanted: dict[str, list[str]] = {}
        for full in names:
            target, _, name = full.rpartition(".")
            wanted.setdefault(target, []).append(name)
        clients = self._clients(list(wanted) or self._nodes(), deadline)
        # the answers' own timeout: a node gone but still listed may have used the first
        deadline = time.monotonic() + self.timeout
        if not names:
            listed = self._results({t: c.list_parameters() for t, c in clients.items()},
                                   deadline)
            wanted = {t: sorted(r.result.names) for t, r in listed.items() if r is not None}
        got = self._results({t: clients[t].get_parameters(ps) for t, ps in wanted.items()
                             if ps and t in clients}, deadline)
        out = []
        for target, answer in got.items():
            for name, value in zip(wanted[target], answer.values if answer else [],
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
        deadline = time.monotonic() + self.timeout
        clients = self._clients(list(by_node), deadline)
        deadline = time.monotonic() + self.timeout
        self._results({t: c.set_parameters(by_node[t]) for t, c in clients.items()}, deadline)
        return self.get([p.name for p in parameters])


def _native(value):
    """A ROS parameter value Foxglove can carry (arrays as lists)."""
    return list(value) if isinstance(value, (tuple, list)) or hasattr(value, "tolist") \
        else value
