"""Bad input on every input topic of every node (issue 7), in-process.

Each node gets NaN, +-inf and absurd magnitudes (+-1e300) on each of its input topics,
and bursts of messages faster than its loop rate. It must keep running (one output per
tick), keep its state finite, reject or clamp the input, count it, and report it on
``/diagnostics``. Lockstep is used for the values (deterministic: tick k consumes the
k-th message), realtime at a slow rate for the bursts (so a burst falls between two
ticks, or a few on a starved machine: the test counts them). ``/clock`` jumps and bad
runtime parameter values are covered too.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import matched, spin_until
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from etv_controller.node import ControllerNode
from etv_core import contract
from etv_core.gains_format import save_gains
from etv_design.synthesis import loop_gains
from etv_observer.node import ObserverNode
from etv_plant.node import PlantNode
from etv_reference.node import ReferenceNode
from etv_ros.diagnostics import ERROR, WARN
from etv_ros.qos import clock_qos, topic_qos

BAD = [math.nan, math.inf, -math.inf, 1e300, -1e300]
PERIOD = 1e-3


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory):
    return save_gains(tmp_path_factory.mktemp("gains") / "gains.yaml", loop_gains("dv-e5"))


class Driver(Node):
    """Publishes a node's inputs and /clock; records its outputs and its diagnostics."""

    def __init__(self, context, inputs, outputs):
        super().__init__("bad_input_driver", context=context)
        qos = topic_qos()
        self.pubs = {t: self.create_publisher(Float64, t, qos) for t in inputs}
        self.clock = self.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
        self.seen = {t: [] for t in outputs}
        for t in outputs:
            self.create_subscription(Float64, t, self._cb(t), qos)
        self.diag = []
        self.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS, lambda m: self.diag.extend(m.status), qos
        )

    def _cb(self, topic):
        return lambda msg: self.seen[topic].append(msg.data)

    def publish_clock(self, k: int, period: float = PERIOD) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(round(k * period * 1e9), 1_000_000_000)
        self.clock.publish(msg)

    def last_status(self, name: str):
        mine = [s for s in self.diag if s.name == name]
        return mine[-1] if mine else None


def _setup(ctx, node, inputs, outputs):
    driver = Driver(ctx, inputs, outputs)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(driver)
    assert spin_until(ex, lambda: matched(node, driver), 20)
    return driver, ex


def _run_lockstep(ex, driver, out_topic, ticks, values_for):
    """Tick k: publish the inputs of index k, then /clock k; wait for output k."""
    for k in range(ticks):
        for topic, value in values_for(k).items():
            driver.pubs[topic].publish(Float64(data=float(value)))
        driver.publish_clock(k)
        assert spin_until(ex, lambda: len(driver.seen[out_topic]) >= k + 1, 10), k
    assert len(driver.seen[out_topic]) == ticks


def _values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def _status(ex, driver, name, key, value):
    """The node's last status once one with ``key == value`` has arrived."""
    assert spin_until(
        ex,
        lambda: (
            driver.last_status(name) is not None
            and _values(driver.last_status(name)).get(key) == str(value)
        ),
        10,
    ), name
    return driver.last_status(name)


