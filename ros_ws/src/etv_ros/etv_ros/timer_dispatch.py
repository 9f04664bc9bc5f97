"""One realtime timer per process for the nodes on its :class:`etv_ros.local_bus.LocalBus`.

Four nodes on their own 1 kHz timers in one process are four timer events a millisecond,
each a hand-over from rclpy's timer thread to the executor and into Python. A
:class:`TimerDispatch` (one per context and period) runs one timer on the steady clock,
on the first node that joins, and calls every member's tick in the order they joined
(``etv-run`` builds the plant and the reference before the observer and the controller,
so each reads the others' outputs of the same period, delivered inline by the bus). Each
member times its own tick against the shared release (:class:`etv_ros.timing.TickTiming`):
a member's lateness includes the steps of the members before it.

Only for nodes on a bus (built, spun and destroyed together by ``etv-run`` or
:mod:`etv_bringup.group`); any other node keeps a timer of its own.
"""

from __future__ import annotations

from collections.abc import Callable

_ATTRIBUTE = "_etv_timer_dispatch"


class TimerDispatch:
    """The shared realtime timer of one context and period."""

    @classmethod
    def join(cls, node, period: float, on_tick: Callable[[], None]):
        """Call ``on_tick()`` every ``period`` from the context's shared timer; returns the
        timer (for its next release)."""
        dispatches = getattr(node.context, _ATTRIBUTE, None)
        if dispatches is None:
            dispatches = {}
            setattr(node.context, _ATTRIBUTE, dispatches)
        key = round(period * 1e9)
        dispatch = dispatches.get(key)
        if dispatch is None:
            dispatch = dispatches[key] = cls(node, period)
        dispatch.members.append(on_tick)
        return dispatch.timer

    def __init__(self, node, period: float):
        from rclpy.clock import Clock, ClockType

        self.members: list[Callable[[], None]] = []
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # no jumps of the system clock
        self.timer = node.create_timer(period, self._on_timer, clock=steady)

    def _on_timer(self) -> None:
        for on_tick in self.members:
            on_tick()
