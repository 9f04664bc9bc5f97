"""Simulated electronic throttle body: plant core, fault injection, minimum-time floor, node.

Modules:

* ``faults``: Injectable faults of the throttle body: angle sensor and actuator (pure core, no ROS).
* ``min_time``: The physical floor of a move: one-switch bang-bang at the supply voltage.
* ``node``: etv-plant: the throttle-body plant as a ROS 2 node.
* ``plant``: The throttle-body plant core: model (8) with stiction, limp-home detent and hard stops.
"""

__all__ = ["faults", "min_time", "node", "plant"]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_plant.node:main")
