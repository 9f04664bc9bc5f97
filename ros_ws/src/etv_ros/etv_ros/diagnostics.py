"""Health reporting on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from etv_core import contract
from etv_ros.qos import topic_qos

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
        self._loop = None
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, topic_qos())

    def watch(self, loop) -> None:
        """Also report ``loop``'s figures (``loop.*``: ticks, burst messages, clock jumps and,
        in realtime, deadline misses, jitter and step cost in microseconds)."""
        self._loop = loop

    def loop_values(self) -> dict:
        loop = self._loop
        if loop is None:
            return {}
        out = {"loop.ticks": loop.tick, "loop.burst_messages": loop.bursts}
        if loop.lockstep:
            out["loop.clock_jumps"] = loop.clock_jumps
        elif loop.timing is not None:
            out.update({"loop." + k: v for k, v in loop.timing.summary().items() if k != "ticks"})
        return out

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + n

    def set(self, level, message: str) -> None:
        self.level, self.message = level, message

    def status(self) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=self.level,
            name=self._node.get_fully_qualified_name(),
            message=self.message,
            hardware_id=self._hw,
            values=[
                KeyValue(key=k, value=str(v))
                for k, v in sorted({**self.counters, **self.loop_values()}.items())
            ],
        )

    def maybe_publish(self, tick: int) -> None:
        """Publish every ``rate_ticks`` ticks (and on tick 0): no tick waits for it, so in
        realtime on a shared timer after the period's ticks
        (:meth:`etv_ros.timer_dispatch.TimerDispatch.defer`), else after the watched loop's
        tick (:meth:`etv_ros.loop.TickLoop.after_tick`)."""
        if tick % self._every == 0:
            from etv_ros.timer_dispatch import TimerDispatch

            dispatch = TimerDispatch.running(self._node.context)
            if dispatch is not None:
                dispatch.defer(self.publish)
            elif self._loop is not None:
                self._loop.after_tick(self.publish)
            else:
                self.publish()

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._pub.publish(msg)
