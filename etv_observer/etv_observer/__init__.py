"""State estimators: NUIO core, switched UIO core, residual fault monitor, observer node.

Modules:

* ``command_lag``: The armature current's lag behind the command, as the observer's model input.
* ``node``: etv-observer: the NUIO as a ROS 2 node.
* ``nuio``: The NUIO (28)-(29) as a discrete-time core: update(dt, y, u_prev) -> x_hat.
* ``residual``: Sensor-fault detection from the observer's residual, debounced as an ECU does (pure
  core).
* ``strategies``: Which observer a strategy name means: the NUIO or the switched-system UIO
  baseline.
* ``switched_uio``: The switched-system baseline's per-mode UIO in discrete time.
"""

__all__ = [
    "command_lag",
    "node",
    "nuio",
    "residual",
    "strategies",
    "switched_uio",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_observer.node:main")
