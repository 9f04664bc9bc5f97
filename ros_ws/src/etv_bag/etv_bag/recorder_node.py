"""``etv-record``: records every contract topic into a rosbag2-layout MCAP bag.

Subscriptions are raw (the CDR bytes go to the bag untouched) with the
contract QoS. Per message:

* ``log_time`` = this node's clock when the message is taken: ROS time, i.e.
  the simulated ``/clock`` time when ``use_sim_time`` is on (lockstep), else
  the system (wall) clock. This is what rosbag2 records. Messages taken together
  (one callback's drain, or one poll) share one reading of the clock.
* ``publish_time`` = the middleware's source timestamp: the publisher's system
  (wall) clock at ``publish()``, whatever ``use_sim_time`` says.
* ``/clock`` recorded with sim time: ``log_time`` is the time the message carries
  (the node clock would read the previous tick or this one, depending on which of
  the node's two ``/clock`` subscriptions is served first: reruns would differ).

The bag's ``custom_data`` names both clocks (``log_time_clock``: ``ros_time_sim``
or ``system``; ``publish_time_clock``: ``system``) and, at close, the messages
missing from each data topic's publisher sequence numbers (``lost_messages``,
JSON) and, per topic taken from DDS, the median transport delay (``transport_delay_us``,
JSON: the middleware's receipt minus the publisher's source timestamp, both system clock,
of the newest message of each take: what a reader in this process waited, without the
wait for the poll that ``log_time`` adds). Two ways to run it:

* in an executor (the default): a subscription's callback drains every message
  waiting on it and writes them as one batch;
* ``polling=True`` (``etv-record`` and ``etv-run``): the node is in no executor; every
  ``poll_period`` of wall time :meth:`Recorder.poll` takes every waiting message of
  every topic (and, with sim time, the latest ``/clock``) and writes one batch per
  topic, so the loop's nodes pay no recorder callback per message and per tick.
  :meth:`Recorder.start` runs the polls on a thread of their own. The history
  depth (``contract.QOS.depth`` messages per topic) bounds how late a poll may come.
* :meth:`Recorder.tap` (``etv-run``, polling): the single-publisher topics whose publisher is
  in this process are recorded from the publisher itself (each publish also appends its
  bytes to a queue the polls drain) instead of through a DDS reader: no delivery to the
  recorder and no take per message. ``log_time`` is then the time of the publish (the tick's
  ``/clock`` time with sim time), ``publish_time`` the system clock there; nothing can be
  lost in between (``lost`` stays 0); another process's publisher on such a topic is not
  recorded (the run stops on one: ``etv_bringup.run``'s domain guard).

Stopping with SIGINT/SIGTERM (or :meth:`Recorder.close`) finalises the bag; a
recorder killed outright leaves everything up to the last flush readable.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import threading
import time
from collections import deque
from collections.abc import Mapping
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.time import Time

from etv_bag.bag_writer import Rosbag2McapWriter, bag_dir_problem, qos_profile
from etv_core import contract
from etv_ros.clock_master import clock_ns
from etv_ros.message_info import with_info
from etv_ros.qos import clock_qos, topic_qos
from etv_ros.timing import Histogram


def _message_class(type_name: str):
    pkg, ns, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def subscription_qos(topic: str):
    """The contract QoS of ``topic`` (``/clock`` has its own)."""
    return clock_qos() if topic == contract.CLOCK_TOPIC else topic_qos()


def offered_qos(profile) -> list[dict]:
    """The offers recorded for a topic: the contract profile, as one publisher's offer.

    rosbag2 would record one entry per publisher as the graph reports it; every
    publisher of the suite offers the contract profile. Deadline, lifespan and
    liveliness are the rclpy defaults (infinite, automatic).
    """
    return [
        qos_profile(
            profile.history.name.lower(),
            profile.depth,
            profile.reliability.name.lower(),
            profile.durability.name.lower(),
        )
    ]


MATCHED_STATUS = "etv_recorder/matched"
"""Name of the recorder's status on ``contract.RECORDER_STATUS`` (publishers matched per topic)."""
MATCHED_PERIOD = 0.2  # [s] wall clock
POLL_PERIOD = 0.005
"""[s] wall clock between polls: 5 messages per topic at 1 kHz realtime, a batch of
tens of ticks in lockstep, far below the history depth of 1000 messages."""
LOCKSTEP_POLL_PERIOD = 0.02
"""[s] between polls of a recorder that shares its process with lockstep nodes (``etv-run``):
batches of tens of ticks per topic and four times fewer hand-overs of the GIL to its thread
than at :data:`POLL_PERIOD` (measured: 3.4-3.9 x real time against 2.3-2.4 x, one process)."""


