"""``etv-controller``: the T-S fuzzy PDC controller as a ROS 2 node.

Subscribes ``/etv/estimate/angle``, ``/etv/estimate/velocity`` and
``/etv/reference`` (this tick), publishes ``/etv/voltage`` once per tick,
saturated at the supply. ``strategy`` is ``tracking`` (default) or ``paper``
(the paper's law (20), to see that it does not track), or a baseline:
``switched-uio`` (per-mode state feedback on the switched UIO's estimate; run the
observer with ``strategy:=switched-uio``) or ``pid`` (which also subscribes
``/etv/angle`` and uses only it). Gains come from ``gains_file`` or are designed
at start-up for ``params`` (logged); the baselines design for ``params``.
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from std_msgs.msg import Float64

from etv_observer.node import gains_from_node
from ros_ws import contract
from ros_ws.diagnostics import OK, WARN, Health
from ros_ws.loop import Input, TickLoop, declare_loop_params, loop_overrides
from ros_ws.node_params import DataclassParams, Spec

from . import strategies
from .pdc import STRATEGIES, ControllerConfig

SPECS = {
    "strategy": Spec(f"control law: {' | '.join(STRATEGIES)}", read_only=True),
    "ki": Spec("integral gain [V/(rad s)]", 0.0, 1e6),
    "integral_zone": Spec("|y_d - x_hat_1| below which the integrator runs [rad]", 0.0, 3.2),
    "v_supply": Spec("command saturation [V]", 0.1, 100.0),
}


class ControllerNode(Node):
    """The PDC law on the contract topics."""

    def __init__(self, *, context=None, lockstep: bool | None = None,
                 rate_hz: float | None = None, parameter_overrides=None,
                 name: str = "etv_controller"):
        overrides = loop_overrides(lockstep, rate_hz) + list(parameter_overrides or [])
        super().__init__(name, context=context, parameter_overrides=overrides)
        lockstep, rate = declare_loop_params(self)
        self.period = 1.0 / rate
        gains = gains_from_node(self)
        self._params = DataclassParams(self, ControllerConfig(), SPECS,
                                       on_change=self._on_config)
        self.controller = strategies.make_controller(self._params.value, gains,
                                                     self.get_parameter("params").value)
        self._pub = self.create_publisher(Float64, contract.VOLTAGE, contract.topic_qos())
        self.health = Health(self, "etv_controller")
        extra = ([Input(contract.ANGLE)]
                 if strategies.uses_measured_angle(self._params.value.strategy) else [])
        self.loop = TickLoop(self, self._step, [Input(contract.ESTIMATE_ANGLE),
                                                Input(contract.ESTIMATE_VELOCITY),
                                                Input(contract.REFERENCE)] + extra,
                             self.period, lockstep)

    def _on_config(self, config: ControllerConfig) -> None:
        self.controller.config = config

    def _step(self, tick: int, inputs) -> None:
        before = self.controller.rejected
        u = strategies.step(self.controller, self.period if tick > 0 else 0.0,
                            (inputs[contract.ESTIMATE_ANGLE], inputs[contract.ESTIMATE_VELOCITY]),
                            inputs.get(contract.ANGLE, 0.0), inputs[contract.REFERENCE])
        self._pub.publish(Float64(data=u))
        if self.controller.rejected != before:
            self.health.count("rejected_inputs")
            self.health.set(WARN, "non-finite inputs rejected; command held")
        elif self.health.level != OK and tick % 1000 == 0:
            self.health.set(OK, "ok")
        self.health.maybe_publish(tick)


def main(argv=None) -> int:
    """Run the controller node (``etv-controller --help``)."""
    import argparse

    from ros_ws.entry import run_node
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(
        prog="etv-controller", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="parameters: gains_file, params, " + ", ".join(SPECS) + ", lockstep, rate_hz "
               "(--ros-args -p NAME:=VALUE or --params-file FILE)")
    parser.parse_args([a for a in argv[1:] if a in ("-h", "--help")])
    return run_node(lambda _rest: ControllerNode(), argv)
