"""``etv-observer``: the NUIO as a ROS 2 node.

Subscribes ``/etv/angle`` (this tick) and ``/etv/voltage`` (the command held
since the last tick), publishes ``/etv/estimate/angle`` and
``/etv/estimate/velocity`` once per tick. Gains come from ``gains_file``
(written by ``etv-design``); without one they are designed at start-up for the
parameter set ``params`` (logged). Non-finite inputs are rejected, counted and
reported on ``/diagnostics``; an angle outside the plate's travel counts as
non-finite, a command beyond the supply is clamped to it (counted).

Sensor-fault detection (:mod:`etv_observer.residual`, ``residual.*``
parameters): the residual of the measured angle against the a-priori
prediction, debounced by an up/down counter; once confirmed, the fault is
reported as ERROR on ``/diagnostics`` with the counters and the estimates are
published as NaN so the controller falls back to its safe command; it heals after
``residual.heal_ticks`` good ticks (WARN), and the ``residual.max_confirmations``-th
confirmation latches it until restart. ``/etv/power_stage`` (lag one tick, as the
command) tells it when the bridge is off (no current: the model sees the back-EMF
as the command) or braking
(0 V). In realtime a command older than ``command_timeout`` is taken as the
bridge off, which is what the plant's watchdog does. The commands pass the same
command authority as the plant's (:mod:`etv_ros.authority`), so the observer models
the commands the plant follows, not an intruder's. ``strategy`` (read-only) is
``nuio`` (default) or
``switched-uio``: the switched-system baseline's per-mode UIO, designed at
start-up for ``params``, on the same topics.
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_msgs.msg import Float64

from etv_core import contract
from etv_core.errors import ParameterError
from etv_design.synthesis import loop_gains
from etv_observer.command_lag import electrical_lag
from etv_observer.residual import MonitoredObserver, ResidualConfig
from etv_observer.strategies import OBSERVER_STRATEGIES, make_observer
from etv_ros.authority import CommandAuthority
from etv_ros.diagnostics import ERROR, OK, WARN, Health
from etv_ros.loop import Input, TickLoop, declare_loop_params, loop_overrides
from etv_ros.node_gains import gains_from_node
from etv_ros.node_params import DataclassParams, Spec
from etv_ros.qos import topic_qos
from etv_ros.wire import publish_float

RESIDUAL_SPECS = {
    "enabled": Spec("sensor-fault detection on the residual", read_only=True),
    "threshold": Spec("|y - predicted y| above which a tick is bad [rad]", 1e-6, 10.0, True),
    "limit": Spec("debounce counter value that confirms (latches) the fault", 1, 1000000, True),
    "increment": Spec("counter step per bad tick", 1, 1000000, True),
    "decrement": Spec("counter step per good tick", 0, 1000000, True),
    "range_margin": Spec(
        "angles beyond the plate's travel by more than this are invalid [rad]", 1e-6, 10.0, True
    ),
    "heal_ticks": Spec(
        "good ticks in a row that heal a confirmed fault, 0 = never", 0, 10**9, True
    ),
    "max_confirmations": Spec(
        "the confirmation that latches the fault until restart", 1, 1000000, True
    ),
    "bias_max": Spec(
        "largest velocity-estimate bias a model error may explain [rad/s], 0 = none",
        0.0,
        1e4,
        True,
    ),
    "bias_time": Spec("time constant of the residual's bias follower [s]", 1e-6, 100.0, True),
    "model_spread": Spec(
        "relative error of each model term the residual tolerates", 0.0, 10.0, True
    ),
    "supply_min": Spec(
        "lowest battery voltage the residual tolerates under a higher command [V]",
        0.0,
        100.0,
        True,
    ),
}


class ObserverNode(Node):
    """The NUIO on the contract topics."""

    def __init__(
        self,
        *,
        context=None,
        lockstep: bool | None = None,
        rate_hz: float | None = None,
        parameter_overrides=None,
        name: str = "etv_observer",
    ):
        overrides = loop_overrides(lockstep, rate_hz) + list(parameter_overrides or [])
        super().__init__(name, context=context, parameter_overrides=overrides)
        lockstep, rate = declare_loop_params(self)
        self.period = 1.0 / rate
        gains = gains_from_node(self, loop_gains)
        self.declare_parameter(
            "strategy",
            "nuio",
            ParameterDescriptor(
                description=f"observer: {' | '.join(OBSERVER_STRATEGIES)}", read_only=True
            ),
        )
        core = make_observer(
            self.get_parameter("strategy").value, gains, self.get_parameter("params").value
        )
        self.residual = DataclassParams(
            self, ResidualConfig(), RESIDUAL_SPECS, prefix="residual."
        ).value
        self.declare_parameter(
            "command_timeout",
            0.05,
            ParameterDescriptor(
                description="realtime: a voltage command older than this is taken as 0 V, as the "
                "plant's watchdog applies it [s]",
                read_only=True,
            ),
        )
        self._command_timeout = self.get_parameter("command_timeout").value
        self._command_age = 0
        plate = gains.reduced_params()
        self.declare_parameter(
            "v_supply",
            float(plate.v_supply),
            ParameterDescriptor(
                description="the supply as the ECU measures it (default: the design's): a "
                "command beyond it reaches the model clamped to it [V]",
                read_only=True,
            ),
        )
        v_supply = self.get_parameter("v_supply").value
        if (
            isinstance(v_supply, bool)
            or not isinstance(v_supply, (int, float))
            or not (0.0 < v_supply < math.inf)
        ):
            raise ParameterError(f"v_supply must be a finite number > 0, got {v_supply!r}")
        self.observer = MonitoredObserver(
            core,
            self.residual,
            (plate.theta_min, plate.theta_max),
            v_supply,
            -plate.a32,
            plate=plate,
            current_lag=electrical_lag(gains),
        )
        qos = topic_qos()
        self._angle = self.create_publisher(
            Float64, contract.relative(contract.ESTIMATE_ANGLE), qos
        )
        self._velocity = self.create_publisher(
            Float64, contract.relative(contract.ESTIMATE_VELOCITY), qos
        )
        self.health = Health(self, "etv_observer")
        self.declare_parameter(
            "power_stage_input",
            True,
            ParameterDescriptor(
                description="follow /etv/power_stage (lockstep: wait for it as for the "
                "command); false: the bridge is taken to drive the command",
                read_only=True,
            ),
        )
        # the plant's command authority, so that this node sees the commands the plant follows
        self.authority = {
            t: CommandAuthority(self, t) for t in (contract.VOLTAGE, contract.POWER_STAGE)
        }
        inputs = [
            Input(contract.ANGLE, lag=0),
            Input(contract.VOLTAGE, lag=1, gate=self.authority[contract.VOLTAGE].accept),
        ]
        if self.get_parameter("power_stage_input").value:
            inputs.append(
                Input(
                    contract.POWER_STAGE,
                    lag=1,
                    default=contract.POWER_STAGE_DRIVE,
                    gate=self.authority[contract.POWER_STAGE].accept,
                )
            )
        self.loop = TickLoop(self, self._step, inputs, self.period, lockstep)
        self.health.watch(self.loop)

    def _step(self, tick: int, inputs) -> None:
        loop, obs = self.loop, self.observer
        u = inputs[contract.VOLTAGE]
        stage = inputs.get(contract.POWER_STAGE, contract.POWER_STAGE_DRIVE)
        if stage == contract.POWER_STAGE_BRAKE:
            u = 0.0
        off = stage not in (contract.POWER_STAGE_DRIVE, contract.POWER_STAGE_BRAKE)
        samples = 1
        if not loop.lockstep:
            if loop.received[contract.ANGLE] == 0:  # no angle yet: no estimate (NaN)
                publish_float(self._angle, math.nan)
                publish_float(self._velocity, math.nan)
                self.health.maybe_publish(tick)
                return
            samples = loop.fresh[contract.ANGLE]
            self._command_age = 0 if loop.fresh[contract.VOLTAGE] else self._command_age + 1
            if self._command_age * self.period > self._command_timeout:
                off = True  # the plant's watchdog has opened the bridge by now
                self.health.count("command_timeout_ticks")
        before = obs.rejected
        was_latched = obs.latched
        x = obs.update(self.period if tick > 0 else 0.0, inputs[contract.ANGLE], u, samples, off)
        publish_float(self._angle, float(x[0]))
        publish_float(self._velocity, float(x[1]))
        m = obs.monitor
        c = self.health.counters
        c["rejected_inputs"] = obs.rejected
        c["clamped_commands"] = obs.clamped
        c["sensor_fault"] = int(m.latched)
        c["residual.confirmations"] = m.confirmations
        c["residual.heals"] = m.heals
        c["residual.permanent"] = int(m.permanent)
        c["residual.counter"] = m.counter
        c["residual.bad_ticks"] = m.bad_ticks
        c["residual.non_finite"] = m.non_finite
        c["residual.out_of_range"] = m.out_of_range
        c["residual.missing"] = m.missing
        c["residual.irregular"] = obs.irregular
        c["residual.max_abs"] = round(m.max_abs_residual, 6)
        if m.latched:
            if not was_latched:
                self.health.set(
                    ERROR,
                    f"sensor fault confirmed at tick {tick}: debounce counter "
                    f"at {m.config.limit} ({m.bad_ticks} bad ticks: residual "
                    f"beyond {m.config.threshold:g} rad, {m.non_finite} "
                    f"non-finite, {m.out_of_range} out-of-range angles); "
                    + (
                        "latched until restart (confirmation "
                        f"{m.confirmations} of {m.config.max_confirmations})"
                        if m.permanent
                        else f"estimates withheld (NaN) until {m.config.heal_ticks} good ticks"
                    ),
                )
                self.get_logger().error(self.health.message)
                self.health.publish()
        elif was_latched:
            self.health.set(
                WARN,
                f"sensor fault healed at tick {tick} after {m.config.heal_ticks} good ticks "
                f"(confirmation {m.confirmations} of {m.config.max_confirmations})",
            )
            self.get_logger().warning(self.health.message)
            self.health.publish()
        elif obs.rejected != before:
            self.health.set(WARN, "non-finite or out-of-range inputs rejected; estimate held")
        elif self.health.level != OK and tick % 1000 == 0:
            self.health.set(OK, "ok")
        self.health.maybe_publish(tick)


def main(argv=None) -> int:
    """Run the observer node (``etv-observer --help``)."""
    from etv_ros.entry import node_main

    return node_main(
        "etv-observer",
        __doc__,
        [
            "gains_file",
            "params",
            "strategy",
            *("residual." + k for k in RESIDUAL_SPECS),
            "power_stage_input",
            "lockstep",
            "rate_hz",
        ],
        ObserverNode,
        argv,
    )