def default_bag_dir(root: str = "bags") -> Path:
    """``bags/etv_YYYY_MM_DD-HH_MM_SS`` (rosbag2's naming, with our prefix)."""
    return Path(root) / time.strftime("etv_%Y_%m_%d-%H_%M_%S")


class Recorder(Node):
    """Records ``topics`` (default: ``contract.TOPIC_TYPES``) into the bag directory ``out_dir``.

    ``use_sim_time=None`` leaves the parameter to the ROS arguments.
    ``custom_data`` is added to the bag's custom_data (strings; e.g. the
    bring-up's ``loop_rate_hz``, which ``etv-bag`` uses for lockstep time). ``live``: a
    :class:`etv_bag.live.LiveBridge` that gets every message after the bag (closed with
    the recorder). Counts of
    recorded messages are in :attr:`counts` (also :meth:`recorded`); gaps seen
    in the publishers' sequence numbers on single-publisher topics (every data
    topic) are in :attr:`lost`. ``polling=True``: never add the node to an
    executor; call :meth:`poll` or :meth:`start` (see the module docstring).
    """

    def __init__(
        self,
        out_dir,
        *,
        topics: Mapping[str, str] | None = None,
        context=None,
        use_sim_time: bool | None = None,
        node_name: str = "etv_recorder",
        chunk_size: int = 128 * 1024,
        flush_period: float = 0.5,
        custom_data: Mapping[str, str] | None = None,
        live=None,
        polling: bool = False,
        poll_period: float = POLL_PERIOD,
    ):
        self._live = live
        overrides = (
            [] if use_sim_time is None else [Parameter("use_sim_time", value=bool(use_sim_time))]
        )
        super().__init__(node_name, context=context, parameter_overrides=overrides)
        if not poll_period > 0.0:
            raise ValueError(f"poll_period must be > 0, got {poll_period!r}")
        self.topics = dict(contract.TOPIC_TYPES if topics is None else topics)
        sim = self._sim = self.get_parameter("use_sim_time").value
        custom = {
            "log_time_clock": "ros_time_sim" if sim else "system",
            "publish_time_clock": "system",
            "recorder": "etv-record",
            **{str(k): str(v) for k, v in (custom_data or {}).items()},
        }
        ns = self.get_namespace()
        self._channel = {t: contract.resolve(t, ns) for t in self.topics}  # bag topic names
        if ns != "/":
            custom["namespace"] = ns
        self._writer = Rosbag2McapWriter(
            out_dir,
            {
                self._channel[t]: (ty, offered_qos(subscription_qos(t)))
                for t, ty in self.topics.items()
            },
            chunk_size=chunk_size,
            flush_period=flush_period,
            custom_data=custom,
        )
        self.bag_dir = self._writer.path
        self.write_error: str | None = None  # the one line printed when writing failed
        self.stop_on_error = False  # etv-record: print it and shut the context down
        self.counts: dict[str, int] = {t: 0 for t in self.topics}
        self.lost: dict[str, int] = {t: 0 for t in self.topics}
        self.polling = polling
        self.poll_period = float(poll_period)
        self._single_publisher = set(contract.DATA_TOPICS + contract.SAFETY_TOPICS) | {
            contract.CLOCK_TOPIC
        }
        self._last_seq: dict[str, int] = {}
        self._transport: dict[str, Histogram] = {}  # topic -> DDS transport delays [us]
        self._subs = {}
        self._tapped: dict[str, deque] = {}  # topic -> (log_time, publish_time, data) to write
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.error: BaseException | None = None  # what ended the polling thread, if anything
        if polling:
            self._now, self._clock_sub = self._polled_clock(sim)
        else:
            self._now, self._clock_sub = self._receive_clock(), None
        for topic, type_name in self.topics.items():
            holder: list = []
            holder.append(
                self.create_subscription(
                    _message_class(type_name),
                    contract.relative(topic),
                    self._make_callback(topic, holder),
                    subscription_qos(topic),
                    raw=True,
                )
            )
            self._subs[topic] = holder[0]
        if sim and polling and self._clock_sub is None:
            self._clock_sub = self._subs[contract.CLOCK_TOPIC]
        self._matched_pub = self.create_publisher(
            DiagnosticArray, contract.relative(contract.RECORDER_STATUS), topic_qos()
        )
        self._flush_period = float(flush_period)
        self._next_flush = self._next_matched = time.monotonic()
        if not polling:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._flush_timer = self.create_timer(flush_period, self.flush, clock=steady)
            self._matched_timer = self.create_timer(
                MATCHED_PERIOD, self._publish_matched, clock=steady
            )
        self.get_logger().info(f"recording {len(self.topics)} topics into {self.bag_dir}")

    def _receive_clock(self):
        """A cheap ``now()`` in ns: the node clock, cached from its time jumps with sim time
        (it only changes when /clock arrives), the system clock otherwise (ROS time
        without sim time is system time)."""
        if not self.get_parameter("use_sim_time").value:
            return time.time_ns
        clock = self.get_clock()
        cached = [clock.now().nanoseconds]

        def on_jump(_jump) -> None:
            cached[0] = clock.now().nanoseconds

        self._jump_handle = clock.create_jump_callback(
            JumpThreshold(
                min_forward=Duration(nanoseconds=1),
                min_backward=Duration(nanoseconds=-1),
                on_clock_change=True,
            ),
            post_callback=on_jump,
        )
        return lambda: cached[0]

    def _polled_clock(self, sim: bool):
        """``now()`` and the raw ``/clock`` subscription a poll reads it from (sim time; the
        recorded one when ``/clock`` is recorded), instead of the node's TimeSource."""
        if not sim:
            return time.time_ns, None
        from etv_ros.clock_dispatch import detach_time_source

        detach_time_source(self)  # no one spins it: the polls read /clock themselves
        self._sim_ns = self.get_clock().now().nanoseconds
        sub = None
        if contract.CLOCK_TOPIC not in self.topics:
            sub = self.create_subscription(
                _message_class(contract.CLOCK),
                contract.CLOCK_TOPIC,
                lambda *_: None,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
                raw=True,
            )
        return (lambda: self._sim_ns), sub

    def _record(self, topic: str, taken: list) -> None:
        """Write ``taken`` ``(data, info)`` messages of ``topic``, all stamped now (``/clock``
        in sim time: each with the time it carries, so reruns stay identical); then hand
        them to the live view, if any."""
        if topic == contract.CLOCK_TOPIC and self._sim:
            entries = [(clock_ns(d), info["source_timestamp"], d) for d, info in taken]
        else:
            now = self._now()
            entries = [(now, info["source_timestamp"], d) for d, info in taken]
        if not self._write(topic, entries):
            return
        newest = taken[-1][1]
        received = newest.get("received_timestamp", 0)
        if received:  # 0: the middleware does not say
            delay = self._transport.get(topic) or self._transport.setdefault(topic, Histogram())
            delay.add(max(0, received - newest["source_timestamp"]) / 1000.0)
        if topic in self._single_publisher:  # one publisher: its sequence numbers count up by 1
            first = taken[0][1].get("publication_sequence_number")
            last = taken[-1][1].get("publication_sequence_number")
            if first is None or last is None:
                return
            before = self._last_seq.get(topic, first - 1)
            self.lost[topic] += max(0, last - before - len(taken))
            self._last_seq[topic] = last

    def _write(self, topic: str, entries: list) -> bool:
        """Write ``(log_time, publish_time, data)`` entries of ``topic``, hand them to the live
        view and count them; False if writing failed."""
        try:
            self._writer.add_messages(self._channel[topic], entries)
        except OSError as exc:  # disk full, I/O error
            self._failed(exc)
            return False
        if self._live is not None:
            for log_time, _, data in entries:
                self._live.offer(topic, data, log_time)
        self.counts[topic] += len(entries)
        return True

    def tap(self, publishers, shared: bool = False) -> list[str]:
        """Record the single-publisher topics of these in-process ``publishers`` as they are
        published, without a DDS reader (see the module docstring); returns the topics tapped.
        ``shared``: also the other recorded topics (``/diagnostics``), keeping their DDS
        reader for other processes' publishers (for a process whose readers do not see its
        own writers: :mod:`etv_ros.local_bus`). Call before :meth:`start`, from the thread
        that publishes."""
        if not self.polling:
            raise RuntimeError("Recorder.tap needs polling=True")
        topic_of = {channel: t for t, channel in self._channel.items()}
        sim = self._sim
        now = self._now
        if sim:
            from etv_ros.clock_dispatch import ClockDispatch

            dispatch = ClockDispatch.of(self.context)
            if dispatch is not None:

                def now() -> int:  # the tick being published: this process's latest /clock
                    return dispatch.ns or 0

        for pub in publishers:
            topic = topic_of.get(pub.topic_name)
            single = topic in self._single_publisher
            if topic is None or not (single or shared) or (single and topic in self._tapped):
                continue
            if single:
                sub = self._subs.pop(topic)
                if sub is self._clock_sub:
                    self._clock_sub = None
                self.destroy_subscription(sub)
            queue = self._tapped.setdefault(topic, deque())
            stamp = None if topic == contract.CLOCK_TOPIC and sim else now  # None: its own time
            pub.publish = self._tapped_publish(pub, queue, stamp)
        return list(self.tapped)

    @property
    def tapped(self) -> tuple[str, ...]:
        """The topics recorded from their publisher in this process (:meth:`tap`)."""
        return tuple(self._tapped)

    @staticmethod
    def _tapped_publish(pub, queue: deque, stamp):
        """``pub.publish`` that also queues ``(log_time, publish_time, data)`` for the bag
        (queued first: a :class:`etv_ros.local_bus.LocalBus` publish may run the next ticks
        before it returns)."""
        handle, append, wall = pub.handle, queue.append, time.time_ns
        send = pub.__dict__.get("publish")  # a LocalBus's, else rclpy's (called directly)

        def publish(msg) -> None:
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            append((stamp() if stamp is not None else clock_ns(data), wall(), data))
            if send is not None:
                send(data)
                return
            with handle:
                handle.publish_raw(data)

        return publish

    def _drain_tapped(self, topic: str) -> int:
        queue = self._tapped[topic]
        entries = [queue.popleft() for _ in range(len(queue))]
        if entries:
            self._write(topic, entries)
        return len(entries)

    @staticmethod
    def _take(sub, taken: list) -> list:
        with sub.handle:
            take = sub.handle.take_message
            while True:
                message = take(sub.msg_type, True)
                if message is None:
                    return taken
                taken.append(message)

    def _make_callback(self, topic: str, holder: list):
        def on_message(msg, info: dict) -> None:
            if not self._writer.closed:
                self._record(topic, self._take(holder[0], [(msg, info)]))

        return with_info(on_message)

    def poll(self) -> int:
        """Take and write everything waiting (polling mode); returns the messages taken."""
        if self._writer.closed:
            return 0
        clock_queue = self._tapped.get(contract.CLOCK_TOPIC)
        if clock_queue and self._sim:  # tapped /clock: the time the untapped topics get
            self._set_sim_ns(clock_queue[-1][0])
        if self._clock_sub is not None:
            clocks = self._take(self._clock_sub, [])
            if clocks:
                self._set_sim_ns(clock_ns(clocks[-1][0]))
                if contract.CLOCK_TOPIC in self._subs:
                    self._record(contract.CLOCK_TOPIC, clocks)
        n = sum(self._drain_tapped(topic) for topic in self._tapped)
        for topic, sub in self._subs.items():
            if sub is self._clock_sub:
                continue
            taken = self._take(sub, [])
            if taken:
                self._record(topic, taken)
                n += len(taken)
        now = time.monotonic()
        if now >= self._next_matched:
            self._next_matched = now + MATCHED_PERIOD
            self._publish_matched()
        if now >= self._next_flush:
            self._next_flush = now + self._flush_period
            self.flush()
        return n

    def _set_sim_ns(self, ns: int) -> None:
        self._sim_ns = ns
        clock = self.get_clock()  # a ROSClock: use_sim_time
        clock.set_ros_time_override(Time(nanoseconds=ns))  # type: ignore[attr-defined]

    def start(self) -> None:
        """Poll every ``poll_period`` on a thread of its own until :meth:`close`."""
        if not self.polling:
            raise RuntimeError("Recorder.start needs polling=True")
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._poll_loop, name="etv-recorder", daemon=True
            )
            self._thread.start()

    def poll_until(self, running) -> None:
        """Poll every ``poll_period`` in this thread while ``running()``."""
        while running():
            self.poll()
            time.sleep(self.poll_period)

    def _poll_loop(self) -> None:
        try:
            while not self._stop.wait(self.poll_period):
                self.poll()
        except Exception as exc:  # the context went down under us: stop, say why
            self.error = exc

    def recorded(self, topic: str | None = None) -> int:
        """Messages recorded on ``topic``, or in total."""
        return self.counts[topic] if topic is not None else sum(self.counts.values())

    def matched(self) -> dict[str, int]:
        """Publishers matched to each recorded topic (0: messages would be missed)."""
        tapped = {t: 1 for t in self._tapped}  # its one publisher, in this process
        return {**{t: sub.get_publisher_count() for t, sub in self._subs.items()}, **tapped}

    def _publish_matched(self) -> None:
        """Announce the matched publishers, so a bring-up can start once all are matched."""
        msg = DiagnosticArray()
        msg.status = [
            DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=MATCHED_STATUS,
                message="matched publishers",
                values=[KeyValue(key=t, value=str(n)) for t, n in self.matched().items()],
            )
        ]
        self._matched_pub.publish(msg)

    def flush(self) -> None:
        """Push everything recorded so far to disk (no-op once closed)."""
        try:
            self._writer.flush()
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        """Writing failed (disk full, I/O error): stop recording, say so in one line, keep
        what is on disk (``etv-bag reindex`` rebuilds its index); ``etv-record`` then
        exits 1, ``etv-run`` stops the run."""
        self._writer.closed = True  # no summary: it could not be written either
        if not self.polling:
            self._flush_timer.cancel()
        try:
            self._writer._stream.close()
        except OSError:
            pass  # what was buffered is lost; what was flushed stays
        self.write_error = (
            f"cannot write {self.bag_dir / self._writer.file_name}: "
            f"{exc.strerror or exc}; recording stopped after {self.recorded()} messages, "
            f"the bag keeps what was flushed (etv-bag reindex {self.bag_dir} rebuilds it)"
        )
        if self.stop_on_error:
            import rclpy

            print(f"etv-record: error: {self.write_error}", file=sys.stderr, flush=True)
            rclpy.try_shutdown(context=self.context)

    def close(self) -> None:
        """Stop polling, take what is left, finalise the bag (summary, footer, final
        metadata.yaml). Idempotent."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
            if self.error is not None and self.context.ok():
                self.get_logger().error(f"polling stopped early: {self.error}")
        if self._writer.closed:
            return
        if self.polling and self.context.ok():
            self.poll()
        if not self.polling:
            self._flush_timer.cancel()
        self._writer.custom_data["lost_messages"] = json.dumps(
            {t: self.lost[t] for t in self.topics if t in self._single_publisher}
        )
        self._writer.custom_data["transport_delay_us"] = json.dumps(
            {t: h.percentile(50) for t, h in self._transport.items()}
        )
        self._writer.close()
        if self._live is not None:
            self._live.close()
        if self.context.ok():
            self.get_logger().info(f"bag {self.bag_dir} closed: {self.recorded()} messages")

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="etv-record",
        description="Record every ETV contract topic into a rosbag2 MCAP bag "
        "(DIR/metadata.yaml + DIR/<name>_0.mcap). Stop with Ctrl-C or SIGTERM.",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=None,
        help="bag directory to create (default: bags/etv_<date-time>)",
    )
    parser.add_argument(
        "--clock",
        action="store_true",
        help=f"also record {contract.CLOCK_TOPIC} ({contract.CLOCK})",
    )
    parser.add_argument(
        "--use-sim-time",
        action="store_true",
        help="stamp log_time with the simulated /clock (lockstep runs)",
    )
    parser.add_argument(
        "--chunk-size",
        type=int,
        default=128 * 1024,
        metavar="BYTES",
        help="MCAP chunk size (default: 131072)",
    )
    parser.add_argument(
        "--flush-period",
        type=float,
        default=0.5,
        metavar="S",
        help="wall-clock seconds between flushes to disk (default: 0.5)",
    )
    parser.add_argument(
        "--foxglove",
        metavar="[HOST:]PORT",
        help="also serve every recorded message live to Foxglove (WebSocket; host default "
        "127.0.0.1)",
    )
    parser.add_argument(
        "--custom-data",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="add an entry to the bag's custom_data (repeatable)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    from etv_ros.entry import run_node

    argv = list(sys.argv if argv is None else [sys.argv[0], *argv])
    opts = build_parser().parse_args(remove_ros_args(argv)[1:])
    out = opts.out if opts.out is not None else default_bag_dir()
    problem = bag_dir_problem(out)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    custom = {}
    for item in opts.custom_data:
        key, sep, value = item.partition("=")
        if not sep or not key:
            print(f"error: --custom-data expects KEY=VALUE, got {item!r}", file=sys.stderr)
            return 2
        custom[key] = value
    topics = {
        **contract.TOPIC_TYPES,
        **({contract.CLOCK_TOPIC: contract.CLOCK} if opts.clock else {}),
    }
    live = None
    if opts.foxglove is not None:
        from etv_bag.live import LiveBridge, LiveError, parse_address

        try:
            live = LiveBridge(topics, *parse_address(opts.foxglove))
        except LiveError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"etv-record: Foxglove live view on {live.url}", file=sys.stderr)
    made = []

    def make(_args):
        made.append(
            Recorder(
                out,
                topics=topics,
                use_sim_time=True if opts.use_sim_time else None,
                chunk_size=opts.chunk_size,
                flush_period=opts.flush_period,
                custom_data=custom,
                live=live,
                polling=True,
            )
        )
        made[0].stop_on_error = True
        return made[0]

    try:
        code = run_node(make, argv, spin=Recorder.poll_until)
    finally:
        if live is not None:
            live.close()
    return 1 if code == 0 and made and made[0].write_error else code


if __name__ == "__main__":
    sys.exit(main())
