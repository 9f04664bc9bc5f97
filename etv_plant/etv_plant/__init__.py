"""Simulated electronic throttle body: plant core, fault injection, minimum-time floor, node.

Modules:

* ``disturbance``: The step perturbation of the plant (the paper's "0.2 rad at t = 6 s"), as a
  plant feels it.
* ``faults``: Injectable faults of the throttle body: angle sensor and actuator (pure core, no
  ROS).
* ``min_time``: The physical floor of a move: one-switch bang-bang at the supply voltage.
* ``node``: etv-plant: the throttle-body plant as a ROS 2 node.
* ``noise``: Gaussian noise for the 1 kHz cores, a block of draws per numpy call.
* ``plant``: The throttle-body plant core: model (8) with stiction, limp-home detent and hard
  stops.
* ``power_stage``: The H-bridge power stage between the command and the motor (pure core, no ROS).
* ``sensors``: The second throttle position sensor (pure core, no ROS).
"""

__all__ = [
    "disturbance",
    "faults",
    "min_time",
    "node",
    "noise",
    "plant",
    "power_stage",
    "sensors",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_plant.node:main")
