"""Reference generator (PWM, step, ramp, sine, CSV profile) for the throttle angle.

Modules:

* ``node``: ROS 2 node etv_reference: publishes y_d on /etv/reference once per tick.
* ``profiles``: Reference signals y_d(t) for the plate angle: PWM, step, ramp, sine, CSV profile.
"""

__all__ = [
    "node",
    "profiles",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
main = lazy_main("etv_reference.node:main")
