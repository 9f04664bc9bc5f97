"""Reference generator (PWM, step, ramp, sine, CSV profile) for the throttle angle.

Modules:

* ``node``: ROS 2 node etv_reference: publishes y_d on /etv/reference once per tick.
* ``profiles``: Reference signals y_d(t) for the plate angle: PWM, step, ramp, sine, CSV profile.
"""

__all__ = ["node", "profiles"]
