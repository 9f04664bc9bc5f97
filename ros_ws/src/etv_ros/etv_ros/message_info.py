"""Subscription callbacks that receive the message info (sequence numbers, time stamps).

rclpy picks "with MessageInfo" from a callback's signature; its executors then call
``cb(msg, info)`` (SingleThreadedExecutor) or ``cb((msg, info))`` (EventsExecutor,
rclpy 7.1.6). :func:`with_info` hides the difference.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

_WITH_INFO = inspect.Signature(
    [inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD) for name in ("msg", "info")]
)


def with_info(fn: Callable[[Any, dict], None]) -> Callable[..., None]:
    """A subscription callback that hands ``fn`` the message and its info dict."""

    def callback(*args) -> None:
        msg, info = args if len(args) == 2 else args[0]
        fn(msg, info)

    callback.__signature__ = _WITH_INFO  # type: ignore[attr-defined]
    return callback
