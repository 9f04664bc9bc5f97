"""ROS-free bottom of the ETV suite: contract, parameter sets, errors, gains format, T-S model.

Modules:

* ``contract``: The interface contract: every topic name, the QoS settings and the loop rate (no
  rclpy).
* ``errors``: Domain errors of the suite (subclasses of ValueError, as python-control does).
* ``gains_format``: The gains file: what the controller and observer nodes load (:class:Gains).
* ``parameters``: Parameter sets of the throttle body, as frozen dataclasses, and their loader.
* ``ts_model``: Takagi-Sugeno fuzzy model of the reduced throttle model (12), eqs. (13)-(19).
"""

__all__ = ["contract", "errors", "gains_format", "parameters", "ts_model"]
