"""Same-process delivery of the loop's topics, beside DDS (``etv-run``'s own process).

Fast DDS hands a publish to a reader of the same process through its whole delivery
path and the executor (13 deliveries a lockstep tick with every node in one process,
about 100 us of its 240). With the participant property
``fastdds.ignore_local_endpoints`` a process's readers match only *other* processes'
writers. Fast DDS reads it from an XML profile once per process, at the first
participant (:func:`ignoring_local_endpoints` points ``FASTRTPS_DEFAULT_PROFILES_FILE``
at one for that moment). A :class:`LocalBus` (one per context, :meth:`LocalBus.install`,
only where the property is in effect) then hands each publish of the process's attached
publishers to the process's own subscribers directly:

* a publish still goes out through DDS while another process reads the topic (a second
  ``etv-run`` process, ``ros2 topic echo``, Foxglove, an intruder's plant): the writer's
  matched readers, which are then only other processes', are looked at every
  :data:`LOOK_EVERY` publishes (a reader that joins meanwhile starts up to that many
  messages later; with no reader a publish skips DDS, 1.2 us);
* a local subscriber gets the bytes with the message info DDS gives
  (``publication_sequence_number``: each publisher counts its publishes from 1, as its
  DDS writer does), so :class:`etv_ros.authority.CommandAuthority` judges a local
  publisher like a remote one, and other processes' messages still come through DDS;
* a DDS message on a topic an attached publisher of this process publishes is another
  process's, and under the contract (one publisher per topic) another run's: a
  subscription screened with :meth:`LocalBus.screen` drops it and counts it by topic
  (``foreign``), so a second run started on the same domain cannot feed this run's
  clock, tick loops or clock master before the domain guard sees it (it did: a run
  stalled at tick 0, with no cause to name);
* deliveries are queued and run one after another by the first publish of a chain
  (a lockstep tick runs inline, without recursion and without the executor);
* a publisher attached with ``defer=True`` (a topic no node of another process waits for:
  only a recorder or a tool reads it there) sends to DDS after the chain, so the sends
  another process's nodes wait for go first (``etv-run --processes two``: the far
  process's estimates and reference leave after its command; the next tick's plant then
  runs while they are sent);
* between :meth:`LocalBus.hold` and :meth:`LocalBus.release` (a realtime period of
  :class:`etv_ros.timer_dispatch.TimerDispatch`) every DDS send waits for the release:
  the period's ticks run first, then the sends (the others first, the deferred last). A
  send to another process costs 60-220 us of wall time here (waking its reader); held, it
  no longer delays the ticks after it in the period.

The same profile sets the writers' heartbeat period (:data:`HEARTBEAT_PERIOD`; Fast DDS's
default is 3 s). A reliable writer drops a sample from its history once every reader has
acknowledged it, and readers acknowledge on a heartbeat. Left to Fast DDS, the
acknowledgements of a 1 kHz writer came about once a second, each for about a thousand
samples, and the process's DDS receive thread removed them in one pass that searches the
history for each (``History::find_change_nts``, ``WriterHistory::matches_change`` in
``perf``): 3-7 ms of CPU once a second in each process, while the other process's sends
to it waited (its main thread asleep, a core idle, until the pass ended). Measured on 24
December (``perf record`` of the scheduler's switches, per-tick timestamps): the nodes of
``etv-run --processes two`` missed their deadlines mostly in those milliseconds, in both
processes, at 4-7 x the bare timer's rate near idle; with the 0.1 s heartbeat the passes
are gone.
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterator

from etv_ros.authority import SEQUENCE

PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
HEARTBEAT_PERIOD = 0.1
"""[s] between a reliable writer's heartbeats: at 1 kHz, about 100 samples to acknowledge at
a time (with a search per sample, a hundredth of the work for a thousand) for 10
heartbeats a second per writer."""
PROFILE = f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="etv_ignore_local_endpoints" is_default_profile="true">
      <rtps>
        <propertiesPolicy>
          <properties>
            <property>
              <name>fastdds.ignore_local_endpoints</name>
              <value>true</value>
            </property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
    <data_writer profile_name="etv_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>{round(HEARTBEAT_PERIOD * 1e9)}</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""
LOOK_EVERY = 100  # publishes between looks at a publisher's matched readers (other processes')
_ATTRIBUTE = "_etv_local_bus"
_PROBE_TOPIC = "_etv_local_bus_probe"

Deliver = Callable[[bytes, dict], None]


@contextlib.contextmanager
def ignoring_local_endpoints() -> Iterator[None]:
    """Participants created inside (the first of the process: Fast DDS loads its profiles
    once) ignore their own endpoints, and the process's writers heartbeat every
    :data:`HEARTBEAT_PERIOD`. A profiles file the user set wins; the variable is not left
    to child processes."""
    if PROFILES_ENV in os.environ:
        yield
        return
    fd, path = tempfile.mkstemp(prefix="etv-fastdds-", suffix=".xml")
    with os.fdopen(fd, "w") as f:
        f.write(PROFILE)
    os.environ[PROFILES_ENV] = path
    try:
        yield
    finally:
        os.environ.pop(PROFILES_ENV, None)
        os.unlink(path)


def local_endpoints_ignored(context) -> bool:
    """Whether ``context``'s participant ignores its own endpoints (a local reader of a
    local writer does not match: the match is immediate otherwise)."""
    import rclpy
    from std_msgs.msg import Float64

    node = rclpy.create_node("etv_local_bus_probe", context=context)
    try:
        pub = node.create_publisher(Float64, _PROBE_TOPIC, 1)
        node.create_subscription(Float64, _PROBE_TOPIC, lambda _m: None, 1)
        return pub.get_subscription_count() == 0
    finally:
        node.destroy_node()


class LocalBus:
    """The local subscribers of one context, by resolved topic name."""

    @classmethod
    def of(cls, context) -> LocalBus | None:
        """The bus of ``context``, if one is installed."""
        return getattr(context, _ATTRIBUTE, None)

    @classmethod
    def install(cls, context) -> LocalBus | None:
        """Install a bus on ``context`` if its participant ignores local endpoints (else
        DDS delivers locally and a bus would deliver twice): None then."""
        bus = cls.of(context)
        if bus is None and local_endpoints_ignored(context):
            bus = cls()
            setattr(context, _ATTRIBUTE, bus)
        return bus

    def __init__(self):
        self._subscribers: dict[str, list[Deliver]] = {}
        self._pending: deque = deque()
        self._deferred: deque = deque()  # (handle, data): DDS sends for the end of the chain
        self._held: deque = deque()  # (handle, data): DDS sends for the release
        self._holding = False
        self._draining = False
        self._owned: set[str] = set()  # topics an attached publisher publishes
        self.delivered = 0
        self.foreign: dict[str, int] = {}  # DDS messages dropped on owned topics, by topic

    def subscribers(self, topic: str) -> int:
        """Local subscribers of ``topic`` (resolved name)."""
        return len(self._subscribers.get(topic, ()))

    def subscribe(self, topic: str, deliver: Deliver) -> None:
        """``deliver(data, info)`` for every publish on ``topic`` (resolved name) here."""
        self._subscribers.setdefault(topic, []).append(deliver)

    def screen(self, topic: str, callback: Callable) -> Callable:
        """``callback`` for a DDS subscription of ``topic`` (resolved name), dropping (and
        counting in ``foreign``) what arrives while a publisher of this process is attached
        to the topic: another process publishes it too. The signature is kept (rclpy
        reads it to decide whether to pass the message info)."""
        owned, foreign = self._owned, self.foreign

        @functools.wraps(callback)
        def screened(*args) -> None:
            if topic in owned:
                foreign[topic] = foreign.get(topic, 0) + 1
                return
            callback(*args)

        return screened

    def deliver(self, topic: str, data: bytes) -> None:
        """Hand ``data`` to this process's subscribers of ``topic`` (resolved name), for a
        publisher that is not attached and always sends through DDS (the start signal:
        its transient-local sample must be in the writer for the readers that match later,
        which an attached publisher with no reader yet would not send)."""
        now = time.time_ns()
        info = {SEQUENCE: 0, "source_timestamp": now, "received_timestamp": now}
        for subscriber in self._subscribers.get(topic, ()):
            self._pending.append((subscriber, data, info))
        if not self._draining and self._pending:
            self._drain()

    def attach(self, publisher, defer: bool = False) -> None:
        """Let ``publisher.publish`` also deliver to this process's subscribers; ``defer``:
        its DDS send waits for the end of the chain it is published in."""
        from rclpy.serialization import serialize_message

        subscribers = self._subscribers.setdefault(publisher.topic_name, [])
        self._owned.add(publisher.topic_name)
        handle, pending, count = publisher.handle, self._pending, [0]
        deferred, held = self._deferred, self._held
        remote = [0, 0]  # publishes until the next look; other processes' readers at the last
        wall = time.time_ns

        def publish(msg) -> None:
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            if remote[0] <= 0:
                with handle:
                    remote[:] = LOOK_EVERY, handle.get_subscription_count()
            remote[0] -= 1
            if remote[1]:
                if defer:  # sent by the drain below, or by the chain's that runs now
                    deferred.append((handle, data))
                elif self._holding:
                    held.append((handle, data))
                else:
                    with handle:
                        handle.publish_raw(data)
            count[0] += 1
            if subscribers:
                now = wall()
                info = {SEQUENCE: count[0], "source_timestamp": now, "received_timestamp": now}
                for deliver in subscribers:
                    pending.append((deliver, data, info))
            if not self._draining and (pending or deferred):
                self._drain()

        publisher.publish = publish

    def _drain(self) -> None:
        self._draining = True
        pending = self._pending
        try:
            while pending:
                deliver, data, info = pending.popleft()
                deliver(data, info)
                self.delivered += 1
            if not self._holding:
                self._send(self._deferred)
        finally:
            self._draining = False

    def hold(self) -> None:
        """Keep every DDS send for :meth:`release`."""
        self._holding = True

    def release(self) -> None:
        """Send what was kept since :meth:`hold`: the others' first, the deferred last."""
        self._holding = False
        self._send(self._held)
        self._send(self._deferred)

    @staticmethod
    def _send(queue: deque) -> None:
        while queue:
            handle, data = queue.popleft()
            with handle:
                handle.publish_raw(data)
