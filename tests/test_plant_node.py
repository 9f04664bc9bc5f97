"""In-process tests of the real plant node: voltage in, angle out, watchdog, bad input."""

from __future__ import annotations

import math
import time

import pytest
from conftest import matched, spin_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_plant.node import PlantNode
from etv_ros.diagnostics import ERROR
from etv_ros.qos import clock_qos, topic_qos


class Probe(Node):
    """Test node: publishes voltages (and /clock), records what the plant publishes."""

    def __init__(self, context):
        super().__init__("probe", context=context)
        qos = topic_qos()
        self.voltage = self.create_publisher(Float64, contract.VOLTAGE, qos)
        self.stage = self.create_publisher(Float64, contract.POWER_STAGE, qos)
        self.clock = self.create_publisher(Clock, contract.CLOCK_TOPIC, clock_qos())
        self.seen = {t: [] for t in (contract.ANGLE,) + contract.TRUTH_TOPICS}
        for topic in self.seen:
            self.create_subscription(Float64, topic, self._cb(topic), qos)
        from diagnostic_msgs.msg import DiagnosticArray

        self.diag = []
        self.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS, lambda m: self.diag.append(m), qos
        )

    def _cb(self, topic):
        return lambda msg: self.seen[topic].append(msg.data)

    def publish_tick(self, k: int, period: float) -> None:
        ns = round(k * period * 1e9)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        self.clock.publish(msg)


