"""``etv-record``: records every contract topic into a rosbag2-layout MCAP bag.

Subscriptions are raw (the CDR bytes go to the bag untouched) with the
contract QoS. Per message:

* ``log_time`` = this node's clock when the message is taken: ROS time, i.e.
  the simulated ``/clock`` time when ``use_sim_time`` is on (lockstep), else
  the system (wall) clock. This is what rosbag2 records.
* ``publish_time`` = the middleware's source timestamp: the publisher's system
  (wall) clock at ``publish()``, whatever ``use_sim_time`` says.

The bag's ``custom_data`` names both clocks (``log_time_clock``: ``ros_time_sim``
or ``system``; ``publish_time_clock``: ``system``) and, at close, the messages
missing from each data topic's publisher sequence numbers (``lost_messages``,
JSON). A callback drains every message waiting on its subscription, so the
recorder keeps up with 11 topics at 1 kHz. Stopping with SIGINT/SIGTERM (or
:meth:`Recorder.close`) finalises the bag; a recorder killed outright leaves
everything up to the last flush readable.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import sys
import time
from collections.abc import Mapping
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter

from etv_bag.bag_writer import Rosbag2McapWriter, bag_dir_problem, qos_profile
from etv_core import contract
from etv_ros.qos import clock_qos, topic_qos

_WITH_INFO = inspect.Signature(
    [
        inspect.Parameter("msg", inspect.Parameter.POSITIONAL_OR_KEYWORD),
        inspect.Parameter("info", inspect.Parameter.POSITIONAL_OR_KEYWORD),
    ]
)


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


def default_bag_dir(root: str = "bags") -> Path:
    """``bags/etv_YYYY_MM_DD-HH_MM_SS`` (rosbag2's naming, with our prefix)."""
    return Path(root) / time.strftime("etv_%Y_%m_%d-%H_%M_%S")


class Recorder(Node):
    """Records ``topics`` (default: ``contract.TOPIC_TYPES``) into the bag directory ``out_dir``.

    ``use_sim_time=None`` leaves the parameter to the ROS arguments.
    ``custom_data`` is added to the bag's custom_data (strings; e.g. the
    bring-up's ``loop_rate_hz``, which ``etv-bag`` uses for lockstep time). Counts of
    recorded messages are in :attr:`counts` (also :meth:`recorded`); gaps seen
    in the publishers' sequence numbers on single-publisher topics (every data
    topic) are in :attr:`lost`.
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
    ):
        overrides = (
            [] if use_sim_time is None else [Parameter("use_sim_time", value=bool(use_sim_time))]
        )
        super().__init__(node_name, context=context, parameter_overrides=overrides)
        self.topics = dict(contract.TOPIC_TYPES if topics is None else topics)
        sim = self.get_parameter("use_sim_time").value
        custom = {
            "log_time_clock": "ros_time_sim" if sim else "system",
            "publish_time_clock": "system",
            "recorder": "etv-record",
            **{str(k): str(v) for k, v in (custom_data or {}).items()},
        }
        self._writer = Rosbag2McapWriter(
            out_dir,
            {t: (ty, offered_qos(subscription_qos(t))) for t, ty in self.topics.items()},
            chunk_size=chunk_size,
            flush_period=flush_period,
            custom_data=custom,
        )
        self.bag_dir = self._writer.path
        self.write_error: str | None = None  # the one line printed when writing failed
        self.stop_on_error = False  # etv-record: print it and shut the context down
        self.counts: dict[str, int] = {t: 0 for t in self.topics}
        self.lost: dict[str, int] = {t: 0 for t in self.topics}
        self._single_publisher = set(contract.DATA_TOPICS + contract.SAFETY_TOPICS) | {
            contract.CLOCK_TOPIC
        }
        self._last_seq: dict[str, int] = {}
        self._subs = {}
        self._now = self._receive_clock()
        for topic, type_name in self.topics.items():
            holder: list = []
            holder.append(
                self.create_subscription(
                    _message_class(type_name),
                    topic,
                    self._make_callback(topic, holder),
                    subscription_qos(topic),
                    raw=True,
                )
            )
            self._subs[topic] = holder[0]
        self._flush_timer = self.create_timer(
            flush_period, self.flush, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self._matched_pub = self.create_publisher(
            DiagnosticArray, contract.RECORDER_STATUS, topic_qos()
        )
        self._matched_timer = self.create_timer(
            MATCHED_PERIOD, self._publish_matched, clock=Clock(clock_type=ClockType.STEADY_TIME)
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

    def _make_callback(self, topic: str, holder: list):
        add = self._writer.add_message
        now = self._now
        track = topic in self._single_publisher

        def record(data: bytes, info: dict) -> None:
            add(topic, data, now(), info["source_timestamp"])
            if track:
                seq = info.get("publication_sequence_number")
                if seq is not None:
                    last = self._last_seq.get(topic)
                    if last is not None and seq > last + 1:
                        self.lost[topic] += seq - last - 1
                    self._last_seq[topic] = seq
            self.counts[topic] += 1

        def on_message(*args) -> None:
            if self._writer.closed:
                return
            try:
                record(*(args[0] if len(args) == 1 else args))
                sub = holder[0]
                with sub.handle:
                    while True:
                        taken = sub.handle.take_message(sub.msg_type, True)
                        if taken is None:
                            return
                        record(*taken)
            except OSError as exc:
                self._failed(exc)

        # rclpy picks "with MessageInfo" from the signature; the executors then call
        # cb(msg, info) (SingleThreadedExecutor) or cb((msg, info)) (EventsExecutor, 7.1.6).
        on_message.__signature__ = _WITH_INFO
        return on_message

    def recorded(self, topic: str | None = None) -> int:
        """Messages recorded on ``topic``, or in total."""
        return self.counts[topic] if topic is not None else sum(self.counts.values())

    def matched(self) -> dict[str, int]:
        """Publishers matched to each recorded topic (0: messages would be missed)."""
        return {t: sub.get_publisher_count() for t, sub in self._subs.items()}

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
        """Finalise the bag (summary, footer, final metadata.yaml). Idempotent."""
        if not self._writer.closed:
            self._flush_timer.cancel()
            self._writer.custom_data["lost_messages"] = json.dumps(
                {t: self.lost[t] for t in self.topics if t in self._single_publisher}
            )
            self._writer.close()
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
            )
        )
        made[0].stop_on_error = True
        return made[0]

    code = run_node(make, argv)
    return 1 if code == 0 and made and made[0].write_error else code


if __name__ == "__main__":
    sys.exit(main())
