"""Live view: the recorder's messages served to Foxglove over its WebSocket protocol.

A :class:`LiveBridge` is a ``foxglove-sdk`` WebSocket server with one channel per
recorded topic: ``ros2msg`` schema (the same definition text the bag holds),
``cdr`` messages, the CDR bytes as the recorder takes them and its log time
(simulated in lockstep). It adds no subscription of its own: the recorder hands
it every message right after writing it to the bag (:meth:`LiveBridge.tee`), so
the bag is complete whatever the viewer does; a viewer too slow to keep up loses
live messages (the SDK's per-client backlog), never recorded ones.

Messages go out in batches (:data:`BATCH` messages or :data:`MAX_DELAY` of wall
time, whichever comes first): the server's threads then wake once per batch instead
of once per message, 18 us of their CPU per tick instead of 130 us (11 topics at
1 kHz, one client); 50 ms is below what a viewer shows.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

from etv_bag.bag_writer import message_definition

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_ADDRESS = f"{DEFAULT_HOST}:{DEFAULT_PORT}"
BATCH = 550  # messages (50 ticks of the 11 data topics)
MAX_DELAY = 0.05  # [s] wall clock


class LiveError(ValueError):
    """The live view cannot be served (bad address, port taken)."""


def parse_address(spec: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> ``(host, port)``; the host defaults to loopback (``[::1]:PORT`` for
    IPv6). Port 0 picks a free one."""
    host, sep, port = spec.rpartition(":")
    host = host.strip("[]") if sep else DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        raise LiveError(f"--foxglove expects [HOST:]PORT, got {spec!r}") from None
    if not 0 <= number <= 65535 or (sep and not host):
        raise LiveError(f"--foxglove expects [HOST:]PORT with a port in 0..65535, got {spec!r}")
    return host, number


def format_address(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


class LiveBridge:
    """A Foxglove WebSocket server on ``host:port`` with a channel per topic of ``topics``
    (topic -> ROS type name). :meth:`close` stops it."""

    def __init__(
        self,
        topics: Mapping[str, str],
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        name: str = "etv",
    ):
        import foxglove

        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name=name, host=host, port=port, context=self._context
            )
        except RuntimeError as exc:
            raise LiveError(
                f"cannot serve Foxglove on {format_address(host, port)}: {exc}"
            ) from None
        self.host, self.port = host, int(self._server.port)
        schemas = {
            type_name: foxglove.Schema(
                name=type_name,
                encoding="ros2msg",
                data=message_definition(type_name).encode("utf-8"),
            )
            for type_name in set(topics.values())
        }
        self._channels = {
            topic: foxglove.Channel(
                topic, schema=schemas[type_name], message_encoding="cdr", context=self._context
            )
            for topic, type_name in topics.items()
        }
        self._log = {topic: channel.base.log for topic, channel in self._channels.items()}
        self._pending: list = []
        self._due = time.monotonic() + MAX_DELAY
        self.closed = False

    @property
    def url(self) -> str:
        return f"ws://{format_address(self.host, self.port)}"

    def offer(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Queue one message for the live view (sent in batches, see :meth:`flush`)."""
        self._pending.append((self._log[topic], data, log_time_ns))
        if len(self._pending) >= BATCH or time.monotonic() >= self._due:
            self.flush()

    def flush(self) -> None:
        """Send every pending message to the clients subscribed to its topic."""
        for log, data, log_time_ns in self._pending:
            log(data, log_time_ns)
        self._pending.clear()
        self._due = time.monotonic() + MAX_DELAY

    def close(self) -> None:
        """Send what is pending and stop the server (clients see the connection close).
        Idempotent."""
        if not self.closed:
            self.flush()
            self.closed = True
            for channel in self._channels.values():
                channel.close()
            self._server.stop()
