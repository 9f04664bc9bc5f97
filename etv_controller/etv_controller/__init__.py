"""Controllers: T-S PDC tracking law, switched and PID cores, fallback, controller node.

Modules:

* ``fallback``: The controller's safety layer: input plausibility and the fallback to a safe
  command.
* ``node``: etv-controller: the T-S fuzzy PDC controller as a ROS 2 node.
* ``pdc``: The PDC controller core: update(dt, x_hat, y_d) -> u.
* ``pid``: The PID baseline's discrete core (design: etv_design.pid_design).
* ``strategies``: Which control law a strategy name means, for the node and the no-ROS closed loop.
* ``switched``: The switched-system baseline's per-mode state feedback plus integrator.
"""

__all__ = ["fallback", "node", "pdc", "pid", "strategies", "switched"]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_controller.node:main")
