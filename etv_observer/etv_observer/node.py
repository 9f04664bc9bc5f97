"""``etv-observer``: the NUIO as a ROS 2 node.

Subscribes ``/etv/angle`` (this tick) and ``/etv/voltage`` (the command held
since the last tick), publishes ``/etv/estimate/angle`` and
``/etv/estimate/velocity`` once per tick. Gains come from ``gains_file``
(written by ``etv-design``); without one they are designed at start-up for the
parameter set ``params`` (logged). Non-finite inputs are rejected, counted and
reported on ``/diagnostics``. ``strategy`` (read-only) is ``nuio`` (default) or
``switched-uio``: the switched-system baseline's per-mode UIO, designed at
start-up for ``params``, on the same topics.
"""
from __future__ import annotations

import sys

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_msgs.msg import Float64

from ros_ws import contract
from ros_ws.diagnostics import OK, WARN, Health
from ros_ws.gains import load_gains, loop_gains
from ros_ws.loop import Input, TickLoop, declare_loop_params, loop_overrides

from .strategies import OBSERVER_STRATEGIES, make_observer


def gains_from_node(node):
    """Load ``gains_file`` or design for ``params`` at start-up (shared with the controller)."""
    node.declare_parameter("gains_file", "", ParameterDescriptor(
        description="gains file written by etv-design; empty: design at start-up",
        read_only=True))
    node.declare_parameter("params", "dv-e5", ParameterDescriptor(
        description="parameter set to design for when no gains_file is given", read_only=True))
    path = node.get_parameter("gains_file").value
    if path:
        return load_gains(path)
    params = node.get_parameter("params").value
    gains = loop_gains(params)
    node.get_logger().info(f"no gains_file: designed gains for '{params}' at start-up "
                           f"(K = {gains.K[0, 0].round(3).tolist()})")
    return gains


class ObserverNode(Node):
    """The NUIO on the contract topics."""

    def __init__(self, *, context=None, lockstep: bool | None = None,
                 rate_hz: float | None = None, parameter_overrides=None,
                 name: str = "etv_observer"):
        overrides = loop_overrides(lockstep, rate_hz) + list(parameter_overrides or [])
        super().__init__(name, context=context, parameter_overrides=overrides)
        lockstep, rate = declare_loop_params(self)
        self.period = 1.0 / rate
        gains = gains_from_node(self)
        self.declare_parameter("strategy", "nuio", ParameterDescriptor(
            description=f"observer: {' | '.join(OBSERVER_STRATEGIES)}", read_only=True))
        self.observer = make_observer(self.get_parameter("strategy").value, gains,
                                      self.get_parameter("params").value)
        qos = contract.topic_qos()
        self._angle = self.create_publisher(Float64, contract.ESTIMATE_ANGLE, qos)
        self._velocity = self.create_publisher(Float64, contract.ESTIMATE_VELOCITY, qos)
        self.health = Health(self, "etv_observer")
        self.loop = TickLoop(self, self._step, [Input(contract.ANGLE, lag=0),
                                                Input(contract.VOLTAGE, lag=1)],
                             self.period, lockstep)

    def _step(self, tick: int, inputs) -> None:
        before = self.observer.rejected
        x = self.observer.update(self.period if tick > 0 else 0.0, inputs[contract.ANGLE],
                                 inputs[contract.VOLTAGE])
        self._angle.publish(Float64(data=float(x[0])))
        self._velocity.publish(Float64(data=float(x[1])))
        if self.observer.rejected != before:
            self.health.count("rejected_inputs")
            self.health.set(WARN, "non-finite inputs rejected; estimate held")
        elif self.health.level != OK and tick % 1000 == 0:
            self.health.set(OK, "ok")
        self.health.maybe_publish(tick)


def main(argv=None) -> int:
    """Run the observer node (``etv-observer --help``)."""
    import argparse

    from ros_ws.entry import run_node
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(
        prog="etv-observer", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="parameters: gains_file, params, strategy, lockstep, rate_hz "
               "(--ros-args -p NAME:=VALUE or --params-file FILE)")
    parser.parse_args([a for a in argv[1:] if a in ("-h", "--help")])
    return run_node(lambda _rest: ObserverNode(), argv)
