"""Live view: the recorder's messages served to Foxglove over its WebSocket protocol.

A :class:`LiveBridge` is a ``foxglove-sdk`` WebSocket server with one channel per
recorded topic: ``ros2msg`` schema (the same definition text the bag holds),
``cdr`` messages, the CDR bytes as the recorder takes them and its log time
(simulated in lockstep). It adds no subscription of its own: the recorder hands
it every message right after writing it to the bag (:meth:`LiveBridge.tee`), so
the bag is complete whatever the viewer does; a viewer too slow to keep up loses
live messages (the SDK's per-client backlog), never recorded ones.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from etv_bag.bag_writer import message_definition

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_ADDRESS = f"{DEFAULT_HOST}:{DEFAULT_PORT}"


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
        self.closed = False

    @property
    def url(self) -> str:
        return f"ws://{format_address(self.host, self.port)}"

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Send one CDR message to every client subscribed to ``topic``."""
        self._log[topic](data, log_time_ns)

    def tee(self, add: Callable[[str, bytes, int, int], None]):
        """``add(topic, data, log_time, publish_time)`` (the bag writer's), then the live view."""
        log = self._log

        def both(topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
            add(topic, data, log_time_ns, publish_time_ns)
            log[topic](data, log_time_ns)

        return both

    def close(self) -> None:
        """Stop the server (clients see the connection close). Idempotent."""
        if not self.closed:
            self.closed = True
            for channel in self._channels.values():
                channel.close()
            self._server.stop()
