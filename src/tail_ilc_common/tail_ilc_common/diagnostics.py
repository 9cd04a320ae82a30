"""Every node's health on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) at 1 Hz, the
standard topic rqt_robot_monitor, Foxglove and diagnostic_aggregator read.

A node hands ``NodeDiagnostics`` a function that reports its state as a ``Health``
(level, one-line message, key/value pairs); the helper stamps and publishes it.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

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
    ERROR instead (logged once) while another node answers under the same name."""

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

    def publish(self) -> None:
        try:
            health = self.report()
        except Exception as exc:  # noqa: BLE001 - a failing report is itself the news
            health = Health(ERROR, f"diagnostics report failed: {exc!r}")
        twins = self.namesakes()
        if twins > 1:
            name = self.node.get_fully_qualified_name()
            health = Health(ERROR, f"{twins} nodes answer as {name}: requests may reach "
                            "either (start one under another name, --ros-args -r "
                            "__node:=NAME)", health.values)
        if (twins > 1) != self.twin_logged:
            self.twin_logged = twins > 1
            if twins > 1:   # one call site per severity (rclpy refuses a change)
                self.node.get_logger().error(health.message)
            else:
                self.node.get_logger().info("the node's name is its own again")
        msg = DiagnosticArray(status=[status_message(self.node.get_fully_qualified_name(),
                                                     self.hardware_id, health)])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.publisher.publish(msg)
