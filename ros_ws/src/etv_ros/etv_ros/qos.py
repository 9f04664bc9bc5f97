"""The rclpy QoS profiles of the contract (:data:`etv_core.contract.QOS`)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from etv_core.contract import QOS


def topic_qos() -> QoSProfile:
    """The ``QoSProfile`` every publisher and subscriber of the suite uses."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=QOS.depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def clock_qos() -> QoSProfile:
    """QoS for ``/clock`` in lockstep mode (reliable, so no tick is ever lost)."""
    return topic_qos()
