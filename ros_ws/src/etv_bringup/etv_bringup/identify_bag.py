"""The signals of a recorded bag that identification uses, on one uniform time axis.

Topics may be ``std_msgs/msg/Float64`` (angle [rad], voltage [V], current [A]) or
``sensor_msgs/msg/JointState`` (``position`` [rad] for the angle, ``effort`` for the
voltage [V] or the current [A]; one joint, chosen by name or the first). Times are the
recorder's receive times; the angle's samples set the axis, the voltage is held from
each receipt (it acts from when it arrived), the current is interpolated. A lockstep
run's bag (``log_time_clock: ros_time_sim``) is stamped with the simulated clock in
batches: there sample k of every topic is tick k (``etv_bringup.metrics.time_base``).
"""

from __future__ import annotations

import numpy as np

from etv_bag.bag_reader import Bag
from etv_bringup.identify import IdentificationError, Record
from etv_bringup.metrics import sample_period, time_base

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT64 = "std_msgs/msg/Float64"


def topic_series(bag: Bag, topic: str, field: str, joint: str | None = None):
    """``(t_ns, values)`` of ``topic``; ``field`` is the JointState field to read."""
    data = bag.topics.get(topic)
    if data is None or data.count == 0:
        known = ", ".join(sorted(bag.topics)) or "none"
        raise IdentificationError(f"the bag has no messages on {topic} (its topics: {known})")
    if data.values is not None:
        return data.log_time, data.values
    if data.type != JOINT_STATE:
        raise IdentificationError(
            f"{topic} is a {data.type}; use a {FLOAT64} or {JOINT_STATE} topic"
        )
    values = np.empty(data.count)
    for k, msg in enumerate(data.messages):
        names = list(msg.name)
        col = names.index(joint) if joint is not None and joint in names else 0
        if joint is not None and joint not in names:
            raise IdentificationError(f"{topic}: no joint {joint!r} (joints: {names})")
        seq = getattr(msg, field)
        if len(seq) <= col:
            raise IdentificationError(f"{topic}: message {k} has no {field} for joint {col}")
        values[k] = seq[col]
    return data.log_time, values


def record_from_bag(
    bag: Bag,
    angle_topic: str,
    voltage_topic: str,
    current_topic: str | None = None,
    joint: str | None = None,
) -> Record:
    """The :class:`Record` of ``bag``: angle samples, held voltage, interpolated current."""
    t_y, y = topic_series(bag, angle_topic, "position", joint)
    t_u, u = topic_series(bag, voltage_topic, "effort", joint)
    if time_base(bag) == "index":
        i = None if current_topic is None else topic_series(bag, current_topic, "effort", joint)[1]
        return _by_tick(bag, t_y, y, u, i)
    if t_y.size < 3:
        raise IdentificationError(f"{angle_topic} holds only {t_y.size} samples")
    steps = np.diff(t_y)
    dt_ns = float(np.median(steps))
    if not dt_ns > 0.0:
        raise IdentificationError(f"{angle_topic}: its samples share one time stamp")
    if np.max(np.abs(steps - dt_ns)) > 0.25 * dt_ns:  # jittery receipt: resample the angle
        grid = np.arange(t_y[0], t_y[-1], dt_ns)
        y = np.interp(grid, t_y, y)
    else:
        grid = t_y.astype(float)
    idx = np.asarray(np.searchsorted(t_u, grid, side="right")) - 1
    known = idx >= 0  # before the first voltage message nothing is known: start there
    if not known.any():
        raise IdentificationError(f"no {voltage_topic} message before the last angle sample")
    first = int(np.argmax(known))
    grid, y, idx = grid[first:], y[first:], idx[first:]
    current = None
    if current_topic is not None:
        t_i, i = topic_series(bag, current_topic, "effort", joint)
        current = np.interp(grid, t_i, i)
    return Record(dt_ns * 1e-9, np.asarray(u, float)[idx], np.asarray(y, float), current)


def _by_tick(bag: Bag, t_y, y, u, i) -> Record:
    """Sample k of each topic is tick k (a lockstep run), at the run's loop rate."""
    try:
        dt = 1.0 / float(bag.custom_data["loop_rate_hz"])
    except (KeyError, ValueError, ZeroDivisionError):
        dt = sample_period(t_y)
    if not dt:
        raise IdentificationError("a simulated-clock bag without its loop rate")
    n = min(y.size, u.size, y.size if i is None else i.size)
    cut = None if i is None else np.asarray(i[:n], float)
    return Record(dt, np.asarray(u[:n], float), np.asarray(y[:n], float), cut)