def _setup(ros_context, **kwargs):
    kwargs.setdefault("parameter_overrides", [Parameter("power_stage_input", value=False)])
    plant = PlantNode(context=ros_context, **kwargs)
    probe = Probe(ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(plant)
    ex.add_node(probe)
    assert spin_until(ex, lambda: matched(plant, probe), 20)  # what is published arrives
    return plant, probe, ex


def test_lockstep_voltage_moves_plate_and_one_message_per_tick(ros_context):
    plant, probe, ex = _setup(ros_context, lockstep=True)
    period = plant.period
    ticks = 200
    for k in range(ticks):
        probe.publish_tick(k, period)
        assert spin_until(ex, lambda: len(probe.seen[contract.ANGLE]) == k + 1, 10), k
        probe.voltage.publish(Float64(data=12.0))
        assert spin_until(ex, lambda: plant.loop.received[contract.VOLTAGE] == k + 1, 10)
    angles = probe.seen[contract.TRUTH_ANGLE]
    assert len(angles) == ticks
    assert angles[0] == pytest.approx(PhysicalParams().theta0)
    assert angles[-1] == pytest.approx(PhysicalParams().theta_max)  # 12 V opens to the stop
    assert all(b >= a - 1e-12 for a, b in zip(angles, angles[1:]))
    assert max(probe.seen[contract.TRUTH_VOLTAGE_APPLIED]) == 12.0
    plant.destroy_node()
    probe.destroy_node()


def test_realtime_watchdog_returns_plate_to_limp_home(ros_context):
    plant, probe, ex = _setup(ros_context, theta_init=1.2, watchdog_timeout=0.05)
    # No command ever arrives: after 50 ms the watchdog switches the bridge off; no
    # current flows and the spring alone returns the plate.
    truth = probe.seen[contract.TRUTH_ANGLE]
    assert spin_until(ex, lambda: len(truth) > 10 and truth[-1] == plant.physical.theta0, 30)
    assert plant.health.counters.get("watchdog_ticks", 0) > 0
    assert "watchdog_trips" not in plant.health.counters  # no command had begun: no trip
    assert probe.seen[contract.TRUTH_ANGLE][-1] == pytest.approx(plant.physical.theta0)
    assert any(s.level == ERROR for m in probe.diag for s in m.status)
    assert probe.seen[contract.TRUTH_CURRENT][-1] == 0.0  # bridge open
    plant.destroy_node()
    probe.destroy_node()


def test_lockstep_power_stage_request_opens_the_bridge(ros_context):
    plant, probe, ex = _setup(ros_context, lockstep=True, parameter_overrides=[])
    drive, off = 150, 250  # 12 V drive to the open stop, then an unknown code, then off
    for k in range(drive + off):
        probe.publish_tick(k, plant.period)
        assert spin_until(ex, lambda: len(probe.seen[contract.TRUTH_CURRENT]) == k + 1, 10), k
        code = contract.POWER_STAGE_DRIVE if k < drive - 1 else contract.POWER_STAGE_OFF
        probe.stage.publish(Float64(data=7.0 if k == drive - 1 else code))
        probe.voltage.publish(Float64(data=12.0))
        assert spin_until(ex, lambda: plant.loop.received[contract.POWER_STAGE] == k + 1, 10)
    current, angle = probe.seen[contract.TRUTH_CURRENT], probe.seen[contract.TRUTH_ANGLE]
    assert angle[drive - 1] == plant.physical.theta_max and current[drive - 1] > 7.0
    assert all(i == 0.0 for i in current[drive:])  # free-wheeled to zero within the tick
    assert max(probe.seen[contract.TRUTH_VOLTAGE_APPLIED][drive + 1 :]) < 12.0  # back-EMF only
    assert min(angle[drive:]) <= plant.physical.theta0  # the spring returned it (~0.2 s)
    assert plant.health.counters["rejected_power_stage_requests"] == 1
    assert plant.health.counters["power_stage_off_ticks"] == off
    plant.destroy_node()
    probe.destroy_node()


def test_non_finite_commands_are_rejected_and_counted(ros_context):
    plant, probe, ex = _setup(ros_context, lockstep=True)
    commands = [3.0, math.nan, math.inf, -math.inf, 1e300]
    for k in range(len(commands) + 1):
        probe.publish_tick(k, plant.period)
        assert spin_until(ex, lambda: len(probe.seen[contract.TRUTH_VOLTAGE_APPLIED]) == k + 1, 10)
        if k < len(commands):
            probe.voltage.publish(Float64(data=commands[k]))
            assert spin_until(ex, lambda: plant.loop.received[contract.VOLTAGE] == k + 1, 10)
    applied = probe.seen[contract.TRUTH_VOLTAGE_APPLIED]
    # tick k applies command k-1; NaN/inf hold the last valid 3 V; 1e300 saturates.
    assert applied[1:] == [3.0, 3.0, 3.0, 3.0, 12.0]
    assert plant.health.counters["rejected_commands"] == 3
    assert all(math.isfinite(v) for v in probe.seen[contract.TRUTH_ANGLE])
    plant.destroy_node()
    probe.destroy_node()


def test_params_are_read_only_and_validated(ros_context):
    plant = PlantNode(context=ros_context, parameter_overrides=[Parameter("R", value=2.0)])
    assert plant.physical.R == 2.0
    result = plant.set_parameters([Parameter("R", value=3.0)])[0]
    assert not result.successful
    plant.destroy_node()
    with pytest.raises(ValueError, match="theta_min"):
        PlantNode(
            context=ros_context,
            parameter_overrides=[Parameter("theta_min", value=2.0)],
            name="bad_plant",
        )


def test_params_file_is_loaded(domain_id, tmp_path):
    """`--ros-args --params-file` reaches the node (the shipped set, then one override)."""
    import rclpy
    from rclpy.context import Context

    from etv_core.parameters import PARAMS_DIR

    override = tmp_path / "mine.yaml"
    override.write_text("etv_plant:\n  ros__parameters:\n    Fs: 0.3\n    theta_init: 0.7\n")
    ctx = Context()
    rclpy.init(
        context=ctx,
        domain_id=domain_id,
        args=[
            "--ros-args",
            "--params-file",
            str(PARAMS_DIR / "dv-e5.yaml"),
            "--params-file",
            str(override),
        ],
    )
    try:
        plant = PlantNode(context=ctx)
        assert plant.physical.J == 0.0021 and plant.physical.Fs == 0.3
        assert plant.plant.theta == 0.7
        plant.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_commands_from_a_second_publisher_are_rejected_and_named(ros_context):
    plant, probe, ex = _setup(ros_context, rate_hz=200.0)  # realtime
    intruder = Node("intruder", context=ros_context)
    ex.add_node(intruder)
    applied = probe.seen[contract.TRUTH_VOLTAGE_APPLIED]

    sent = [0]

    def taken() -> int:  # voltage messages the plant took, accepted or rejected
        return plant.loop.received[contract.VOLTAGE] + plant.authority[contract.VOLTAGE].rejected

    def send(evil=None, burst=0) -> None:
        """The owner's 0.5 V and ``burst`` x 12 V from ``evil``, taken by the plant before
        the next are sent (a backlog would grow on a loaded machine until the plant's
        queue dropped messages of both writers)."""
        probe.voltage.publish(Float64(data=0.5))
        for _ in range(burst):
            evil.publish(Float64(data=12.0))
        sent[0] += 1 + burst
        ex.spin_once(timeout_sec=0.0005)
        deadline = time.monotonic() + 10
        while taken() < sent[0] and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.0005)

    def command_for(ticks: int, evil=None, burst=1, until=lambda: True) -> None:
        """Send for ``ticks`` of the plant and until ``until()``: ticks, not seconds (a
        loaded machine spins fewer in one)."""
        end, deadline = len(applied) + ticks, time.monotonic() + 60
        while (len(applied) < end or not until()) and time.monotonic() < deadline:
            send(evil, burst if evil is not None else 0)

    assert spin_until(ex, lambda: plant.count_publishers(contract.VOLTAGE) == 1, 10)
    command_for(100)
    assert plant._command == 0.5 and applied[-1] == 0.5
    authority = plant.authority[contract.VOLTAGE]
    assert authority.owner.startswith("/probe (gid ")

    evil = intruder.create_publisher(Float64, contract.VOLTAGE, topic_qos())
    assert spin_until(
        ex, lambda: plant.count_publishers(contract.VOLTAGE) == 2 and matched(plant, intruder), 10
    )
    start = len(applied)
    # a local process publishes 12 V beside the owner's 0.5 V
    command_for(100, evil, until=lambda: authority.rejected > 50)
    assert 12.0 not in applied  # never applied
    assert authority.rejected > 50 and authority.following  # told apart: the owner's followed
    assert applied[start:] and set(applied[start:]) == {0.5}
    assert plant.health.counters.get("watchdog_ticks", 0) == 0
    assert plant.health.level == ERROR and "/intruder (gid" in plant.health.message

    # The intruder publishes faster until its count reaches the owner's range: the two
    # streams can no longer be told apart, nothing is followed, the watchdog opens the bridge.
    command_for(0, evil, burst=4, until=lambda: not authority.following)
    assert not authority.following
    start = len(applied)
    command_for(100, evil, burst=4)
    assert plant.health.counters["watchdog_ticks"] > 0
    assert 12.0 not in applied and max(abs(v) for v in applied[start + 20 :]) < 0.5
    intruder.destroy_publisher(evil)
    assert spin_until(ex, lambda: plant.count_publishers(contract.VOLTAGE) == 1, 10)
    rejected = authority.rejected
    while authority.pending or authority.rejected == rejected:  # the queue's depth more
        send()
    command_for(60)  # the owner alone again: followed
    assert authority.following and applied[-1] == 0.5 and 12.0 not in applied
    plant.destroy_node()
    probe.destroy_node()
    intruder.destroy_node()
