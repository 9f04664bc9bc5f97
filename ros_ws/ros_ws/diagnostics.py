"""Health reporting on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray)."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from . import contract

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class Health:
    """Named counters and a level, published as one DiagnosticStatus per node."""

    def __init__(self, node, hardware_id: str = "etv", rate_ticks: int = 100):
        self._node = node
        self._hw = hardware_id
        self._every = max(1, int(rate_ticks))
        self.counters: dict[str, int] = {}
        self.level = OK
        self.message = "ok"
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS,
                                          contract.topic_qos())

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + n

    def set(self, level, message: str) -> None:
        self.level, self.message = level, message

    def status(self) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=self.level, name=self._node.get_fully_qualified_name(),
            message=self.message, hardware_id=self._hw,
            values=[KeyValue(key=k, value=str(v)) for k, v in sorted(self.counters.items())])

    def maybe_publish(self, tick: int) -> None:
        """Publish every ``rate_ticks`` ticks (and on tick 0)."""
        if tick % self._every == 0:
            self.publish()

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._pub.publish(msg)
