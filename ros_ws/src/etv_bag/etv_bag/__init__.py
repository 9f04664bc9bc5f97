"""rosbag2-compatible MCAP bags: writer and reader (no rclpy), and the recorder node.

Modules:

* ``bag_reader``: Read a rosbag2 MCAP bag into numpy arrays per topic (pure: mcap + mcap_ros2, no
  rclpy).
* ``bag_writer``: A rosbag2-compatible (Jazzy, metadata version 9) MCAP bag writer, free of rclpy.
* ``live``: Live view: the recorder's messages served to Foxglove over its WebSocket protocol.
* ``recorder_node``: etv-record: records every contract topic into a rosbag2-layout MCAP bag.
"""

__all__ = ["bag_reader", "bag_writer", "live", "recorder_node"]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
record_main = lazy_main("etv_bag.recorder_node:main")
