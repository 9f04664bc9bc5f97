"""ROS-free bottom of the ETV suite: contract, parameter sets, errors, gains format, T-S model.

Modules:

* ``cli_exit``: Shared by the command-line entry points: a reader that closes the pipe ends them
  quietly, and Ctrl-C while they still import (rclpy, numpy: about a second) ends them without a
  traceback.
* ``contract``: The interface contract: every topic name, the QoS settings and the loop rate (no
  rclpy).
* ``errors``: Domain errors of the suite (subclasses of ValueError, as python-control does).
* ``gains_format``: The gains file: what the controller and observer nodes load (:class:Gains).
* ``parameters``: Parameter sets of the throttle body, as frozen dataclasses, and their loader.
* ``text``: Docstrings as terminal text: the reST markup of --help pages removed.
* ``time_scale``: A body's time scale against dv-e5's: how much faster it completes a reference
  move.
* ``ts_model``: Takagi-Sugeno fuzzy model of the reduced throttle model (12), eqs. (13)-(19).
* ``yaml_load``: YAML loading with numbers read as numbers however they are written.
"""

__all__ = [
    "cli_exit",
    "contract",
    "errors",
    "gains_format",
    "parameters",
    "text",
    "time_scale",
    "ts_model",
    "yaml_load",
]
