"""``etv-controller``: the T-S fuzzy PDC controller as a ROS 2 node.

Subscribes ``/etv/estimate/angle``, ``/etv/estimate/velocity`` and
``/etv/reference`` (this tick), publishes ``/etv/power_stage`` (drive, or off in
the fallback) and ``/etv/voltage`` once per tick, saturated at the supply.
``strategy`` is ``tracking`` (default) or ``paper``
(the paper's law (20), to see that it does not track), or a baseline:
``switched-uio`` (per-mode state feedback on the switched UIO's estimate; run the
observer with ``strategy:=switched-uio``) or ``pid`` (which also subscribes
``/etv/angle`` and uses only it). Gains come from ``gains_file`` or are designed
at start-up for ``params`` (logged); the baselines design for ``params``.

Safety (:mod:`etv_controller.fallback`): a non-finite or absurd input is
rejected and counted, the last command held; after ``fallback_ticks``
consecutive rejected ticks the power stage is requested off (the spring returns the
plate to limp-home), the command is 0 V and the node reports
ERROR, until valid inputs return. The observer publishes NaN estimates once it
has confirmed a sensor fault, so that fault lands here. In realtime an estimate
older than ``input_timeout`` counts as invalid (observer gone); a stale
reference is held (it is a set-point).

Level-2 monitor (:mod:`etv_controller.monitor`, ``monitor.*`` parameters): this node
also runs the function monitor on ``/etv/sensor_1``, ``/etv/sensor_2``, the demand
and the bridge's status (``/etv/power_stage/status``: jam and runaway are judged only
while the bridge drives); a confirmed sensor disagreement, jam or runaway switches
the power stage off
until restart and reports ERROR naming the fault.
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_msgs.msg import Float64

from etv_controller import strategies
from etv_controller.fallback import SAFE_VOLTAGE, SafeController
from etv_controller.monitor import Level2Monitor, MonitorConfig
from etv_controller.pdc import STRATEGIES, ControllerConfig
from etv_core import contract
from etv_design.synthesis import loop_gains
from etv_ros.diagnostics import ERROR, OK, WARN, Health
from etv_ros.loop import Input, TickLoop, declare_loop_params, loop_overrides
from etv_ros.node_gains import gains_from_node
from etv_ros.node_params import DataclassParams, Spec
from etv_ros.qos import topic_qos
from etv_ros.wire import publish_float

SPECS = {
    "strategy": Spec(f"control law: {' | '.join(STRATEGIES)}", read_only=True),
    "ki": Spec("integral gain of the T-S law [V/(rad s)]", 0.0, 1e6),
    "integral_zone": Spec(
        "|y_d - x_hat_1| below which the T-S law's integrator runs [rad]", 0.0, 3.2
    ),
    "friction_band": Spec(
        "T-S law: |y_d - x_hat_1| over which friction compensation at rest ramps in [rad], 0 = off",
        0.0,
        1.0,
    ),
    "reference_feedforward": Spec(
        "T-S law: feed the reference's velocity and acceleration forward (2-DOF)"
    ),
    "gain_rate": Spec(
        "T-S law: step per hold of the learned scale-down for a stronger motor, 0 = off", 0.0, 1.0
    ),
    "gain_deadband": Spec(
        "T-S law: distance of the learned scale-down from 1 that is ignored", 0.0, 1.0
    ),
    "hunt_cut": Spec(
        "T-S law: factor on the friction compensation per reversal of a plate hunting "
        "around its set point at a cycle's period (default 0.7), 1 = off; restored at "
        "each new set point (docs/CONTROL.md, Hunting guard)",
        0.01,
        1.0,
    ),
    "adapt": Spec(
        "T-S law: estimate the body's coefficients online and use them (body_estimate)",
        read_only=True,
    ),
    "eso_bandwidth": Spec(
        "T-S law: triple pole of the torque-error observer [1/s], 0 = off", 0.0, 2000.0, True
    ),
    "eso_zone": Spec(
        "T-S law: |y_d - x_hat_1| beyond which the observer's velocity is fed back [rad]",
        0.0,
        3.2,
    ),
    "eso_near": Spec(
        "T-S law: within eso_zone, the lesser of the NUIO's and the observer's velocity and "
        "the push the observer shows the body lacks (torque_deficit)"
    ),
    "v_supply": Spec("command saturation [V]", 0.1, 100.0),
    "fallback_ticks": Spec("consecutive rejected ticks before the safe 0 V command", 1, 1000000),
    "pid_omega": Spec("strategy pid: triple closed-loop pole [rad/s]", 1.0, 2000.0, read_only=True),
}
MONITOR_SPECS = {
    "enabled": Spec("level-2 monitor on (subscribes the two sensors)", read_only=True),
    "disagreement": Spec("sensor 1 vs mirrored sensor 2 threshold [rad]", 1e-6, 10.0, True),
    "disagreement_time": Spec("disagreement debounce [s]", 1e-6, 10.0, True),
    "jam_error": Spec("position error threshold of the jam check [rad]", 1e-6, 10.0, True),
    "jam_time": Spec("jam debounce [s]", 1e-6, 10.0, True),
    "runaway_error": Spec("position error threshold of the runaway check [rad]", 1e-6, 10.0, True),
    "runaway_speed": Spec("speed away from (or towards) the demand [rad/s]", 1e-6, 1e4, True),
    "runaway_time": Spec("runaway debounce [s]", 1e-6, 10.0, True),
}


class ControllerNode(Node):
    """The PDC law on the contract topics."""

    def __init__(
        self,
        *,
        context=None,
        lockstep: bool | None = None,
        rate_hz: float | None = None,
        parameter_overrides=None,
        name: str = "etv_controller",
    ):
        overrides = loop_overrides(lockstep, rate_hz) + list(parameter_overrides or [])
        super().__init__(name, context=context, parameter_overrides=overrides)
        lockstep, rate = declare_loop_params(self)
        self.period = 1.0 / rate
        gains = gains_from_node(self, loop_gains)
        self._params = DataclassParams(self, ControllerConfig(), SPECS, on_change=self._on_config)
        self.controller = strategies.make_controller(
            self._params.value, gains, self.get_parameter("params").value
        )
        self.safe = SafeController(self.controller, self._params.value.fallback_ticks)
        plate = gains.reduced_params()
        self.monitor = Level2Monitor(
            DataclassParams(self, MonitorConfig(), MONITOR_SPECS, prefix="monitor.").value,
            plate.theta_min,
            plate.theta_max,
        )
        self.declare_parameter(
            "input_timeout",
            0.05,
            ParameterDescriptor(
                description="realtime: an estimate older than this is invalid (observer gone) [s]",
                read_only=True,
            ),
        )
        self._input_timeout = self.get_parameter("input_timeout").value
        self._estimate_age = 0
        self._started = False  # realtime: a first finite estimate has arrived
        self._pub = self.create_publisher(Float64, contract.relative(contract.VOLTAGE), topic_qos())
        self._stage_pub = self.create_publisher(
            Float64, contract.relative(contract.POWER_STAGE), topic_qos()
        )
        self.health = Health(self, "etv_controller")
        extra = (
            [Input(contract.ANGLE)]
            if strategies.uses_measured_angle(self._params.value.strategy)
            else []
        )
        if self.monitor.config.enabled:
            extra += [
                Input(contract.SENSOR_1),
                Input(contract.SENSOR_2),
                Input(contract.POWER_STAGE_STATUS, default=contract.POWER_STAGE_DRIVE),
            ]
        self.loop = TickLoop(
            self,
            self._step,
            [
                Input(contract.ESTIMATE_ANGLE),
                Input(contract.ESTIMATE_VELOCITY),
                Input(contract.REFERENCE),
            ]
            + extra,
            self.period,
            lockstep,
        )
        self.health.watch(self.loop)

    def _on_config(self, config: ControllerConfig) -> None:
        self.controller.config = config
        self.safe.fallback_ticks = config.fallback_ticks

    def _step(self, tick: int, inputs) -> None:
        loop, safe = self.loop, self.safe
        x_hat = (inputs[contract.ESTIMATE_ANGLE], inputs[contract.ESTIMATE_VELOCITY])
        if not self._started and not loop.lockstep:
            self._started = math.isfinite(x_hat[0]) and math.isfinite(x_hat[1])
        if not self._started and not loop.lockstep:
            publish_float(self._stage_pub, contract.POWER_STAGE_OFF)  # no estimate yet
            publish_float(self._pub, 0.0)
            if self.health.level == OK:
                self.health.set(WARN, "waiting for the first estimate; power stage off")
            self.health.maybe_publish(tick)
            return
        if not loop.lockstep:
            self._estimate_age = (
                0 if loop.fresh[contract.ESTIMATE_ANGLE] else self._estimate_age + 1
            )
            if self._estimate_age * self.period > self._input_timeout:
                x_hat = (math.nan, math.nan)  # the observer is gone
                self.health.count("stale_estimate_ticks")
        before, was_fallback = safe.rejected, safe.fallback
        dt = self.period if tick > 0 else 0.0
        monitor, was_fault = self.monitor, self.monitor.fault
        # realtime: judge only ticks with new samples of both sensors, so the monitor's time
        # is the plant's (a starved plant process is not a jammed plate)
        if monitor.config.enabled and (
            loop.lockstep or (loop.fresh[contract.SENSOR_1] and loop.fresh[contract.SENSOR_2])
        ):
            monitor.update(
                dt,
                inputs[contract.SENSOR_1],
                inputs[contract.SENSOR_2],
                inputs[contract.REFERENCE],
                inputs[contract.POWER_STAGE_STATUS] == contract.POWER_STAGE_DRIVE,
            )
        u = safe.update(dt, x_hat, inputs.get(contract.ANGLE, 0.0), inputs[contract.REFERENCE])
        stage = contract.POWER_STAGE_OFF if monitor.fault else safe.power_stage
        if monitor.fault:
            u = SAFE_VOLTAGE
        publish_float(self._pub, u)  # first: the clock master and the plant wait for it
        publish_float(self._stage_pub, stage)
        c = self.health.counters
        c["rejected_inputs"] = safe.rejected
        c["fallbacks"] = safe.fallbacks
        c["fallback_ticks"] = safe.fallback_ticks_total
        c["recoveries"] = safe.recoveries
        c["monitor.fault"] = int(monitor.fault is not None)
        if monitor.fault:
            if not was_fault:
                self.health.set(
                    ERROR,
                    f"level-2 monitor: {monitor.fault} confirmed at tick {tick}; "
                    "power stage off until restart (limp-home)",
                )
                self.get_logger().error(self.health.message)
                self.health.publish()
        elif safe.fallback:
            if not was_fallback:
                timeout = self._estimate_age * self.period > self._input_timeout
                cause = (
                    f"communication timeout (no estimate for {self._estimate_age} ticks)"
                    if timeout
                    else f"no valid input for {safe.fallback_ticks} ticks"
                )
                self.health.set(
                    ERROR,
                    f"fallback at tick {tick}: {cause}, power stage off, 0 V (limp-home)",
                )
                self.get_logger().error(self.health.message)
                self.health.publish()
        elif was_fallback:
            self.health.set(WARN, f"recovered from the fallback at tick {tick}")
            self.get_logger().info(self.health.message)
            self.health.publish()
        elif safe.rejected != before:
            self.health.set(WARN, "non-finite or absurd inputs rejected; command held")
        elif self.health.level != OK and tick % 1000 == 0:
            self.health.set(OK, "ok")
        self.health.maybe_publish(tick)


def main(argv=None) -> int:
    """Run the controller node (``etv-controller --help``)."""
    from etv_ros.entry import node_main

    return node_main(
        "etv-controller",
        __doc__,
        ["gains_file", "params", *SPECS, *("monitor." + k for k in MONITOR_SPECS)]
        + ["lockstep", "rate_hz"],
        ControllerNode,
        argv,
    )
