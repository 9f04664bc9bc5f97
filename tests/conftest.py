"""Shared test fixtures: ROS environment on loopback and a private Context per test."""

from __future__ import annotations

import itertools
import os
import time

import pytest

from etv_ros.env import prepare_ros_env

prepare_ros_env()  # ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, AMENT_PREFIX_PATH
os.environ.setdefault("MPLBACKEND", "Agg")


def _domain_range() -> tuple[int, int]:
    """Domain ids the tests may take: ``ETV_TEST_DOMAINS=LO-HI`` (inclusive), else 100-189
    (valid on Fast DDS with LOCALHOST). Give parallel runs disjoint ranges."""
    spec = os.environ.get("ETV_TEST_DOMAINS", "100-189")
    lo, _, hi = spec.partition("-")
    return int(lo), int(hi or lo)


_LO, _HI = _domain_range()
# Each test gets its own domain id, offset by the pid so parallel runs rarely cross.
_DOMAIN_IDS = itertools.count((os.getpid() * 7) % (_HI - _LO + 1))


def next_domain_id() -> int:
    """A domain id for one test, cycling through the range of :func:`_domain_range`."""
    return _LO + next(_DOMAIN_IDS) % (_HI - _LO + 1)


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
