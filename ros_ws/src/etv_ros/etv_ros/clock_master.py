"""The lockstep clock master: publishes ``/clock`` one tick at a time.

Tick ``k + 1`` is published only when the controller's command of tick ``k``
has arrived: the controller fires last in a tick (it needs the observer's
estimate, which needs the plant's angle, and the reference), so its command
means every node has answered tick ``k``. With ``ahead = n`` the master keeps ``n``
ticks published beyond the last answered: every node still fires a tick only once that
tick's inputs are in (:class:`etv_ros.loop.TickLoop`), so the signals are the same, and
the plant, in a process of its own, finds tick ``k + 1`` already there when the command
of tick ``k`` arrives (the master's hop off the cycle; ``etv-run --processes many``).
DESIGN.md advances time only once every node has answered the tick; ahead of that,
``/clock`` runs at most ``ahead - 1`` ticks before the answers, and what that rule is for
stays: every run is bit for bit the same, at any load (``tests/test_run.py``).

With every node in its process on a :class:`etv_ros.local_bus.LocalBus`, a tick's
messages and the next ``/clock`` run inline, one after the other: the master then
pauses every :data:`SLICE` of wall time (:attr:`ClockMaster.paused`,
:attr:`ClockMaster.yielded` done) so that its driver can check on the run, and goes on
with :meth:`ClockMaster.resume`.
"""

from __future__ import annotations

import struct
import time

from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from etv_core import contract
from etv_ros.qos import clock_qos, topic_qos

SLICE = 0.1  # [s] wall clock between the master's pauses
_CLOCK = struct.Struct("<4siI")  # CDR header (little endian), builtin_interfaces/Time


def clock_cdr(ns: int) -> bytes:
    """The serialised ``rosgraph_msgs/msg/Clock`` at ``ns`` nanoseconds (ns >= 0)."""
    return _CLOCK.pack(b"\x00\x01\x00\x00", *divmod(ns, 1_000_000_000))


def clock_ns(data: bytes) -> int:
    """The time [ns] a serialised ``rosgraph_msgs/msg/Clock`` carries (either endianness)."""
    sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class ClockMaster(Node):
    """Advances simulated time by one period each time the loop has answered."""

    def __init__(
        self,
        ticks: int,
        period: float,
        *,
        context=None,
        answer_topic: str = contract.VOLTAGE,
        name: str = "etv_clock",
        ahead: int = 1,
    ):
        super().__init__(name, context=context)
        if ahead < 1:
            raise ValueError(f"ahead must be >= 1, got {ahead!r}")
        self.ticks = int(ticks)
        self.ahead = int(ahead)
        self.period = float(period)
        self.published = 0  # ticks published so far
        self.answered = 0  # ticks answered so far
        self.started_wall: float | None = None
        self.finished = Future()
        """Done once every tick is answered (``executor.spin_until_future_complete`` on it)."""
        self.paused = False
        self.yielded = Future()
        """Done when the master pauses (or is finished): spin until it, then :meth:`resume`."""
        self._slice_end = 0.0
        from etv_ros.local_bus import LocalBus

        bus = LocalBus.of(self.context)
        self._pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
        name, on_answer = contract.relative(answer_topic), self._on_answer
        if bus is not None:  # another run's answers must not count
            on_answer = bus.screen(self.resolve_topic_name(name), on_answer)
        self._sub = self.create_subscription(Float64, name, on_answer, topic_qos(), raw=True)
        if bus is not None:
            bus.subscribe(self._sub.topic_name, lambda data, _info: self._on_answer(data))

    @property
    def done(self) -> bool:
        return self.answered >= self.ticks

    @property
    def sim_time(self) -> float:
        return self.answered * self.period

    def clock_subscribers(self) -> int:
        return self._pub.get_subscription_count()

    def start(self) -> None:
        """Publish tick 0."""
        self.started_wall = time.monotonic()
        self._slice_end = self.started_wall + SLICE
        self._fill()

    def resume(self) -> None:
        """Go on after a pause: publish the next tick."""
        if not self.paused:
            return
        self.paused, self.yielded = False, Future()
        self._slice_end = time.monotonic() + SLICE
        self._fill()

    def _fill(self) -> None:
        """Publish the next ticks while fewer than ``ahead`` are unanswered."""
        while self.published < self.ticks and self.published - self.answered < self.ahead:
            tick = self.published
            self.published += 1  # first: on a LocalBus the tick may be answered in publish()
            self._pub.publish(clock_cdr(round(tick * self.period * 1e9)))

    def _on_answer(self, _data: bytes) -> None:
        self.answered += 1
        if self.answered >= self.ticks:
            if not self.finished.done():
                self.finished.set_result(self.answered)
                self.yielded.set_result(True)
        elif not self.paused:
            if time.monotonic() < self._slice_end:
                self._fill()
            else:
                self.paused = True
                self.yielded.set_result(True)
