"""The interface contract: every topic name, the QoS settings and the loop rate (no rclpy).

No node spells a topic as a string literal; they all import from here. The rclpy
profile built from :data:`QOS` is :func:`etv_ros.qos.topic_qos`.
All data topics are ``std_msgs/msg/Float64`` in SI units (rad, rad/s, V, A),
published once per tick of the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

LOOP_RATE_HZ = 1000.0
"""Default loop rate of every node."""

FLOAT64 = "std_msgs/msg/Float64"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK = "rosgraph_msgs/msg/Clock"

REFERENCE = "/etv/reference"  # y_d, desired plate angle [rad]
ANGLE = "/etv/angle"  # y, measured plate angle [rad]
VOLTAGE = "/etv/voltage"  # u, armature voltage command [V]
ESTIMATE_ANGLE = "/etv/estimate/angle"  # x_hat_1 [rad]
ESTIMATE_VELOCITY = "/etv/estimate/velocity"  # x_hat_2 [rad/s]
TRUTH_ANGLE = "/etv/truth/angle"  # plate angle [rad]
TRUTH_VELOCITY = "/etv/truth/velocity"  # plate angular velocity [rad/s]
TRUTH_CURRENT = "/etv/truth/current"  # armature current [A]
TRUTH_VOLTAGE_APPLIED = "/etv/truth/voltage_applied"  # after supply saturation [V]
TRUTH_DISTURBANCE = "/etv/truth/disturbance"  # unknown input d(t) [-]
POWER_STAGE = "/etv/power_stage"  # the controller's power-stage request, a code below
SENSOR_1 = "/etv/sensor_1"  # position sensor 1, rising with the angle [rad]
SENSOR_2 = "/etv/sensor_2"  # position sensor 2, theta_min + theta_max - angle [rad]
POWER_STAGE_STATUS = "/etv/power_stage/status"  # the state the bridge applied, a code below
POWER_STAGE_OFF, POWER_STAGE_BRAKE, POWER_STAGE_DRIVE = 0.0, 1.0, 2.0
"""``/etv/power_stage`` codes: bridge open (the safe state: the spring returns the plate),
0 V across the motor, drive the voltage command."""
DIAGNOSTICS = "/diagnostics"
CLOCK_TOPIC = "/clock"
RECORDER_STATUS = "/etv/recorder/status"  # DiagnosticArray: publishers matched per topic
"""The recorder's bring-up handshake (not recorded): ``etv-run --processes many``
starts the clock once every recorded topic has a matched publisher."""

NAMESPACE = "/etv"
"""Prefix of the contract's data topics. The ``/etv/...`` names above are what a loop
in the root namespace uses (and what bag tools look up); nodes publish and subscribe
the :func:`relative` names (``etv/angle``), so ``-r __ns:=/bank2`` or ``etv-run
--namespace bank2`` moves a whole loop to ``/bank2/etv/...`` beside another."""


def relative(topic: str) -> str:
    """A contract data topic as a name relative to the node's namespace
    (``/etv/angle`` -> ``etv/angle``); ``/diagnostics`` and ``/clock`` stay absolute."""
    return topic[1:] if topic.startswith(NAMESPACE + "/") else topic


def resolve(topic: str, namespace: str = "/") -> str:
    """The resolved name of contract ``topic`` for a loop in ``namespace``."""
    rel = relative(topic)
    return rel if rel.startswith("/") else namespace.rstrip("/") + "/" + rel


def normalise_namespace(namespace: str | None) -> str:
    """``bank2``, ``/bank2/`` -> ``/bank2``; empty or None -> ``/``. Raises ValueError
    on a name ROS would refuse."""
    import re

    ns = "/" + (namespace or "").strip("/")
    if ns != "/" and not re.fullmatch(r"(/[A-Za-z][A-Za-z0-9_]*)+", ns):
        raise ValueError(
            f"namespace {namespace!r}: use letters, digits and _ in /-separated tokens, "
            "each starting with a letter"
        )
    return ns


TRUTH_TOPICS = (
    TRUTH_ANGLE,
    TRUTH_VELOCITY,
    TRUTH_CURRENT,
    TRUTH_VOLTAGE_APPLIED,
    TRUTH_DISTURBANCE,
)
DATA_TOPICS = (REFERENCE, ANGLE, VOLTAGE, ESTIMATE_ANGLE, ESTIMATE_VELOCITY) + TRUTH_TOPICS
"""Every Float64 topic of the contract."""

SAFETY_TOPICS = (POWER_STAGE, POWER_STAGE_STATUS, SENSOR_1, SENSOR_2)
"""Float64 topics of the safety layer (recorded; not every loop has them). ``/etv/angle``
stays the fused angle: sensor 1's reading, which the level-2 monitor checks against
sensor 2."""

TOPIC_TYPES = {
    **{t: FLOAT64 for t in DATA_TOPICS + SAFETY_TOPICS},
    DIAGNOSTICS: DIAGNOSTIC_ARRAY,
}
"""Topic -> ROS type name, for everything a recorder should capture."""


@dataclass(frozen=True)
class QosSpec:
    """The one QoS profile of the suite, independent of rclpy."""

    history: str = "keep_last"
    depth: int = 1000  # a lagging recorder process must not lose samples (reliable, keep_last)
    reliability: str = "reliable"
    durability: str = "volatile"


QOS = QosSpec()
