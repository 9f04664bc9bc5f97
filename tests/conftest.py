"""Shared test fixtures: ROS environment on loopback and a private Context per test."""

from __future__ import annotations

import gc
import itertools
import os
import signal
import subprocess
import time
from collections import deque

import pytest

from etv_ros.domains import parse_range, reserve_domain
from etv_ros.env import prepare_ros_env

prepare_ros_env()  # ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, AMENT_PREFIX_PATH
os.environ.setdefault("MPLBACKEND", "Agg")


def _domain_range() -> range:
    """Domain ids the tests may take: ``ETV_TEST_DOMAINS=LO-HI`` (inclusive), or a range
    given as ``ROS_DOMAIN_ID=LO-HI``, else 100-189 (valid on Fast DDS with LOCALHOST)."""
    spec = os.environ.get("ETV_TEST_DOMAINS")
    if spec is None and "-" in os.environ.get("ROS_DOMAIN_ID", ""):
        spec = os.environ.pop("ROS_DOMAIN_ID")  # a range is no domain id for rcl
    return parse_range(spec or "100-189")


_RANGE = _domain_range()
_OFFSET = itertools.count((os.getpid() * 7) % len(_RANGE))
_HELD: deque = deque()  # the latest reservations; a test may run two loops at once


def next_domain_id() -> int:
    """A domain id for one test from :func:`_domain_range`, reserved through
    domain_coordinator as ``etv-run --isolate`` does, so that parallel test runs and
    isolated runs on this host never share one (held until four more are taken)."""
    reservation = reserve_domain(_RANGE, next(_OFFSET))
    _HELD.append(reservation)
    if len(_HELD) > 4:
        _HELD.popleft().release()
    return reservation.domain_id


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
        _destroy_nodes(ctx)


def _destroy_nodes(ctx) -> None:
    """Destroy the nodes a test left in ``ctx``: while one lives (a failed test's traceback
    holds its nodes), its DDS participant stays on the domain, and a later test that takes
    the domain sees it as a foreign run or publisher."""
    from rclpy.node import Node

    gc.collect()  # what nothing holds any more goes without a search
    for obj in gc.get_objects():
        if issubclass(type(obj), Node) and obj.context is ctx:
            obj.destroy_node()


def spin_until(executor, predicate, timeout: float = 10.0) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or the deadline passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def matched(*nodes) -> bool:
    """Discovery between ``nodes`` is done both ways: each publisher is matched with every
    subscription of theirs on its topic and each subscription with every publisher (a
    reader that has not matched a writer yet drops what the writer sends, for good with
    volatile durability; a graph count or the writer's side alone does not tell)."""
    pubs: dict[str, list] = {}
    subs: dict[str, list] = {}
    for node in nodes:
        for p in node.publishers:
            pubs.setdefault(p.topic_name, []).append(p)
        for s in node.subscriptions:
            subs.setdefault(s.topic_name, []).append(s)
    return all(
        all(p.get_subscription_count() >= len(subs[t]) for p in pubs[t])
        and all(s.get_publisher_count() >= len(pubs[t]) for s in subs[t])
        for t in pubs.keys() & subs.keys()
    )


def finish(proc: subprocess.Popen, timeout: float):
    """``proc.communicate(timeout=timeout)``; a process still running then gets Ctrl-C and,
    20 s later, SIGKILL, so it leaves the domain before the next test takes it (the
    ``TimeoutExpired`` is raised again)."""
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
        raise


STARVED_REALTIME_EXITS = (8, 16, 24)
"""Exit codes a realtime run may truthfully end with on a busy 2-core machine: a process
starved for 50 ms makes the controller fall back and recover (8; a starvation the run's end
cuts short leaves the last fallback on) or the plant's watchdog open the bridge for a while
(16), or both; tests of other features accept them."""
