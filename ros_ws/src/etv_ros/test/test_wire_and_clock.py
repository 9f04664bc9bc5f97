"""The raw Float64 bytes and the one-per-process /clock dispatch."""

from __future__ import annotations

import math
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from etv_core import contract
from etv_ros.clock_dispatch import ClockDispatch
from etv_ros.entry import make_executor
from etv_ros.env import prepare_ros_env
from etv_ros.qos import clock_qos
from etv_ros.wire import float64_cdr, float64_value


@pytest.mark.parametrize("value", [0.0, -0.0, 1.5, -12.0, 1e-300, math.pi, math.inf])
def test_float64_bytes_are_rclpys_serialisation(value):
    assert float64_cdr(value) == serialize_message(Float64(data=value))
    assert deserialize_message(float64_cdr(value), Float64).data == value
    assert float64_value(serialize_message(Float64(data=value))) == value


def test_big_endian_float64_is_read():
    import struct

    assert float64_value(b"\x00\x00\x00\x00" + struct.pack(">d", -2.25)) == -2.25


def test_nan_round_trips():
    assert math.isnan(deserialize_message(float64_cdr(math.nan), Float64).data)


@pytest.fixture
def context():
    import os

    prepare_ros_env()
    lo = int(os.environ.get("ETV_TEST_DOMAINS", "100-189").partition("-")[0])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lo + os.getpid() % 10)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def _sim_node(name, ctx):
    from rclpy.parameter import Parameter

    return rclpy.create_node(
        name, context=ctx, parameter_overrides=[Parameter("use_sim_time", value=True)]
    )


def test_one_clock_subscription_feeds_every_member(context):
    a, b = _sim_node("etv_test_a", context), _sim_node("etv_test_b", context)
    ticks = {"a": [], "b": []}
    ClockDispatch.join(a, ticks["a"].append)
    dispatch = ClockDispatch.join(b, ticks["b"].append)
    src = rclpy.create_node("etv_test_clock_src", context=context)
    pub = src.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
    ex = make_executor(context)
    for n in (a, b, src):
        ex.add_node(n)
    try:
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        clock_subs = [s for n in (a, b) for s in n.subscriptions if s.topic_name == "/clock"]
        assert len(clock_subs) == 1  # the dispatch's; the nodes' TimeSources do not subscribe
        pub.publish(Clock(clock=Time(nanoseconds=2_500_000_000).to_msg()))
        while not ticks["b"] and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert ticks == {"a": [2_500_000_000], "b": [2_500_000_000]}
        assert a.get_clock().now().nanoseconds == b.get_clock().now().nanoseconds == 2_500_000_000
        a.destroy_node()  # the host goes: the subscription moves to b
        c = _sim_node("etv_test_c", context)
        ClockDispatch.join(c)
        ex.add_node(c)
        assert dispatch.members == 2
        assert c.get_clock().now().nanoseconds == 2_500_000_000  # the latest time at once
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        pub.publish(Clock(clock=Time(nanoseconds=3_000_000_000).to_msg()))
        while len(ticks["b"]) < 2 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert ticks["b"] == [2_500_000_000, 3_000_000_000] and ticks["a"] == [2_500_000_000]
        assert c.get_clock().now().nanoseconds == 3_000_000_000
    finally:
        nodes = list(ex.get_nodes())
        ex.shutdown()
        for n in nodes:  # a node left alive keeps its participant in the domain
            n.destroy_node()


def test_a_context_and_its_undestroyed_members_are_garbage_together():
    """The dispatch must not keep a context (and nodes a caller left undestroyed, still in
    the graph) alive once nothing else holds it."""
    import gc
    import os
    import weakref

    prepare_ros_env()
    lo = int(os.environ.get("ETV_TEST_DOMAINS", "100-189").partition("-")[0])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lo + os.getpid() % 10)
    ClockDispatch.join(_sim_node("etv_test_left_alive", ctx), lambda ns: None)
    rclpy.try_shutdown(context=ctx)
    gone = weakref.ref(ctx)
    del ctx
    gc.collect()
    assert gone() is None


def test_the_clock_master_keeps_ahead_ticks_unanswered(context):
    from etv_ros.clock_master import ClockMaster, clock_ns
    from etv_ros.wire import publish_float

    master = ClockMaster(5, 0.001, context=context, ahead=3)
    node = rclpy.create_node("etv_test_answers", context=context)
    seen: list[int] = []
    node.create_subscription(
        Clock, contract.CLOCK_TOPIC, lambda d: seen.append(clock_ns(d)), clock_qos(), raw=True
    )
    answer = node.create_publisher(Float64, contract.relative(contract.VOLTAGE), 10)
    ex = make_executor(context)
    for n in (master, node):
        ex.add_node(n)

    def spin_until(done) -> None:
        deadline = time.monotonic() + 20
        while not done() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)

    try:
        spin_until(lambda: answer.get_subscription_count() >= 1)
        spin_until(lambda: master.clock_subscribers() >= 1)
        master.start()
        spin_until(lambda: len(seen) >= 3)
        assert (master.published, seen) == (3, [0, 1_000_000, 2_000_000])
        publish_float(answer, 0.0)  # tick 0 answered: tick 3 goes
        spin_until(lambda: len(seen) >= 4)
        assert master.published == 4 and master.answered == 1
        for _ in range(4):
            publish_float(answer, 0.0)
        spin_until(lambda: master.finished.done())
        assert master.published == 5 and master.answered == 5  # never beyond the run's ticks
        spin_until(lambda: len(seen) >= 5)
        assert seen == [k * 1_000_000 for k in range(5)]
    finally:
        ex.shutdown()
        for n in (master, node):
            n.destroy_node()
    with pytest.raises(ValueError, match="ahead"):
        ClockMaster(5, 0.001, context=context, ahead=0)
