"""One ``/clock`` subscription per process for every lockstep node in it.

rclpy gives every node with ``use_sim_time`` its own TimeSource subscription to
``/clock``, and each lockstep :class:`etv_ros.loop.TickLoop` needs the tick too: with
the suite in one process that was 9 deliveries (and Python callbacks) of one tick.
A :class:`ClockDispatch` (one per rclpy context) subscribes once, on the first node
that joins; each ``/clock`` message sets the ROS time of every member's clock, then
calls every member's ``on_tick(ns)``. A member's own TimeSource stops listening
(``use_sim_time`` stays true: its clock is still simulated time, fed from here).

Members are dropped when their node is destroyed (noticed when the next node joins,
or when a member's callback hits a destroyed handle); if the hosting node goes, the
subscription moves to another member.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from etv_core import contract
from etv_ros.clock_master import clock_ns
from etv_ros.qos import clock_qos

try:
    from rclpy._rclpy_pybind11 import InvalidHandle
except ImportError:  # another rclpy layout: nothing to catch but the generic error
    InvalidHandle = RuntimeError

OnTick = Callable[[int], None]
_ATTRIBUTE = "_etv_clock_dispatch"
"""The context holds its dispatch (which holds the members): a context and its nodes are
garbage together once nothing else holds them (a dictionary keyed weakly by context would
keep them alive through the value, and nodes a caller left undestroyed in the graph)."""


def detach_time_source(node) -> None:
    """Stop ``node``'s own TimeSource from subscribing ``/clock``; its clock keeps the
    ROS-time state it has (rclpy has no public call for this; without the private
    attribute the node just keeps its extra subscription)."""
    source = getattr(node, "_time_source", None)
    if source is not None:
        source.detach_node()


def _alive(node) -> bool:
    try:
        with node.handle:
            return True
    except InvalidHandle:
        return False


class ClockDispatch:
    """The ``/clock`` subscription of one context, shared by its lockstep nodes."""

    @classmethod
    def of(cls, context) -> ClockDispatch | None:
        """The dispatch of ``context``, if a node has joined one."""
        return getattr(context, _ATTRIBUTE, None)

    @classmethod
    def join(cls, node, on_tick: OnTick | None = None) -> ClockDispatch:
        """Feed ``node``'s clock (and ``on_tick``, if given) from its context's dispatch."""
        dispatch = cls.of(node.context)
        if dispatch is None:
            dispatch = cls()
            setattr(node.context, _ATTRIBUTE, dispatch)
        dispatch._add(node, on_tick)
        return dispatch

    def __init__(self):
        self._members: list[tuple] = []  # (node, clock, on_tick)
        self._host = None
        self._sub = None
        self.ns = None  # time of the latest /clock message [ns]
        self.messages = 0
        self._on_bus = False

    @property
    def members(self) -> int:
        return len(self._members)

    def _add(self, node, on_tick: OnTick | None) -> None:
        self._prune()
        detach_time_source(node)
        clock = node.get_clock()
        if self.ns is not None:
            clock.set_ros_time_override(Time(nanoseconds=self.ns))
        self._members.append((node, clock, on_tick))
        if self._host is None:
            self._subscribe(node)

    def _subscribe(self, node) -> None:
        from etv_ros.local_bus import LocalBus

        self._host = node
        bus = LocalBus.of(node.context)  # a clock master in this process: without DDS
        on_clock = self._on_clock
        if bus is not None:  # and another process's /clock is then another run's
            on_clock = bus.screen(node.resolve_topic_name(contract.CLOCK_TOPIC), on_clock)
        self._sub = node.create_subscription(
            Clock, contract.CLOCK_TOPIC, on_clock, clock_qos(), raw=True
        )
        if bus is not None and not self._on_bus:
            self._on_bus = True
            bus.subscribe(self._sub.topic_name, lambda data, _info: self._on_clock(data))

    def _prune(self) -> None:
        self._members = [m for m in self._members if _alive(m[0])]
        if self._host is not None and not _alive(self._host):
            self._host = self._sub = None
            if self._members:
                self._subscribe(self._members[0][0])

    def _on_clock(self, data: bytes) -> None:
        self.ns = clock_ns(data)
        self.messages += 1
        now = Time(nanoseconds=self.ns)
        try:
            for _, clock, _ in self._members:
                clock.set_ros_time_override(now)
            for _, _, on_tick in self._members:
                if on_tick is not None:
                    on_tick(self.ns)
        except InvalidHandle:  # a member was destroyed: drop it, deliver again
            self._prune()
            for _, _, on_tick in self._members:
                if on_tick is not None:
                    on_tick(self.ns)
