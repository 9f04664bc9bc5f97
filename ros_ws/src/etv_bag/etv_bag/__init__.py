"""rosbag2-compatible MCAP bags: writer and reader (no rclpy), and the recorder node.

Modules:

* ``bag_reader``: Read a rosbag2 MCAP bag into numpy arrays per topic (pure: mcap + mcap_ros2, no
  rclpy).
* ``bag_sqlite``: Read a rosbag2 sqlite3 bag (.db3, the storage before Jazzy) into the reader's
  types.
* ``bag_writer``: A rosbag2-compatible (Jazzy, metadata version 9) MCAP bag writer, free of rclpy.
* ``live``: Live view: the recorder's messages served to Foxglove over its WebSocket protocol.
* ``recorder_node``: etv-record: records every contract topic into a rosbag2-layout MCAP bag.
* ``reindex``: Rebuild a bag cut short (SIGKILL, power loss, disk full), as ros2 bag reindex does.
"""

__all__ = [
    "bag_reader",
    "bag_sqlite",
    "bag_writer",
    "live",
    "recorder_node",
    "reindex",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
record_main = lazy_main("etv_bag.recorder_node:main")
