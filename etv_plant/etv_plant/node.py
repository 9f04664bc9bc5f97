"""``etv-plant``: the throttle-body plant as a ROS 2 node.

Subscribes ``/etv/voltage``, steps the plant core once per tick and publishes
``/etv/angle`` (sensor model applied) and the ``/etv/truth/*`` topics. A
non-finite command is rejected (the last valid one is held) and counted. The
command reaches the motor through the power stage (:mod:`etv_plant.power_stage`):
``/etv/power_stage`` (the controller's request, lag one tick as the command)
selects drive, brake or off; no command for longer than ``watchdog_timeout``
switches the bridge off, so the spring alone returns the plate to limp-home.
Command authority (:mod:`etv_ros.authority`): both topics are followed from one
publisher only (the first, or the node ``command_source`` names), told from any
other by its messages' sequence numbers; another publisher's messages are
rejected and counted (``rejected_foreign_commands``) and the plant reports ERROR
naming the intruder (if the two streams cannot be told apart, nothing is followed
and the watchdog opens the bridge). A command beyond the
supply is clamped by the bridge
and counted. Faults (``fault.*``, :mod:`etv_plant.faults`: stuck sensor,
offset, noise burst, dropout as NaN angles, actuator loss) are injected at
their times and counted on ``/diagnostics`` (``injected.*``). Physical,
disturbance, sensor and fault values are read-only parameters: set them with
``-p NAME:=VALUE`` or ``--params-file FILE`` (a ROS params file,
``/**: {ros__parameters: {Kt: 0.0231}}``). The parameter sets themselves (``dv-e5``,
``paper-table1``) ship in ``etv_core/params/`` (``share/etv_core/params/`` in a colcon
install).
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64

from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_plant.faults import FaultInjector, Faults
from etv_plant.plant import Disturbances, Sensor, ThrottlePlant
from etv_plant.power_stage import CODE_OF, DRIVE, OFF, state_of
from etv_plant.sensors import SecondSensor, SecondSensorReader
from etv_ros.authority import CommandAuthority
from etv_ros.diagnostics import ERROR, OK, WARN, Health
from etv_ros.loop import Input, TickLoop, declare_loop_params, loop_overrides
from etv_ros.node_params import DataclassParams, Spec
from etv_ros.qos import topic_qos
from etv_ros.wire import publish_float

PHYSICAL_SPECS = {
    "J": Spec("plate-side inertia [kg m^2]", 1e-6, 1.0, True),
    "B": Spec("viscous damping [N m s/rad]", 0.0, 10.0, True),
    "Kt": Spec("torque constant, plate side [N m/A]", 1e-4, 100.0, True),
    "Kv": Spec("back-EMF constant, plate side [V s/rad]", 1e-4, 100.0, True),
    "R": Spec("armature resistance [ohm]", 1e-3, 1e3, True),
    "L": Spec("armature inductance [H]", 1e-6, 1.0, True),
    "m1": Spec("limp-home spring gain [N m/rad]", 0.0, 100.0, True),
    "D": Spec("limp-home spring preload [N m]", 0.0, 100.0, True),
    "Fs": Spec("Coulomb friction [N m]", 0.0, 100.0, True),
    "theta0": Spec("limp-home angle [rad]", -3.2, 3.2, True),
    "theta_min": Spec("lower hard stop [rad]", -3.2, 3.2, True),
    "theta_max": Spec("upper hard stop [rad]", -3.2, 3.2, True),
    "v_supply": Spec("supply voltage, |u| <= v_supply [V]", 0.1, 100.0, True),
    "gear_ratio": Spec("motor/plate speed ratio (motor-side figures only)", 1.0, 1000.0, True),
}
DISTURBANCE_SPECS = {
    "d_std": Spec("std of the white Gaussian unknown input d(t), held per tick", 0.0, 1e6, True),
    "d_direction": Spec("direction D of d(t) in (angle, velocity) coordinates", read_only=True),
    "seed": Spec("seed of d(t)", read_only=True),
    "step_time": Spec("time of the step perturbation [s]", 0.0, 1e6, True),
    "step_amplitude": Spec(
        "step perturbation, 0 = off: knock impulse [N m s], unknown-input step in d, "
        "or teleport displacement [rad]",
        -1e6,
        1e6,
        True,
    ),
    "step_kind": Spec(
        "step perturbation kind: knock, unknown-input or teleport (required with an amplitude)",
        read_only=True,
    ),
    "step_width": Spec("duration of the knock's torque pulse [s]", 1e-6, 10.0, True),
    "load_torque": Spec("airflow torque on the plate, positive opening [N m]", -100.0, 100.0, True),
    "load_time": Spec("time the load torque starts [s]", 0.0, 1e6, True),
}
SENSOR_SPECS = {
    "noise_std": Spec("angle sensor noise std [rad]", 0.0, 1.0, True),
    "resolution": Spec("angle sensor resolution [rad], 0 = ideal", 0.0, 1.0, True),
    "seed": Spec("seed of the sensor noise", read_only=True),
}

SENSOR2_SPECS = {
    "noise_std": Spec("sensor 2 noise std [rad]", 0.0, 1.0, True),
    "resolution": Spec("sensor 2 resolution [rad], 0 = ideal", 0.0, 1.0, True),
    "offset": Spec("sensor 2 offset [rad]", -1.0, 1.0, True),
    "seed": Spec("seed of the sensor 2 noise", read_only=True),
}

FAULT_SPECS = {
    "sensor_stuck_time": Spec(
        "angle sensor stuck from this time on [s], < 0 = off", read_only=True
    ),
    "sensor_offset_time": Spec(
        "angle sensor offset from this time on [s], < 0 = off", read_only=True
    ),
    "sensor_offset_value": Spec("angle sensor offset [rad]", read_only=True),
    "noise_burst_time": Spec("start of an angle noise burst [s], < 0 = off", read_only=True),
    "noise_burst_duration": Spec("noise burst duration [s]", read_only=True),
    "noise_burst_std": Spec("noise burst std [rad]", read_only=True),
    "dropout_time": Spec("start of a sensor dropout (NaN angles) [s], < 0 = off", read_only=True),
    "dropout_duration": Spec("dropout duration [s]", read_only=True),
    "actuator_loss_time": Spec(
        "start of an actuator loss (0 V applied) [s], < 0 = off", read_only=True
    ),
    "actuator_loss_duration": Spec("actuator loss duration [s]", read_only=True),
    "sensor2_offset_time": Spec("sensor 2 offset from this time on [s], < 0 = off", read_only=True),
    "sensor2_offset_value": Spec("sensor 2 offset [rad]", read_only=True),
    "drive_short_time": Spec(
        "start of a shorted driver (fixed voltage applied) [s], < 0 = off", read_only=True
    ),
    "drive_short_duration": Spec("shorted driver duration [s]", read_only=True),
    "drive_short_value": Spec("voltage the shorted driver applies [V]", read_only=True),
    "seed": Spec("seed of the noise burst", read_only=True),
}


class PlantNode(Node):
    """The simulated throttle body on the contract topics."""

    def __init__(
        self,
        params: PhysicalParams | None = None,
        disturbances: Disturbances | None = None,
        sensor: Sensor | None = None,
        faults: Faults | None = None,
        *,
        context=None,
        lockstep: bool | None = None,
        rate_hz: float | None = None,
        theta_init: float | None = None,
        watchdog_timeout: float = 0.05,
        parameter_overrides=None,
        name: str = "etv_plant",
    ):
        overrides = loop_overrides(lockstep, rate_hz) + list(parameter_overrides or [])
        super().__init__(
            name,
            context=context,
            parameter_overrides=overrides,
            automatically_declare_parameters_from_overrides=False,
        )
        lockstep, rate = declare_loop_params(self)
        self.physical = DataclassParams(self, params or PhysicalParams(), PHYSICAL_SPECS).value
        self.disturbances = DataclassParams(
            self, disturbances or Disturbances(), DISTURBANCE_SPECS, prefix="disturbance."
        ).value
        self.sensor = DataclassParams(
            self, sensor or Sensor(), SENSOR_SPECS, prefix="sensor."
        ).value
        self.sensor2 = DataclassParams(self, SecondSensor(), SENSOR2_SPECS, prefix="sensor2.").value
        self._sensor2 = SecondSensorReader(
            self.sensor2, self.physical.theta_min, self.physical.theta_max
        )
        self.faults = DataclassParams(self, faults or Faults(), FAULT_SPECS, prefix="fault.").value
        self.injector = FaultInjector(self.faults)
        self.declare_parameter(
            "watchdog_timeout",
            float(watchdog_timeout),
            ParameterDescriptor(
                description="without a voltage command for this long the power stage goes off [s]",
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0, step=0.0)],
            ),
        )
        self._watchdog_timeout = self.get_parameter("watchdog_timeout").value
        self.add_on_set_parameters_callback(self._on_watchdog_set)
        theta = self.physical.theta0 if theta_init is None else float(theta_init)
        self.declare_parameter(
            "theta_init",
            theta,
            ParameterDescriptor(
                description="plate angle at start [rad] (default: the limp-home angle theta0)",
                read_only=True,
            ),
        )
        self.plant = ThrottlePlant(
            self.physical,
            self.disturbances,
            self.sensor,
            theta_init=self.get_parameter("theta_init").value,
        )
        self.period = 1.0 / rate
        qos = topic_qos()
        # what the observer and the controller wait for first, the truth (the bag's) last:
        # with the nodes in other processes each send delays the next one by 20-60 us
        waited = (contract.ANGLE, contract.SENSOR_1, contract.SENSOR_2, contract.POWER_STAGE_STATUS)
        self._waited_pubs = [
            self.create_publisher(Float64, contract.relative(t), qos) for t in waited
        ]
        self._truth_pubs = [
            self.create_publisher(Float64, contract.relative(t), qos) for t in contract.TRUTH_TOPICS
        ]
        self._truth: tuple = ()  # this tick's, for _send_truth
        self.health = Health(self, "etv_plant")
        self._command = 0.0
        self._commanded = False  # a finite command has arrived
        self._watchdog = False
        self._silent_ticks = 0
        self.declare_parameter(
            "wait_for_command",
            True,
            ParameterDescriptor(
                description="lockstep only: each tick waits for the controller's command of the "
                "previous tick (false: run without a controller)",
                read_only=True,
            ),
        )
        required = self.get_parameter("wait_for_command").value
        self.declare_parameter(
            "power_stage_input",
            True,
            ParameterDescriptor(
                description="follow the controller's /etv/power_stage request (lockstep: "
                "wait for it as for the command); false: drive unless the watchdog trips",
                read_only=True,
            ),
        )
        self.declare_parameter(
            "command_source",
            "",
            ParameterDescriptor(
                description="the one node (/namespace/name) whose commands are accepted; "
                "empty: the first publisher",
                read_only=True,
            ),
        )
        source = self.get_parameter("command_source").value
        self.authority = {
            t: CommandAuthority(self, t, source)  # the name the input subscribes
            for t in (contract.VOLTAGE, contract.POWER_STAGE)
        }
        self._intruders_reported = 0
        inputs = [
            Input(
                contract.VOLTAGE,
                lag=1,
                required=required,
                gate=self.authority[contract.VOLTAGE].accept,
            )
        ]
        if self.get_parameter("power_stage_input").value:
            inputs.append(
                Input(
                    contract.POWER_STAGE,
                    lag=1,
                    default=contract.POWER_STAGE_DRIVE,
                    required=required,
                    gate=self.authority[contract.POWER_STAGE].accept,
                )
            )
        self._requested = DRIVE
        self.loop = TickLoop(self, self._step, inputs, self.period, lockstep)
        self.health.watch(self.loop)

    def _on_watchdog_set(self, params) -> SetParametersResult:
        """Keep the 1 kHz step from reading the parameter every tick."""
        for p in params:
            if p.name == "watchdog_timeout":
                self._watchdog_timeout = float(p.value)
        return SetParametersResult(successful=True)

    def _step(self, tick: int, inputs) -> None:
        if self.loop.fresh[contract.VOLTAGE]:  # new since the last tick (lockstep: by index)
            self._silent_ticks = 0
            u = inputs[contract.VOLTAGE]
            if u is None:
                pass  # lockstep without a controller: nothing to apply
            elif math.isfinite(u):
                self._command, self._commanded = u, True
                if abs(u) > self.physical.v_supply:
                    self.health.count("clamped_commands")  # the bridge saturates it
            else:
                self.health.count("rejected_commands")
        else:
            self._silent_ticks += 1
        code = inputs.get(contract.POWER_STAGE)
        if code is not None:
            self._requested = state_of(code) or OFF  # an unknown request: the safe state
            if state_of(code) is None:
                self.health.count("rejected_power_stage_requests")
        timeout = self._watchdog_timeout
        watchdog = self._silent_ticks * self.period > timeout
        if watchdog:
            self.health.count("watchdog_ticks")
            if self._commanded and not self._watchdog:  # not before the first command
                self.health.count("watchdog_trips")
        self._watchdog = watchdog
        stage = OFF if watchdog else self._requested
        self.plant.power_stage.set(stage)
        if stage != DRIVE:
            self.health.count(f"power_stage_{stage}_ticks")
        u = self._command
        if tick > 0:
            u = self.injector.voltage((tick - 1) * self.period, u)
        self.plant.step(self.period if tick > 0 else 0.0, u)
        out = self.plant.sample()
        y = self.injector.measure(tick * self.period, out.angle_measured)
        y2 = self.injector.measure2(tick * self.period, self._sensor2.read(out.theta))
        if self.faults.any:
            for name, n in self.injector.ticks.items():
                if n:
                    self.health.counters["injected." + name] = n
        waited = (y, y, y2, CODE_OF[stage])  # angle, both sensors, power-stage status
        for pub, value in zip(self._waited_pubs, waited):
            publish_float(pub, value)
        # the truth only the recorder reads: sent once the tick is over (in realtime outside
        # its timed step; a send waking a reader process took up to a millisecond)
        self._truth = (out.theta, out.omega, out.current, out.voltage_applied, out.disturbance)
        self.loop.after_tick(self._send_truth)
        foreign = sum(a.rejected for a in self.authority.values())
        if foreign:
            self.health.counters["rejected_foreign_commands"] = foreign
        if foreign and any(not a.following and a.intruders for a in self.authority.values()):
            self._report_intruders(foreign)
        elif watchdog:
            self.health.set(ERROR, "watchdog: no voltage command, power stage off")
        elif foreign:
            self._report_intruders(foreign)
        elif self.health.counters.get("rejected_commands"):
            self.health.set(WARN, "non-finite voltage commands rejected")
        else:
            self.health.set(OK, "ok")
        self.health.maybe_publish(tick)

    def _send_truth(self) -> None:
        for pub, value in zip(self._truth_pubs, self._truth):
            publish_float(pub, value)

    def _report_intruders(self, foreign: int) -> None:
        a = self.authority[contract.VOLTAGE]
        intruders = sorted({n for x in self.authority.values() for n in x.intruders})
        self.health.set(
            ERROR,
            f"command authority: {foreign} commands from another publisher rejected "
            f"(intruders: {', '.join(intruders) or 'none'}); following only "
            f"{a.owner or 'nobody (two publishers before the first command)'}"
            + ("" if a.following else ", not now: its commands cannot be told apart"),
        )
        if len(intruders) > self._intruders_reported:
            self._intruders_reported = len(intruders)
            self.get_logger().error(self.health.message)
            self.health.publish()


def main(argv=None) -> int:
    """Run the plant node (``etv-plant --help`` for options)."""
    from etv_ros.entry import node_main

    return node_main(
        "etv-plant",
        __doc__,
        list(PHYSICAL_SPECS)
        + ["disturbance." + k for k in DISTURBANCE_SPECS]
        + ["sensor." + k for k in SENSOR_SPECS]
        + ["sensor2." + k for k in SENSOR2_SPECS]
        + ["fault." + k for k in FAULT_SPECS]
        + [
            "watchdog_timeout",
            "theta_init",
            "wait_for_command",
            "power_stage_input",
            "command_source",
            "lockstep",
            "rate_hz",
        ],
        PlantNode,
        argv,
    )
