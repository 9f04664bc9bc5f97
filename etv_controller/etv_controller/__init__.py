"""Controllers: T-S PDC tracking law, switched and PID cores, fallback, controller node.

Modules:

* ``body_estimate``: Online estimate of the body's velocity-equation coefficients and
  limp-home angle.
* ``braking``: The tracking law's braking point outside the certified box: no later than the
  body's own.
* ``fallback``: The controller's safety layer: input plausibility and the fallback to a safe
  command.
* ``monitor``: Level-2 function monitoring, as the E-Gas concept has it (pure core, no ROS).
* ``node``: etv-controller: the T-S fuzzy PDC controller as a ROS 2 node.
* ``pdc``: The PDC controller core: update(dt, x_hat, y_d) -> u.
* ``pid``: The PID baseline's discrete core (design: etv_design.pid_design).
* ``reference_ff``: The reference's velocity and acceleration, from its samples, for the 2-DOF
  tracking law.
* ``static_gain``: The tracking law's scale-down for a motor stronger than modelled, learned at
  holds.
* ``strategies``: Which control law a strategy name means, for the node and the no-ROS closed loop.
* ``switched``: The switched-system baseline's per-mode state feedback plus integrator.
* ``velocity_bias``: The NUIO's velocity error predicted from a model error, for the tracking
  law.
* ``torque_observer``: An extended-state observer of the plate with the lumped torque error as
  its third state.
"""

__all__ = [
    "body_estimate",
    "braking",
    "fallback",
    "monitor",
    "node",
    "pdc",
    "pid",
    "reference_ff",
    "static_gain",
    "strategies",
    "switched",
    "velocity_bias",
    "torque_observer",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_controller.node:main")
