"""ROS 2 node ``etv_reference``: publishes y_d on ``/etv/reference`` once per tick.

A thin wrapper of :class:`etv_reference.profiles.Reference`: parameters are the
fields of :class:`ReferenceConfig` (plus ``rate_hz`` and ``lockstep``), the loop
is :class:`etv_ros.loop.TickLoop`, and every clamped request is counted on
``/diagnostics`` (counter ``clamped``, level WARN once it happened).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

from rclpy.exceptions import ParameterException
from rclpy.node import Node
from std_msgs.msg import Float64

from etv_core import contract
from etv_core.errors import ParameterError
from etv_reference.profiles import KINDS, Reference, ReferenceConfig
from etv_ros.diagnostics import WARN, Health
from etv_ros.entry import run_node
from etv_ros.loop import TickLoop, declare_loop_params, loop_overrides
from etv_ros.node_params import DataclassParams, Spec
from etv_ros.qos import topic_qos
from etv_ros.wire import publish_float

NODE_NAME = "etv_reference"
_ANGLE = (-math.pi, math.pi)

SPECS = {
    "kind": Spec(f"signal: {' | '.join(KINDS)}", read_only=True),
    "amplitude": Spec("high level minus low level (pwm, sine, step, ramp) [rad]", *_ANGLE),
    "offset": Spec("low level; the value at t = 0 for sine, step and ramp [rad]", *_ANGLE),
    "frequency": Spec("pwm and sine frequency [Hz]", 0.0, 100.0),
    "duty": Spec("pwm fraction of the period spent high, starting at t = 0 [-]", 0.0, 1.0),
    "phase": Spec("pwm and sine phase advance [rad]", -2.0 * math.pi, 2.0 * math.pi),
    "start_time": Spec("step and ramp start time [s]", 0.0, 1.0e6),
    "rate": Spec("ramp slope magnitude [rad/s]", 0.0, 100.0),
    "csv_path": Spec(
        "csv profile file: lines time,angle [s, rad], optional header", read_only=True
    ),
    "angle_min": Spec("lower clamp of every output [rad]", *_ANGLE),
    "angle_max": Spec("upper clamp of every output [rad]", *_ANGLE),
}


class ReferenceNode(Node):
    """Publishes the clamped reference on ``contract.REFERENCE`` each tick."""

    def __init__(
        self,
        config: ReferenceConfig | None = None,
        *,
        context=None,
        lockstep: bool | None = None,
        rate_hz: float | None = None,
        parameter_overrides=None,
    ):
        overrides = loop_overrides(lockstep, rate_hz) + list(parameter_overrides or [])
        super().__init__(NODE_NAME, context=context, parameter_overrides=overrides)
        try:
            lockstep, rate_hz = declare_loop_params(self)
            self._params = DataclassParams(
                self, config or ReferenceConfig(), SPECS, on_change=self._on_config
            )
        except ParameterException as exc:
            raise ParameterError(str(exc)) from exc
        self._reference = Reference(self._params.value)
        self._pub = self.create_publisher(
            Float64, contract.relative(contract.REFERENCE), topic_qos()
        )
        self._health = Health(self, hardware_id=NODE_NAME, rate_ticks=round(rate_hz))
        self._health.count("clamped", 0)
        self._loop = TickLoop(self, self._step, [], 1.0 / rate_hz, lockstep)
        self._health.watch(self._loop)  # its reports carry the loop's timing, sent after a tick
        c = self._params.value
        self.get_logger().info(
            f"reference {c.kind} at {rate_hz:g} Hz ({'lockstep' if lockstep else 'realtime'}),"
            f" clamped to [{c.angle_min:g}, {c.angle_max:g}] rad"
        )

    @property
    def config(self) -> ReferenceConfig:
        return self._params.value

    def _on_config(self, config: ReferenceConfig) -> None:
        self._reference = Reference(config, profile=self._reference.profile)

    def _step(self, tick: int, _inputs) -> None:
        angle, clamped = self._reference.value(tick * self._loop.period)
        publish_float(self._pub, angle)
        if clamped:
            self._health.count("clamped")
            if self._health.level != WARN:
                c = self.config
                self._health.set(
                    WARN, f"requests outside [{c.angle_min:g}, {c.angle_max:g}] rad were clamped"
                )
                self._health.publish()
                return
        self._health.maybe_publish(tick)


def _help_text() -> str:
    defaults = dataclasses.asdict(ReferenceConfig())
    lines = [
        f"  {'rate_hz':11} loop rate [Hz] (default {contract.LOOP_RATE_HZ:g})",
        f"  {'lockstep':11} tick on /clock (simulated time) instead of a wall timer"
        " (default False)",
    ]
    lines += [
        f"  {name:11} {spec.description} (default {defaults[name]!r})"
        for name, spec in SPECS.items()
    ]
    return "\n".join(
        ["parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):"]
        + lines
        + ["", "example: etv-reference --ros-args -p kind:=sine -p frequency:=0.5"]
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``etv-reference``."""
    from rclpy.utilities import remove_ros_args

    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(
        prog="etv-reference",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Publish the throttle reference y_d on "
        + contract.REFERENCE
        + ", clamped to [angle_min, angle_max]; clamped requests are counted on "
        + contract.DIAGNOSTICS
        + ".",
        epilog=_help_text(),
    )
    parser.add_argument("--lockstep", action="store_true", help="same as -p lockstep:=true")
    opts = parser.parse_args(remove_ros_args(argv)[1:])
    return run_node(lambda _args: ReferenceNode(lockstep=True if opts.lockstep else None), argv)


if __name__ == "__main__":
    sys.exit(main())
