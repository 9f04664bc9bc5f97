"""The tick loop every node runs: a wall-clock timer or the lockstep ``/clock``.

A node hands :class:`TickLoop` its ``Float64`` inputs and a ``step`` callback
and publishes its outputs from ``step``, once per tick.

* realtime: ``step`` runs on a fixed-rate timer with the latest value of each
  input (as an ECU task would).
* lockstep: ``step`` for tick ``k`` runs once ``/clock`` has reached ``k *
  period`` *and* every input has delivered its message for tick ``k - lag``.
  Inputs are consumed by index, never "latest", so a run depends only on the
  seed, not on message arrival order or machine load. ``lag=0`` inputs come
  from a node earlier in the same tick (e.g. the observer reads the plant's
  angle of this tick), ``lag=1`` from the previous tick (the plant applies the
  controller's command of the previous tick), which breaks the loop.

With the ``start_readers`` parameter (``etv-run`` across processes) the first tick waits
for the node's publishers to match their readers and for the run's common start
(:mod:`etv_ros.start_gate`).

Bad timing of the inputs is counted, never fatal:

* ``extra[topic]``: messages beyond the contract's one per tick. In realtime, a
  second (third, ...) message between two ticks; only the latest is used. In
  lockstep, a message more than one tick ahead of ``/clock``; it stays queued and
  is consumed by index like any other.
* ``fresh[topic]``: messages received since the previous tick (1 per tick in
  lockstep; 0 means the value is stale in realtime).
* ``clock_jumps``: ``/clock`` messages more than :data:`MAX_CATCHUP_TICKS`
  ahead of the loop; the loop skips to the new time instead of running every
  tick in between (which would hang a node without required inputs).
* ``timing`` (realtime): lateness, deadline misses and step cost of the timer, which
  runs on the steady clock (:class:`etv_ros.timing.TickTiming`).

Work of a tick that no node waits for (sends that only a recorder reads) goes to
:meth:`TickLoop.after_tick`: it runs once the tick is over, outside its timed step, as the
DDS sends of a period on a bus do (:mod:`etv_ros.timer_dispatch`); if it overruns the
period, the next tick starts late and counts it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from std_msgs.msg import Float64

from etv_core import contract
from etv_ros import start_gate
from etv_ros.message_info import with_info
from etv_ros.qos import topic_qos
from etv_ros.timing import TickTiming, timer_next_release
from etv_ros.wire import float64_value

MAX_CATCHUP_TICKS = 100
"""A ``/clock`` jump beyond this many ticks is skipped over (counted in ``clock_jumps``)."""


@dataclass(frozen=True)
class Input:
    """A ``Float64`` input: its topic, lockstep lag in ticks, value before the first message.

    In lockstep a ``required`` input blocks the tick until its message for
    ``tick - lag`` has arrived; an optional one passes ``None`` when it has not
    (e.g. the plant without a controller, whose watchdog then holds 0 V).
    """

    topic: str
    lag: int = 0
    default: float = 0.0
    required: bool = True
    gate: Callable[[dict | None], bool] | None = None
    """``gate(message_info)`` False drops the message before it is counted or queued
    (:class:`etv_ros.authority.CommandAuthority`)."""


StepFn = Callable[[int, Mapping[str, float]], None]


def loop_overrides(lockstep: bool | None, rate_hz: float | None) -> list:
    """Parameter overrides for a node built in-process in the given mode.

    ``None`` leaves the value to the command line (``-p lockstep:=true``) or the
    default. Constructor overrides win over the command line in rclpy, so entry
    points pass ``None``.
    """
    from rclpy.parameter import Parameter

    out = []
    if lockstep is not None:
        out += [
            Parameter("lockstep", value=bool(lockstep)),
            Parameter("use_sim_time", value=bool(lockstep)),
        ]
    if rate_hz is not None:
        out.append(Parameter("rate_hz", value=float(rate_hz)))
    return out


def declare_loop_params(node) -> tuple[bool, float]:
    """Declare the read-only ``lockstep`` and ``rate_hz`` parameters; return their values."""
    from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor

    node.declare_parameter(
        "lockstep",
        False,
        ParameterDescriptor(
            description="advance on /clock (simulated time, deterministic) instead of a wall timer",
            read_only=True,
        ),
    )
    node.declare_parameter(
        "rate_hz",
        contract.LOOP_RATE_HZ,
        ParameterDescriptor(
            description="loop rate [Hz]",
            read_only=True,
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=10000.0, step=0.0)],
        ),
    )
    node.declare_parameter(
        start_gate.PARAMETER,
        "",
        ParameterDescriptor(
            description="hold the first tick until each publisher has matched this many "
            "readers (TOPIC=COUNT,...), then start on the run's go (etv-run sets it; empty: "
            "start at once)",
            read_only=True,
        ),
    )
    lockstep = node.get_parameter("lockstep").value
    if lockstep and not node.get_parameter("use_sim_time").value:
        from rclpy.parameter import Parameter

        node.set_parameters([Parameter("use_sim_time", value=True)])  # clock = /clock
    return lockstep, node.get_parameter("rate_hz").value


class TickLoop:
    """Runs ``step(tick, inputs)`` once per period, in realtime or lockstep."""

    def __init__(self, node, step: StepFn, inputs: list[Input], period: float, lockstep: bool):
        if not period > 0.0:
            raise ValueError(f"loop period must be > 0, got {period!r}")
        self._node = node
        self._step = step
        self._inputs = list(inputs)
        self.period = float(period)
        self.lockstep = lockstep
        self.tick = 0
        self.received = {i.topic: 0 for i in self._inputs}
        self._latest = {i.topic: i.default for i in self._inputs}
        self._queues: dict[str, deque] = {i.topic: deque() for i in self._inputs}
        self._popped = {i.topic: 0 for i in self._inputs}  # index of queue[0]
        self._clock_tick = -1
        self.extra = {i.topic: 0 for i in self._inputs}
        self.fresh = {i.topic: 0 for i in self._inputs}
        self._at_tick = {i.topic: 0 for i in self._inputs}
        self.clock_jumps = 0
        self._required = [(i.topic, i.lag) for i in self._inputs if i.required]
        self._specs = [(i.topic, i.lag, i.default, i.required) for i in self._inputs]
        self.timing: TickTiming | None = None
        self._after: list[Callable[[], None]] = []
        from etv_ros.local_bus import LocalBus

        bus = LocalBus.of(node.context)  # this process's publishers, delivered without DDS
        self._subs = []
        for i in self._inputs:
            remote, local = self._make_cb(i.topic)
            name = contract.relative(i.topic)
            if bus is not None:  # a topic this process publishes: not another process's
                remote = bus.screen(node.resolve_topic_name(name), remote)
            sub = node.create_subscription(Float64, name, remote, topic_qos(), raw=True)
            self._subs.append(sub)
            if bus is not None:
                bus.subscribe(sub.topic_name, local)
        self._timer = None
        self.dispatch = None  # realtime on a bus: the process's shared timer, our place in it
        if bus is not None and not lockstep:
            from etv_ros.timer_dispatch import TimerDispatch

            self.dispatch = TimerDispatch.of(node.context, self.period)
            self._slot = self.dispatch.reserve()
        readers = ""
        if node.has_parameter(start_gate.PARAMETER):
            readers = node.get_parameter(start_gate.PARAMETER).value
        self.gate = None  # etv_ros.start_gate: the first tick waits for the run's go
        if readers:
            on_go = (lambda _t0: None) if lockstep else self._start_timer_at
            self.gate = start_gate.StartGate(node, start_gate.parse_readers(readers), on_go)
        if lockstep:  # the process's one /clock subscription also sets the node's sim time
            from etv_ros.clock_dispatch import ClockDispatch

            ClockDispatch.join(node, self._on_clock)
        elif self.gate is None:
            self._start_timer()

    def _start_timer(self) -> None:
        """The realtime timer, on the steady clock: no jumps of the system clock in the
        schedule; on a :class:`etv_ros.local_bus.LocalBus`, the process's shared one
        (:class:`etv_ros.timer_dispatch.TimerDispatch`)."""
        if self.dispatch is not None:
            self._timer = self.dispatch.join(self._node, self._slot, self._on_timer)
        else:
            from rclpy.clock import Clock, ClockType

            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._timer = self._node.create_timer(self.period, self._on_timer, clock=steady)
        self.timing = TickTiming(self.period, timer_next_release(self._timer))

    def _start_timer_at(self, t0: float) -> None:
        """Start the realtime timer so that its first tick is at ``t0`` [s, system clock]
        (at once if that has passed)."""
        import time

        delay = t0 - time.time() - self.period
        if delay <= 0.0:
            self._start_timer()
            return
        from rclpy.clock import Clock, ClockType

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        once: list = []

        def fire() -> None:
            self._node.destroy_timer(once[0])
            self._start_timer()

        once.append(self._node.create_timer(delay, fire, clock=steady))

    def _make_cb(self, topic: str):
        """The input's callbacks: for its DDS subscription, and ``(data, info)`` for the
        process's :class:`etv_ros.local_bus.LocalBus`."""
        inp = next(i for i in self._inputs if i.topic == topic)
        lag = inp.lag
        received, extra, queue = self.received, self.extra, self._queues[topic]

        def cb(data: bytes) -> None:  # raw: the CDR bytes, no Float64 object built
            value = float64_value(data)
            n = received[topic] = received[topic] + 1
            if self.lockstep:
                if n - 1 + lag > self._clock_tick + 1:
                    extra[topic] += 1
                queue.append(value)
                self._try_fire()
            else:
                if n - self._at_tick[topic] > 1:
                    extra[topic] += 1
                self._latest[topic] = value

        gate = inp.gate
        if gate is None:
            return cb, lambda data, _info: cb(data)

        def gated(data: bytes, info: dict) -> None:
            if gate(info):
                cb(data)

        return with_info(gated), gated

    def _on_timer(self) -> None:
        timing = self.timing
        if timing is None:  # the timer exists only with its timing (realtime)
            raise RuntimeError("realtime tick without its timing")
        timing.start()
        for topic, n in self.received.items():
            self.fresh[topic] = n - self._at_tick[topic]
            self._at_tick[topic] = n
        self._step(self.tick, dict(self._latest))
        self.tick += 1
        timing.end()
        self._run_after()

    def after_tick(self, job: Callable[[], None]) -> None:
        """Run ``job()`` when the current tick's step has returned (realtime: after its
        timing ends)."""
        self._after.append(job)

    def _run_after(self) -> None:
        after = self._after
        while after:
            after.pop(0)()

    def _on_clock(self, ns: int) -> None:
        tick = int(round(ns * 1e-9 / self.period))
        if tick - max(self.tick, self._clock_tick) > MAX_CATCHUP_TICKS:
            self.clock_jumps += 1
            self.tick = tick
        self._clock_tick = max(self._clock_tick, tick)
        self._try_fire()

    def _value_for(self, topic: str, lag: int, default: float, tick: int):
        """The input's value for ``tick`` in lockstep, or None while it has not arrived."""
        index = tick - lag
        if index < 0:
            return default
        q = self._queues[topic]
        popped = self._popped[topic]
        while q and popped < index:
            q.popleft()
            popped += 1
        self._popped[topic] = popped
        if q and popped == index:
            return q[0]
        return None

    def _try_fire(self) -> None:
        received, fresh, value_for = self.received, self.fresh, self._value_for
        while self.tick <= self._clock_tick:
            tick = self.tick
            for topic, lag in self._required:  # quick test: message tick - lag not here yet
                if received[topic] <= tick - lag:
                    return
            values = {}
            for topic, lag, default, required in self._specs:
                v = value_for(topic, lag, default, tick)
                if v is None and required:
                    return
                values[topic] = v
            for topic, v in values.items():
                fresh[topic] = 0 if v is None else 1
            self._step(tick, values)
            self.tick = tick + 1
            self._run_after()

    @property
    def bursts(self) -> int:
        """Messages beyond one per tick, over every input."""
        return sum(self.extra.values())

    @property
    def time(self) -> float:
        """Loop time of the current tick [s]."""
        return self.tick * self.period
