"""Which control law a strategy name means, for the node and the no-ROS closed loop.

``tracking`` and ``paper`` are the T-S PDC laws (:mod:`etv_controller.pdc`, on the
observer's estimate); ``switched-uio`` is the switched-system baseline
(:mod:`etv_controller.switched`, on the estimate of the switched UIO, which the
observer node runs with its own ``strategy: switched-uio``); ``pid`` is the
industry baseline (:mod:`etv_controller.pid`, on the measured angle only).
The baselines design at construction from the parameter set (fast, cached).
"""

from __future__ import annotations

from etv_controller.pdc import PDC_STRATEGIES, ControllerConfig, PDCController
from etv_controller.pid import PIDController

MEASURED_ANGLE = ("pid",)
"""Strategies that read ``/etv/angle`` instead of the estimate."""
OBSERVER_FOR = {"tracking": "nuio", "paper": "nuio", "switched-uio": "switched-uio", "pid": "nuio"}
"""The observer each strategy is meant to run with (the NUIO for ``pid``: recorded, unused)."""
CLI_NAMES = {"ts-pdc": "tracking", "switched-uio": "switched-uio", "pid": "pid"}
"""``etv-run --controller`` names -> controller ``strategy``."""


def uses_measured_angle(strategy: str) -> bool:
    return strategy in MEASURED_ANGLE


def make_controller(config: ControllerConfig, gains=None, params="dv-e5"):
    """The controller core for ``config.strategy``; ``gains`` (T-S) are needed by the PDC laws,
    ``params`` (a parameter set or its name) by the baselines."""
    if config.strategy in PDC_STRATEGIES:
        return PDCController(gains, config)
    if config.strategy == "switched-uio":
        from etv_controller.switched import SwitchedController
        from etv_design.switched_design import design_switched

        return SwitchedController(design_switched(params), config)
    from etv_design.pid_design import design_pid

    return PIDController(design_pid(params, config.pid_omega), config)


def step(controller, dt: float, x_hat, y: float, y_d: float) -> float:
    """One tick of any controller core: the PID gets the measured angle, the others ``x_hat``."""
    if isinstance(controller, PIDController):
        return controller.update(dt, y, y_d)
    return controller.update(dt, x_hat, y_d)
