"""One realtime timer per process for the nodes on its :class:`etv_ros.local_bus.LocalBus`.

Four nodes on their own 1 kHz timers in one process are four timer events a millisecond,
each a hand-over from rclpy's timer thread to the executor and into Python. A
:class:`TimerDispatch` (one per context and period) runs one timer on the steady clock,
created when the first member starts, and calls every member's tick in the order the
members were built (:meth:`TimerDispatch.reserve`, from the node's constructor: ``etv-run``
builds the plant and the reference before the observer and the controller, so each reads
the others' outputs of the same period, delivered inline by the bus), whatever the order
they start in (with :mod:`etv_ros.start_gate` each starts from a one-shot timer of its
own). Each member times its own tick against the shared release
(:class:`etv_ros.timing.TickTiming`): a member's lateness includes the steps of the members
before it.

The period's sends to other processes wait until its ticks ran
(:meth:`etv_ros.local_bus.LocalBus.hold`): a member's tick does not include the DDS sends
of the members before it, nor its own; if the sends overrun the period, the next period's
ticks start late and count it.

Work that no tick waits for (a node's ``/diagnostics`` report:
:meth:`etv_ros.diagnostics.Health.maybe_publish`) is handed to :meth:`TimerDispatch.defer`
and runs after the period's ticks, one job a period, so the nodes' reports (due in the same
tick) do not all land in one period.

With :meth:`TimerDispatch.hold_start` the timer is made stopped until
:meth:`TimerDispatch.start` (``etv-run`` in one process: every node's tick 0 one period
after the run's start-up, not during it).

Only for nodes on a bus (built, spun and destroyed together by ``etv-run`` or
:mod:`etv_bringup.group`); any other node keeps a timer of its own.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

_ATTRIBUTE = "_etv_timer_dispatch"


class TimerDispatch:
    """The shared realtime timer of one context and period."""

    @classmethod
    def of(cls, context, period: float) -> TimerDispatch:
        """The dispatch of ``context`` at ``period`` (made on first use, no timer yet)."""
        dispatches = getattr(context, _ATTRIBUTE, None)
        if dispatches is None:
            dispatches = {}
            setattr(context, _ATTRIBUTE, dispatches)
        key = round(period * 1e9)
        dispatch = dispatches.get(key)
        if dispatch is None:
            dispatch = dispatches[key] = cls(period)
        return dispatch

    @classmethod
    def running(cls, context) -> TimerDispatch | None:
        """A dispatch of ``context`` whose timer runs, if any."""
        for dispatch in getattr(context, _ATTRIBUTE, {}).values():
            if dispatch.timer is not None:
                return dispatch
        return None

    def __init__(self, period: float):
        self.period = float(period)
        self.members: list[Callable[[], None] | None] = []
        self.timer = None
        self._bus = None
        self._deferred: deque[Callable[[], None]] = deque()
        self._held = False

    def reserve(self) -> int:
        """A member's place in the period (the order of the calls)."""
        self.members.append(None)
        return len(self.members) - 1

    def join(self, node, slot: int, on_tick: Callable[[], None]):
        """Call ``on_tick()`` at ``slot`` every period from the shared timer (created on
        ``node`` by the first member to join); returns the timer (for its next release)."""
        self.members[slot] = on_tick
        if self.timer is None:
            from rclpy.clock import Clock, ClockType

            from etv_ros.local_bus import LocalBus

            self._bus = LocalBus.of(node.context)

            steady = Clock(clock_type=ClockType.STEADY_TIME)  # no jumps of the system clock
            timer = self.timer = node.create_timer(self.period, self._on_timer, clock=steady)
            if self._held:
                timer.cancel()
        return self.timer

    def hold_start(self) -> None:
        """Keep the timer stopped (from its creation) until :meth:`start`."""
        self._held = True
        if self.timer is not None:
            self.timer.cancel()

    def start(self) -> None:
        """Start a held timer: its first period ends one period from now."""
        self._held = False
        if self.timer is not None:
            self.timer.reset()

    def defer(self, job: Callable[[], None]) -> None:
        """Run ``job()`` after the ticks of a coming period (one job a period, in order)."""
        self._deferred.append(job)

    def _on_timer(self) -> None:
        bus = self._bus
        if bus is not None:
            bus.hold()  # the period's DDS sends after its ticks
        try:
            for on_tick in self.members:
                if on_tick is not None:
                    on_tick()
        finally:
            if bus is not None:
                bus.release()
        if self._deferred:
            self._deferred.popleft()()
