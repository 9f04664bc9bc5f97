"""The common start of a run spread over processes (``etv-run --processes two|many``).

A node's publisher sends only to the readers it has *matched*; a message published
before that is never delivered (volatile durability). Nodes that start ticking at
process start therefore lose their first messages to whoever matches later (a reader in
another process, the recorder), and under load that is hundreds of ticks. The gate:

* a node started with ``start_readers`` (``etv/angle=3,etv/voltage=2``: the readers each
  of its publishers must have matched) holds its first tick until its own publishers are
  matched to that many readers (checked every :data:`CHECK_PERIOD` on the steady clock);
* it then subscribes :data:`START` (``etv/start``, ``Float64``: wall-clock time of tick 0
  [s, system clock], transient local): the subscription is its report "matched", which
  the bring-up counts on its own publisher of :data:`START` (its matched subscriptions);
* once every node has reported (and the recorder its matched publishers), the bring-up
  publishes ``t0`` a little in the future; a realtime node starts its timer at ``t0``
  (all processes the same instant); a lockstep node needs no ``t0``: ``/clock`` moves only
  once every node reported.

A node's report is its reader matched by the bring-up's writer, which says nothing of the
reader's side: a reader that has not yet matched the writer drops ``t0``, and Fast DDS
sends it again only on the writer's next heartbeat. Measured (24 December, ``etv-run --mode
realtime --processes many``, 38 starts): ``t0`` acknowledged by every node in 5-8 ms in 30
starts, after 108-297 ms in 8; nodes then started 14-270 ms after the others (in one 20 s
run the controller, ticking without estimates, fell back). So the bring-up first publishes
a *not yet* (NaN, ignored by the nodes; transient local, so every reader that matches gets
it) and says go only once every reader has acknowledged it (:meth:`StartSignal.ready`):
each reader has then matched the writer, and ``t0`` reaches all of them at once (16 starts
after: every node's first message within 1.2-5.7 ms of the first node's).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from etv_core.errors import ParameterError

START = "etv/start"
"""The go topic (relative: in the loop's namespace); not recorded."""
CHECK_PERIOD = 0.01  # [s] between checks of the publishers' matched counts
PARAMETER = "start_readers"


def parse_readers(text: str) -> dict[str, int]:
    """``"etv/angle=3,etv/voltage=2"`` -> ``{"etv/angle": 3, "etv/voltage": 2}``."""
    out: dict[str, int] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        topic, sep, count = item.partition("=")
        if not sep or not topic or not count.strip().isdigit():
            raise ParameterError(f"{PARAMETER}: expected TOPIC=COUNT[,...], got {item!r}")
        out[topic.strip()] = int(count)
    return out


def format_readers(readers: dict[str, int]) -> str:
    """The ``start_readers`` value for ``readers`` (topic -> matched readers)."""
    return ",".join(f"{topic}={n}" for topic, n in sorted(readers.items()))


def start_qos():
    """Reliable, transient local, depth 1: a node that reports late still gets ``t0``."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


class StartGate:
    """Calls ``on_go(t0)`` once ``node``'s publishers are matched and the run said go.

    ``readers``: topic (as the node names it) -> readers its publisher must have matched;
    topics the node does not publish are ignored.
    """

    def __init__(self, node, readers: dict[str, int], on_go: Callable[[float], None]):
        from rclpy.clock import Clock, ClockType

        self._node, self._on_go = node, on_go
        self._wanted = {node.resolve_topic_name(t): n for t, n in readers.items()}
        self.matched = False  # the node reported (its publishers are matched)
        self.t0: float | None = None  # the run's start [s, system clock], once told
        self._sub = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = node.create_timer(CHECK_PERIOD, self._check, clock=steady)

    def pending(self) -> list[str]:
        """``topic (matched/wanted)`` of the node's publishers still short of readers."""
        out = []
        for pub in self._node.publishers:
            want = self._wanted.get(pub.topic_name, 0)
            have = pub.get_subscription_count()
            if have < want:
                out.append(f"{pub.topic_name} ({have}/{want})")
        return out

    def _check(self) -> None:
        if self.pending():
            return
        self._node.destroy_timer(self._timer)
        self.matched = True
        from std_msgs.msg import Float64

        sub = self._sub = self._node.create_subscription(
            Float64, START, self._on_start, start_qos()
        )
        from etv_ros.local_bus import LocalBus
        from etv_ros.wire import float64_value

        bus = LocalBus.of(self._node.context)  # the run's go from this process
        if bus is not None:
            bus.subscribe(
                sub.topic_name,
                lambda data, _info: self._on_start(Float64(data=float64_value(data))),
            )

    def _on_start(self, msg) -> None:
        if self.t0 is not None or not math.isfinite(msg.data):  # NaN: the bring-up's not yet
            return
        self.t0 = float(msg.data)
        self._on_go(self.t0)


class StartSignal:
    """The bring-up's side: counts the nodes that reported, then publishes ``t0``."""

    def __init__(self, node):
        from std_msgs.msg import Float64

        from etv_ros.local_bus import LocalBus

        self._pub = node.create_publisher(Float64, START, start_qos())
        self._bus = LocalBus.of(node.context)  # the gates of this process's nodes
        self._publish(math.nan)  # not yet: what every reader must acknowledge

    def reported(self) -> int:
        """Nodes whose publishers are matched (each subscribes :data:`START` then)."""
        local = 0 if self._bus is None else self._bus.subscribers(self._pub.topic_name)
        return self._pub.get_subscription_count() + local

    def ready(self, nodes: int) -> bool:
        """``nodes`` nodes reported and every reader in another process has acknowledged the
        *not yet*: it has matched this writer, so :meth:`go` reaches it at once."""
        from rclpy.duration import Duration

        return self.reported() >= nodes and self._pub.wait_for_all_acked(Duration(seconds=0))

    def go(self, lead: float) -> float:
        """Publish tick 0 at ``lead`` seconds from now; returns it [s, system clock]."""
        t0 = time.time() + lead
        self._publish(t0)
        return t0

    def _publish(self, value: float) -> None:
        """Through DDS (kept for readers that match later) and to this process's gates."""
        from etv_ros.wire import float64_cdr

        data = float64_cdr(value)
        self._pub.publish(data)
        if self._bus is not None:
            self._bus.deliver(self._pub.topic_name, data)
