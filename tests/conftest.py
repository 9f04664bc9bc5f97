"""Shared test fixtures: ROS environment on loopback and a private Context per test."""

from __future__ import annotations

import itertools
import os
import time

import pytest

from etv_ros.env import prepare_ros_env

prepare_ros_env()  # ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, AMENT_PREFIX_PATH
os.environ.setdefault("MPLBACKEND", "Agg")

# Each test gets its own domain id, offset by the pid so parallel runs do not cross.
_DOMAIN_IDS = itertools.count((os.getpid() * 7) % 90)


def next_domain_id() -> int:
    """A domain id for one test, in 100..189 (valid on Fast DDS with LOCALHOST)."""
    return 100 + next(_DOMAIN_IDS) % 90


@pytest.fixture
def domain_id() -> int:
    return next_domain_id()


@pytest.fixture
def ros_context(domain_id):
    """A private, initialised rclpy Context on its own domain id."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, predicate, timeout: float = 10.0) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or the deadline passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()
