"""Every node's health on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) at 1 Hz, the
standard topic rqt_robot_monitor, Foxglove and diagnostic_aggregator read.

A node hands ``NodeDiagnostics`` a function that reports its state as a ``Health``
(level, one-line message, key/value pairs); the helper stamps and publishes it.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from tail_ilc_common.graph_names import service_servers

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


@dataclass
class Health:
    level: bytes = OK
    message: str = "ok"
    values: dict = field(default_factory=dict)


def status_message(name: str, hardware_id: str, health: Health) -> DiagnosticStatus:
    return DiagnosticStatus(level=health.level, name=name, message=health.message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=_text(v))
                                    for k, v in health.values.items()])


def _text(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


class NodeDiagnostics:
    """Publishes ``report()`` of a node on /diagnostics every ``period`` seconds, an
    ERROR instead (logged once) while another node answers under the same name or
    serves one of this node's services (a request may reach either)."""

    def __init__(self, node, report: Callable[[], Health], hardware_id: str = "mmpa",
                 period: float = 1.0):
        self.node, self.report, self.hardware_id = node, report, hardware_id
        self.publisher = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.timer = node.create_timer(period, self.publish)
        self.twin_logged = False

    def namesakes(self) -> int:
        """How many nodes of the graph have this node's name and namespace (1: itself)."""
        me = (self.node.get_name(), self.node.get_namespace())
        return sum((n, ns) == me for n, ns in self.node.get_node_names_and_namespaces())

    def shared_services(self) -> dict[str, list[str]]:
        """This node's services that other nodes serve too: service -> those nodes."""
        me = self.node.get_fully_qualified_name()
        own = [s for s, _ in self.node.get_service_names_and_types_by_node(
            self.node.get_name(), self.node.get_namespace())]
        return {s: [n for n in nodes if n != me]
                for s, nodes in service_servers(self.node, own).items()
                if any(n != me for n in nodes)}

    def publish(self) -> None:
        try:
            health = self.report()
        except Exception as exc:  # noqa: BLE001 - a failing report is itself the news
            health = Health(ERROR, f"diagnostics report failed: {exc!r}")
        twins = self.namesakes()
        name = self.node.get_fully_qualified_name()
        shared = self.shared_services() if twins <= 1 else {}
        if twins > 1:
            health = Health(ERROR, f"{twins} nodes answer as {name}: requests may reach "
                            "either (start one under another name, --ros-args -r "
                            "__node:=NAME)", health.values)
        elif shared:
            service, others = next(iter(shared.items()))
            health = Health(ERROR, f"{service} is served by {', '.join(others)} too: "
                            "requests may reach either", health.values)
        clash = twins > 1 or bool(shared)
        if clash != self.twin_logged:
            self.twin_logged = clash
            if clash:   # one call site per severity (rclpy refuses a change)
                self.node.get_logger().error(health.message)
            else:
                self.node.get_logger().info("the node's name is its own again, and its "
                                            "services")
        msg = DiagnosticArray(status=[status_message(self.node.get_fully_qualified_name(),
                                                     self.hardware_id, health)])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.publisher.publish(msg)
