"""The one place that prepares the process environment for ROS 2.

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless the user chose a range, so
  DDS discovery never leaves this host.
* ``AMENT_PREFIX_PATH`` includes the interpreter's prefix, where the PyPI ROS
  wheels install their ament index.

Call :func:`prepare_ros_env` before ``rclpy.init``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import MutableMapping


def prepare_ros_env(environ: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set the defaults in ``environ`` (``os.environ`` by default) and return it."""
    env = os.environ if environ is None else environ
    if not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    prefix = sys.prefix
    paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in paths:
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([prefix] + paths)
    return env
