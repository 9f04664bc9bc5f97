"""In-process tests of the etv_reference node: realtime and lockstep output, diagnostics,
parameters."""

from __future__ import annotations

import math
import os
import selectors
import signal
import subprocess
import sys
import time

import pytest
from conftest import spin_until

from etv_core import contract
from etv_core.errors import ParameterError
from etv_reference.node import ReferenceNode, main
from etv_reference.profiles import Reference, ReferenceConfig
from etv_ros.qos import clock_qos, topic_qos

HALF_PI = math.pi / 2


@pytest.fixture
def probe(ros_context):
    """(executor, node) on the private context; the probe node collects the outputs."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    executor = SingleThreadedExecutor(context=ros_context)
    node = Node("probe", context=ros_context)
    executor.add_node(node)
    try:
        yield executor, node
    finally:
        nodes = list(executor.get_nodes())  # shutdown() forgets them: a node left alive
        executor.shutdown()  # keeps its participant (and publishers) in the domain
        for n in nodes:
            n.destroy_node()


def collect(node, topic, msg_type):
    got = []
    node.create_subscription(msg_type, topic, got.append, topic_qos())
    return got


def start(executor, ref_node, *subscriptions_of):
    """Wait until the reference publisher (and the probe's publishers) are matched, then spin it."""
    pub = next(p for p in ref_node.publishers if p.topic_name == contract.REFERENCE)
    assert spin_until(
        executor,
        lambda: (
            pub.get_subscription_count() >= 1
            and all(p.get_subscription_count() >= 1 for p in subscriptions_of)
        ),
    )
    executor.add_node(ref_node)


def clock_msg(t: float):
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    ns = round(t * 1e9)
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
    return msg


def levels(diags):
    """(level, the node's own counters) of each status (the loop's ``loop.*`` figures left out)."""
    return [
        (s.level, {kv.key: kv.value for kv in s.values if not kv.key.startswith("loop.")})
        for d in diags
        for s in d.status
    ]


def test_realtime_follows_the_pwm(ros_context, probe):
    from std_msgs.msg import Float64

    executor, node = probe
    got = collect(node, contract.REFERENCE, Float64)
    config = ReferenceConfig(frequency=10.0)  # 10 ticks per period at 100 Hz
    ref_node = ReferenceNode(config, context=ros_context, rate_hz=100.0)
    start(executor, ref_node)
    assert spin_until(executor, lambda: len(got) >= 30)
    expected = [Reference(config).value(k / 100.0)[0] for k in range(30)]
    assert [m.data for m in got[:30]] == expected
    assert expected[:10] == [HALF_PI] * 5 + [0.0] * 5


def test_lockstep_one_message_per_tick(ros_context, probe):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    executor, node = probe
    got = collect(node, contract.REFERENCE, Float64)
    diags = collect(node, contract.DIAGNOSTICS, DiagnosticArray)
    clock = node.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
    config = ReferenceConfig(frequency=50.0, duty=0.25)  # 20 ticks per period at 1 kHz
    ref_node = ReferenceNode(config, context=ros_context, lockstep=True)
    start(executor, ref_node, clock)
    assert ref_node.get_parameter("lockstep").value is True
    ref = Reference(config)
    for k in range(41):
        clock.publish(clock_msg(k / 1000.0))
        assert spin_until(executor, lambda: len(got) >= k + 1)
        assert len(got) == k + 1
        assert got[k].data == ref.value(k / 1000.0)[0]
    assert [m.data for m in got[:20]] == [HALF_PI] * 5 + [0.0] * 15
    for _ in range(10):  # no tick, no message
        executor.spin_once(timeout_sec=0.02)
    assert len(got) == 41
    assert spin_until(executor, lambda: len(diags) >= 1)
    assert levels(diags)[0] == (DiagnosticStatus.OK, {"clamped": "0"})
    loop = {kv.key: kv.value for kv in diags[0].status[0].values if kv.key.startswith("loop.")}
    assert loop["loop.ticks"] == "1"  # sent after tick 0, with the loop's figures


def test_lockstep_papers_scenario_and_runtime_parameter(ros_context, probe):
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    executor, node = probe
    got = collect(node, contract.REFERENCE, Float64)
    clock = node.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
    ref_node = ReferenceNode(
        context=ros_context,
        parameter_overrides=[Parameter("lockstep", value=True), Parameter("rate_hz", value=20.0)],
    )
    assert ref_node.get_parameter("use_sim_time").value is True
    start(executor, ref_node, clock)
    clock.publish(clock_msg(2.5))  # ticks 0..50 at once
    assert spin_until(executor, lambda: len(got) >= 51)
    clock.publish(clock_msg(5.0))  # ticks 51..100
    assert spin_until(executor, lambda: len(got) >= 101)
    data = [m.data for m in got]
    assert data == [HALF_PI] * 50 + [0.0] * 50 + [HALF_PI]  # open, close at 2.5 s, open at 5 s
    assert ref_node.set_parameters([Parameter("amplitude", value=1.0)])[0].successful
    clock.publish(clock_msg(5.05))
    assert spin_until(executor, lambda: len(got) >= 102)
    assert got[101].data == 1.0


def test_clamped_requests_are_counted_and_warned(ros_context, probe):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    executor, node = probe
    got = collect(node, contract.REFERENCE, Float64)
    diags = collect(node, contract.DIAGNOSTICS, DiagnosticArray)
    clock = node.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
    config = ReferenceConfig(kind="step", amplitude=2.0, start_time=0.0)
    ref_node = ReferenceNode(config, context=ros_context, lockstep=True, rate_hz=10.0)
    start(executor, ref_node, clock)
    clock.publish(clock_msg(0.0))
    assert spin_until(executor, lambda: len(got) >= 1 and len(diags) >= 1)
    assert levels(diags)[0] == (DiagnosticStatus.WARN, {"clamped": "1"})
    assert "clamped" in diags[0].status[0].message
    clock.publish(clock_msg(1.0))  # tick 10 publishes diagnostics
    assert spin_until(executor, lambda: len(got) >= 11 and len(diags) >= 2)
    assert [m.data for m in got] == [HALF_PI] * 11
    assert levels(diags)[-1] == (DiagnosticStatus.WARN, {"clamped": "11"})


def test_parameters(ros_context, tmp_path):
    from rclpy.parameter import Parameter

    node = ReferenceNode(
        context=ros_context,
        parameter_overrides=[Parameter("kind", value="sine"), Parameter("frequency", value=1.0)],
    )
    assert node.config == ReferenceConfig(kind="sine", frequency=1.0)
    assert node.describe_parameter("duty").floating_point_range[0].to_value == 1.0
    assert node.describe_parameter("rate_hz").read_only
    assert node.get_parameter("use_sim_time").value is False
    assert not node.set_parameters([Parameter("duty", value=1.5)])[0].successful
    assert not node.set_parameters([Parameter("kind", value="pwm")])[0].successful
    result = node.set_parameters([Parameter("angle_min", value=1.6)])[0]
    assert not result.successful and "angle_min" in result.reason
    assert node.set_parameters([Parameter("offset", value=0.3)])[0].successful
    assert node.config.offset == 0.3
    node.destroy_node()
    with pytest.raises(ParameterError, match="duty"):
        ReferenceNode(context=ros_context, parameter_overrides=[Parameter("duty", value=2.0)])
    with pytest.raises(ParameterError, match="file not found"):
        ReferenceNode(
            ReferenceConfig(kind="csv", csv_path=str(tmp_path / "no.csv")), context=ros_context
        )


def test_help_lists_the_parameters(capsys):
    with pytest.raises(SystemExit) as info:
        main(["etv-reference", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for name in (
        "kind",
        "amplitude",
        "offset",
        "frequency",
        "duty",
        "csv_path",
        "rate_hz",
        "lockstep",
        "angle_max",
        "--lockstep",
    ):
        assert name in out


def test_main_reports_a_bad_parameter_in_one_line(domain_id, monkeypatch, capsys):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))
    assert main(["etv-reference", "--ros-args", "-p", "kind:=csv"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: csv_path must name a file when kind is 'csv'"


def test_ctrl_c_exits_cleanly(domain_id):
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain_id),
        RCUTILS_LOGGING_BUFFERED_STREAM="0",
        PYTHONUNBUFFERED="1",
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "etv_reference.node", "--ros-args", "-p", "rate_hz:=50.0"],
        env=env,
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stderr, selectors.EVENT_READ)
        deadline, log = time.monotonic() + 30.0, ""
        while "reference pwm" not in log and time.monotonic() < deadline:
            if sel.select(timeout=deadline - time.monotonic()):
                line = proc.stderr.readline()
                if not line:
                    break
                log += line
        assert "reference pwm" in log, log
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def test_start_gate_holds_tick_0_until_matched_and_go(ros_context, probe):
    """start_readers: no tick before the publisher has its readers and the run says go;
    the first tick comes at the go's t0, not before (etv_ros.start_gate)."""
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64

    from etv_ros.start_gate import StartSignal

    executor, node = probe
    go = StartSignal(node)
    ref_node = ReferenceNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("lockstep", value=False),
            Parameter("start_readers", value="etv/reference=1"),
        ],
    )
    executor.add_node(ref_node)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:  # no reader yet: the node does not report, nor tick
        executor.spin_once(timeout_sec=0.02)
    assert go.reported() == 0 and ref_node._loop.tick == 0
    arrivals: list[float] = []
    node.create_subscription(
        Float64, contract.REFERENCE, lambda _m: arrivals.append(time.time()), topic_qos()
    )
    assert spin_until(executor, lambda: go.reported() == 1)  # matched: it reports
    assert spin_until(executor, lambda: go.ready(1))  # and has acknowledged the not-yet
    assert not go.ready(2)
    end = time.monotonic() + 0.2
    while time.monotonic() < end:  # the not-yet (NaN) is no go: it still waits
        executor.spin_once(timeout_sec=0.02)
    assert not arrivals and ref_node._loop.gate.t0 is None
    t0 = go.go(0.2)
    assert spin_until(executor, lambda: len(arrivals) >= 10)
    assert arrivals[0] >= t0
    assert ref_node._loop.gate.t0 == t0


def test_start_readers_is_checked():
    from etv_ros.start_gate import format_readers, parse_readers

    assert parse_readers("etv/angle=3, etv/voltage=2") == {"etv/angle": 3, "etv/voltage": 2}
    assert parse_readers(format_readers({"etv/a": 1, "/diagnostics": 2})) == {
        "etv/a": 1,
        "/diagnostics": 2,
    }
    for bad in ("etv/angle", "etv/angle=x", "=3"):
        with pytest.raises(ParameterError, match="start_readers"):
            parse_readers(bad)
