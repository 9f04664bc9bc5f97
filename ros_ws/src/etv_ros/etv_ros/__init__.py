"""The rclpy kit every node of the suite runs on.

Modules:

* ``authority``: Command authority: follow a topic's messages from one publisher only.
* ``clock_dispatch``: One /clock subscription per process for every lockstep node in it.
* ``clock_master``: The lockstep clock master: publishes /clock one tick at a time.
* ``diagnostics``: Health reporting on /diagnostics (diagnostic_msgs/DiagnosticArray).
* ``domains``: Runs that cannot cross: reserve a free domain id, and look for foreign publishers.
* ``entry``: Entry-point plumbing shared by every node: the Jazzy init/spin/shutdown pattern.
* ``env``: The one place that prepares the process environment for ROS 2.
* ``local_bus``: Same-process delivery of the loop's topics, beside DDS (etv-run's own process).
* ``loop``: The tick loop every node runs: a wall-clock timer or the lockstep /clock.
* ``message_info``: Subscription callbacks that receive the message info (sequence numbers, time
  stamps).
* ``node_gains``: Gains for the observer and controller nodes: from parameters, a gains file, or a
  design.
* ``node_params``: Declare a frozen dataclass as ROS parameters, with descriptors and validation.
* ``params_file``: Checks of the ROS params files a user hands a node (--ros-args --params-file
  FILE).
* ``qos``: The rclpy QoS profiles of the contract (etv_core.contract.QOS).
* ``start_gate``: The common start of a run spread over processes (etv-run --processes two|many).
* ``timer_dispatch``: One realtime timer per process for the nodes on its LocalBus.
* ``timing``: Timer jitter, deadline misses and step cost of a realtime loop, in constant memory.
* ``wire``: std_msgs/Float64 as the bytes on the wire, for the 1 kHz publishes and inputs.
"""

__all__ = [
    "authority",
    "clock_dispatch",
    "clock_master",
    "diagnostics",
    "domains",
    "entry",
    "env",
    "local_bus",
    "loop",
    "message_info",
    "node_gains",
    "node_params",
    "params_file",
    "qos",
    "start_gate",
    "timer_dispatch",
    "timing",
    "wire",
]