def _bad_at(k: int, start: int = 10, every: int = 10):
    """The bad value for tick k (one every ``every`` ticks from ``start``), or None."""
    if k >= start and (k - start) % every == 0 and (k - start) // every < len(BAD):
        return BAD[(k - start) // every]
    return None


TICKS = 101  # diagnostics are published every 100 ticks: tick 100 reports the counters


NO_STAGE = [Parameter("power_stage_input", value=False)]  # a driver with a voltage only
NO_MONITOR = [Parameter("monitor.enabled", value=False)]  # a driver without the two sensors


def test_plant_voltage(ros_context):
    plant = PlantNode(context=ros_context, lockstep=True, parameter_overrides=NO_STAGE)
    driver, ex = _setup(
        ros_context,
        plant,
        [contract.VOLTAGE],
        [contract.ANGLE, contract.TRUTH_VOLTAGE_APPLIED, contract.TRUTH_ANGLE],
    )

    def values(k):
        bad = _bad_at(k)
        return {contract.VOLTAGE: 3.0 if bad is None else bad}

    _run_lockstep(ex, driver, contract.ANGLE, TICKS, values)
    applied = driver.seen[contract.TRUTH_VOLTAGE_APPLIED]
    # tick k applies command k-1: NaN/inf hold the last valid 3 V, +-1e300 saturate at +-12 V
    assert [applied[k + 1] for k in (10, 20, 30, 40, 50)] == [3.0, 3.0, 3.0, 12.0, -12.0]
    for topic in driver.seen:
        assert np.all(np.isfinite(driver.seen[topic])), topic
    c = plant.health.counters
    assert c["rejected_commands"] == 3 and c["clamped_commands"] == 2
    st = _status(ex, driver, "/etv_plant", "rejected_commands", 3)
    assert st.level == WARN and _values(st)["clamped_commands"] == "2"
    plant.destroy_node()


@pytest.mark.parametrize("topic", [contract.ANGLE, contract.VOLTAGE])
def test_observer_inputs(ros_context, gains_file, topic):
    obs = ObserverNode(
        context=ros_context,
        lockstep=True,
        parameter_overrides=[Parameter("gains_file", value=str(gains_file))] + NO_STAGE,
    )
    driver, ex = _setup(
        ros_context,
        obs,
        [contract.ANGLE, contract.VOLTAGE],
        [contract.ESTIMATE_ANGLE, contract.ESTIMATE_VELOCITY],
    )

    def values(k):
        v = {contract.ANGLE: 0.5, contract.VOLTAGE: 4.0}
        bad = _bad_at(k)
        if bad is not None:
            v[topic] = bad
        return v

    _run_lockstep(ex, driver, contract.ESTIMATE_ANGLE, TICKS, values)
    for out in driver.seen:
        assert np.all(np.isfinite(driver.seen[out])), out  # never latched by 5 bad ticks
    c = obs.health.counters
    if topic == contract.ANGLE:
        assert c["rejected_inputs"] == 5  # NaN, +-inf, +-1e300 (range)
        assert c["residual.non_finite"] == 3 and c["residual.out_of_range"] == 2
    else:
        assert c["rejected_inputs"] == 3 and c["clamped_commands"] == 2  # +-1e300 -> +-12 V
    assert c["sensor_fault"] == 0
    st = _status(ex, driver, "/etv_observer", "rejected_inputs", c["rejected_inputs"])
    assert st.level == WARN and _values(st)["sensor_fault"] == "0"
    obs.destroy_node()


@pytest.mark.parametrize(
    "topic", [contract.ESTIMATE_ANGLE, contract.ESTIMATE_VELOCITY, contract.REFERENCE]
)
def test_controller_inputs_hold_then_fall_back_then_recover(ros_context, gains_file, topic):
    ctrl = ControllerNode(
        context=ros_context,
        lockstep=True,
        parameter_overrides=[Parameter("gains_file", value=str(gains_file))] + NO_MONITOR,
    )
    inputs = [contract.ESTIMATE_ANGLE, contract.ESTIMATE_VELOCITY, contract.REFERENCE]
    driver, ex = _setup(ros_context, ctrl, inputs, [contract.VOLTAGE])
    run = range(60, 75)  # 15 bad ticks in a row: the fallback engages

    def values(k):
        v = {contract.ESTIMATE_ANGLE: 0.5, contract.ESTIMATE_VELOCITY: 0.0, contract.REFERENCE: 0.6}
        bad = _bad_at(k)
        if bad is not None:
            v[topic] = bad
        if k in run:
            v[topic] = BAD[k % len(BAD)]
        return v

    _run_lockstep(ex, driver, contract.VOLTAGE, TICKS + 100, values)
    u = driver.seen[contract.VOLTAGE]
    assert np.all(np.isfinite(u)) and max(abs(v) for v in u) <= 12.0
    for k in (10, 20, 30, 40, 50):
        assert u[k] == u[k - 1]  # isolated bad input: last command held
    assert u[60:69] == [u[59]] * 9  # held for fallback_ticks - 1 ticks ...
    assert u[69:75] == [0.0] * 6  # ... then the safe 0 V
    assert u[75] != 0.0  # valid again: control resumes
    assert ctrl.safe.fallbacks == 1 and ctrl.safe.recoveries == 1
    assert ctrl.health.counters["rejected_inputs"] == 5 + len(run)
    errors = [s for s in driver.diag if s.name == "/etv_controller" and s.level == ERROR]
    assert errors and "fallback" in errors[0].message and "0 V" in errors[0].message
    assert spin_until(
        ex, lambda: _values(driver.last_status("/etv_controller")).get("recoveries") == "1", 10
    )
    st = driver.last_status("/etv_controller")
    assert _values(st)["fallbacks"] == "1" and _values(st)["recoveries"] == "1"
    ctrl.destroy_node()


# --- bursts: messages faster than the loop rate ----------------------------------------------

SLOW = 20.0  # Hz: 50 ms between ticks, a burst of 30 messages lands inside one or a few


def _burst(ex, driver, topic, n, value_of, node_loop) -> int:
    """Publish ``n`` messages on ``topic`` just after a tick; the number of the loop's tick
    windows they arrived in (one unless a starved process spread them over ticks: spin_once
    runs one callback, a tick or a message, so each message's window is known)."""
    before = node_loop.tick
    assert spin_until(ex, lambda: node_loop.tick > before, 5)  # just after a tick
    start = node_loop.received[topic]
    for i in range(n):
        driver.pubs[topic].publish(Float64(data=float(value_of(i))))
    windows = set()
    deadline = time.monotonic() + 10
    while node_loop.received[topic] < start + n and time.monotonic() < deadline:
        got = node_loop.received[topic]
        ex.spin_once(timeout_sec=0.01)
        if node_loop.received[topic] > got:
            windows.add(node_loop.tick)
    assert node_loop.received[topic] == start + n
    ticks = node_loop.tick
    assert spin_until(ex, lambda: node_loop.tick >= ticks + 3, 5)  # still running
    return len(windows)


@pytest.mark.parametrize("node_kind", ["plant", "observer", "controller"])
def test_bursts_are_counted_and_the_latest_value_used(ros_context, gains_file, node_kind):
    gains = [Parameter("gains_file", value=str(gains_file))]
    if node_kind == "plant":
        node = PlantNode(context=ros_context, lockstep=False, rate_hz=SLOW, watchdog_timeout=10.0)
        topic, inputs, outputs = (
            contract.VOLTAGE,
            [contract.VOLTAGE],
            [contract.TRUTH_ANGLE, contract.ANGLE],
        )
    elif node_kind == "observer":
        node = ObserverNode(
            context=ros_context,
            lockstep=False,
            rate_hz=SLOW,
            parameter_overrides=gains + NO_MONITOR,
        )
        topic, inputs, outputs = (
            contract.ANGLE,
            [contract.ANGLE, contract.VOLTAGE],
            [contract.ESTIMATE_ANGLE],
        )
    else:
        node = ControllerNode(
            context=ros_context,
            lockstep=False,
            rate_hz=SLOW,
            parameter_overrides=gains + NO_MONITOR,
        )
        topic, inputs, outputs = (
            contract.ESTIMATE_ANGLE,
            [contract.ESTIMATE_ANGLE, contract.ESTIMATE_VELOCITY, contract.REFERENCE],
            [contract.VOLTAGE],
        )
    driver, ex = _setup(ros_context, node, inputs, outputs)
    for t in inputs:  # one valid message on every input
        driver.pubs[t].publish(Float64(data=0.3 if t != contract.VOLTAGE else 2.0))
    assert spin_until(ex, lambda: all(node.loop.received[t] > 0 for t in inputs), 5)
    # 30 messages in a burst, bad values among them, a valid one last
    burst = [0.3 + 1e-4 * i for i in range(29)] + [0.31]
    for i in (3, 7, 11, 15, 19):
        burst[i] = BAD[(i - 3) // 4]
    windows = _burst(ex, driver, topic, len(burst), lambda i: burst[i], node.loop)
    assert 0 < node.loop.extra[topic] == len(burst) - windows  # all but each window's first
    assert node.loop.bursts == sum(node.loop.extra.values())
    for t in outputs:
        assert spin_until(ex, lambda: len(driver.seen[t]) > 0, 5)
        finite = np.isfinite(driver.seen[t])
        first = np.argmax(finite) if node_kind == "observer" else 0  # NaN: no angle yet
        assert finite[-1] and finite[first:].all(), (t, driver.seen[t])
    node.health.publish()
    assert spin_until(
        ex,
        lambda: (
            driver.last_status(node.get_fully_qualified_name()) is not None
            and int(
                _values(driver.last_status(node.get_fully_qualified_name()))["loop.burst_messages"]
            )
            == node.loop.bursts
        ),
        5,
    )
    st = driver.last_status(node.get_fully_qualified_name())
    assert float(_values(st)["loop.jitter_max_us"]) >= 0.0  # realtime timing reported
    if node_kind == "plant":
        assert plant_applied_latest(ex, driver, node, 0.31)
    node.destroy_node()


def plant_applied_latest(ex, driver, plant, value):
    """The plant applies the burst's last command (latest value), not a bad one before it."""
    return spin_until(ex, lambda: plant._command == value, 2)


def test_lockstep_burst_is_counted_and_consumed_by_index(ros_context):
    plant = PlantNode(context=ros_context, lockstep=True, parameter_overrides=NO_STAGE)
    driver, ex = _setup(ros_context, plant, [contract.VOLTAGE], [contract.TRUTH_VOLTAGE_APPLIED])
    driver.publish_clock(0)
    assert spin_until(ex, lambda: len(driver.seen[contract.TRUTH_VOLTAGE_APPLIED]) == 1, 10)
    for i in range(20):  # 20 commands at once, ahead of /clock
        driver.pubs[contract.VOLTAGE].publish(Float64(data=[1.0, math.nan][i % 2]))
    assert spin_until(ex, lambda: plant.loop.received[contract.VOLTAGE] == 20, 10)
    assert plant.loop.extra[contract.VOLTAGE] == 19  # index 0 is tick 1's: on time
    for k in range(1, 6):
        driver.publish_clock(k)
        assert spin_until(ex, lambda: len(driver.seen[contract.TRUTH_VOLTAGE_APPLIED]) == k + 1, 10)
    assert driver.seen[contract.TRUTH_VOLTAGE_APPLIED][1:] == [1.0] * 5  # NaN: 1 V held
    assert plant.health.counters["rejected_commands"] == 2
    plant.destroy_node()


def test_clock_jump_is_skipped_not_replayed(ros_context):
    ref = ReferenceNode(context=ros_context, lockstep=True)
    driver, ex = _setup(ros_context, ref, [], [contract.REFERENCE])
    driver.publish_clock(0)
    assert spin_until(ex, lambda: len(driver.seen[contract.REFERENCE]) == 1, 10)
    driver.publish_clock(10**9)  # 1e6 s ahead: absurd
    assert spin_until(ex, lambda: ref._loop.clock_jumps == 1, 10)
    assert spin_until(ex, lambda: len(driver.seen[contract.REFERENCE]) == 2, 10)
    driver.publish_clock(10**9 + 1)  # and it keeps ticking from there
    assert spin_until(ex, lambda: len(driver.seen[contract.REFERENCE]) == 3, 10)
    assert np.all(np.isfinite(driver.seen[contract.REFERENCE]))
    ref.destroy_node()


def test_bad_runtime_parameter_values_are_refused(ros_context, gains_file):
    ctrl = ControllerNode(
        context=ros_context,
        lockstep=True,
        parameter_overrides=[Parameter("gains_file", value=str(gains_file))] + NO_MONITOR,
    )
    ki = ctrl.controller.config.ki
    for bad in (
        Parameter("ki", value="abc"),
        Parameter("ki", value=-1.0),
        Parameter("ki", value=math.nan),
        Parameter("ki", value=1e300),
        Parameter("fallback_ticks", value=0),
        Parameter("strategy", value="paper"),
    ):
        result = ctrl.set_parameters([bad])[0]
        assert not result.successful and result.reason, bad.name
    assert ctrl.controller.config.ki == ki
    assert ctrl.set_parameters([Parameter("ki", value=100.0)])[0].successful
    assert ctrl.controller.config.ki == 100.0
    ctrl.destroy_node()
    plant = PlantNode(context=ros_context)
    for bad in (Parameter("R", value=2.0), Parameter("fault.dropout_time", value=1.0)):
        assert not plant.set_parameters([bad])[0].successful  # read-only structure
    plant.destroy_node()


def test_pid_strategy_rejects_a_bad_measured_angle(ros_context, gains_file):
    ctrl = ControllerNode(
        context=ros_context,
        lockstep=True,
        parameter_overrides=[
            Parameter("gains_file", value=str(gains_file)),
            Parameter("strategy", value="pid"),
        ]
        + NO_MONITOR,
    )
    inputs = [
        contract.ESTIMATE_ANGLE,
        contract.ESTIMATE_VELOCITY,
        contract.REFERENCE,
        contract.ANGLE,
    ]
    driver, ex = _setup(ros_context, ctrl, inputs, [contract.VOLTAGE])

    def values(k):
        bad = _bad_at(k)
        return {
            contract.ESTIMATE_ANGLE: 0.5,
            contract.ESTIMATE_VELOCITY: 0.0,
            contract.REFERENCE: 0.6,
            contract.ANGLE: 0.5 if bad is None else bad,
        }

    _run_lockstep(ex, driver, contract.VOLTAGE, 60, values)
    u = driver.seen[contract.VOLTAGE]
    assert np.all(np.isfinite(u)) and all(u[k] == u[k - 1] for k in (10, 20, 30, 40, 50))
    assert ctrl.safe.rejected == 5 and not ctrl.safe.fallback
    ctrl.destroy_node()


def test_recorder_records_bad_values_and_bursts_faithfully(ros_context, tmp_path):
    from etv_bag.bag_reader import read_bag
    from etv_bag.recorder_node import Recorder
    from etv_ros.entry import make_executor

    rec = Recorder(tmp_path / "bag", context=ros_context)
    node = Node("burst_pub", context=ros_context)
    pub = node.create_publisher(Float64, contract.ANGLE, topic_qos())
    ex = make_executor(ros_context)
    ex.add_node(rec)
    ex.add_node(node)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 20)
    values = (BAD + [0.1]) * 50  # 300 messages, as fast as possible
    for i, v in enumerate(values):
        pub.publish(Float64(data=v))
        if i % 50 == 49:  # within the writer's history depth (100)
            assert spin_until(ex, lambda: rec.counts[contract.ANGLE] >= i - 40, 10)
    assert spin_until(ex, lambda: rec.counts[contract.ANGLE] == len(values), 10)
    rec.close()
    got = read_bag(tmp_path / "bag").topics[contract.ANGLE].values
    np.testing.assert_array_equal(got, np.array(values))  # NaN, +-inf, +-1e300 kept
    assert rec.lost[contract.ANGLE] == 0
    ex.shutdown()
    rec.destroy_node()
    node.destroy_node()
