"""Injectable faults of the throttle body: angle sensor and actuator (pure core, no ROS).

:class:`Faults` says what goes wrong and when; :class:`FaultInjector` applies it
to the plant's measured angle and to the voltage the bridge applies. Every
fault is off by default: a start time below zero (or infinite) disables it.
Times are loop times ``tick * period`` [s], the same in lockstep, realtime and
on the pure cores.

* ``sensor_stuck_time``: from then on the sensor repeats the value it gave at
  that tick (a seized wiper, a frozen ADC); latched, as a real stuck sensor.
* ``sensor_offset_time`` / ``sensor_offset_value``: from then on ``value`` rad
  is added to the measurement (a slipped magnet, a shifted reference voltage).
* ``noise_burst_time`` / ``_duration`` / ``_std``: extra white Gaussian noise
  of ``std`` rad during the window (EMI on the signal line).
* ``dropout_time`` / ``_duration``: no valid angle during the window. The plant
  still publishes ``/etv/angle`` once per tick, but the value is NaN. This is
  what a broken or shorted sensor line looks like to an ECU (a signal outside
  its valid range), and it keeps lockstep running: a missing message would
  block the observer's tick for good. Every consumer rejects and counts a
  non-finite angle.
* ``actuator_loss_time`` / ``_duration``: 0 V applied whatever the command (an
  open motor line, a bridge in its safe state). The truth topic
  ``/etv/truth/voltage_applied`` shows the 0 V; the command topic does not.

* ``sensor2_offset_time`` / ``sensor2_offset_value``: from then on ``value`` rad is
  added to the second sensor's reading (``/etv/angle/sensor_2``): the pair disagrees.
* ``drive_short_time`` / ``_duration`` / ``_value``: the bridge applies ``value`` V
  whatever the command (a shorted driver stage; what an intruder's command would do):
  the plate runs away from the demand.

Windows are half-open ``[time, time + duration)``; a duration may be ``inf``.
The sensor faults act on the sample of tick ``k`` (time ``k dt``); the
actuator loss acts on the step from tick ``k - 1`` to ``k`` when it is active
at ``(k - 1) dt``, when the command was issued.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from etv_core.errors import ParameterError

FAULT_NAMES = (
    "sensor_stuck",
    "sensor_offset",
    "noise_burst",
    "dropout",
    "actuator_loss",
    "sensor2_offset",
    "drive_short",
)


@dataclass(frozen=True)
class Faults:
    """When each fault starts (negative = off), how long it lasts and how strong it is."""

    sensor_stuck_time: float = -1.0
    sensor_offset_time: float = -1.0
    sensor_offset_value: float = 0.0  # rad
    noise_burst_time: float = -1.0
    noise_burst_duration: float = 0.0  # s
    noise_burst_std: float = 0.0  # rad
    dropout_time: float = -1.0
    dropout_duration: float = 0.0  # s
    actuator_loss_time: float = -1.0
    actuator_loss_duration: float = 0.0  # s
    sensor2_offset_time: float = -1.0
    sensor2_offset_value: float = 0.0  # rad
    drive_short_time: float = -1.0
    drive_short_duration: float = 0.0  # s
    drive_short_value: float = 0.0  # V
    seed: int = 3  # noise-burst generator

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "seed":
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ParameterError(f"fault.seed must be an integer >= 0, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise ParameterError(f"fault.{f.name} must be a number, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in (
            "noise_burst_duration",
            "noise_burst_std",
            "dropout_duration",
            "actuator_loss_duration",
            "drive_short_duration",
        ):
            if getattr(self, name) < 0.0:
                raise ParameterError(f"fault.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("sensor_offset_value", "sensor2_offset_value", "drive_short_value"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(f"fault.{name} must be finite, got {getattr(self, name)!r}")
        if not math.isfinite(self.noise_burst_std):
            raise ParameterError(
                f"fault.noise_burst_std must be finite, got {self.noise_burst_std!r}"
            )
        if self.noise_burst_time >= 0.0 and self.noise_burst_std == 0.0:
            raise ParameterError("fault.noise_burst_time is set but fault.noise_burst_std is 0")
        if self.sensor_offset_time >= 0.0 and self.sensor_offset_value == 0.0:
            raise ParameterError(
                "fault.sensor_offset_time is set but fault.sensor_offset_value is 0"
            )
        if self.sensor2_offset_time >= 0.0 and self.sensor2_offset_value == 0.0:
            raise ParameterError(
                "fault.sensor2_offset_time is set but fault.sensor2_offset_value is 0"
            )
        for name in ("noise_burst", "dropout", "actuator_loss", "drive_short"):
            if getattr(self, name + "_time") >= 0.0 and getattr(self, name + "_duration") == 0.0:
                raise ParameterError(f"fault.{name}_time is set but fault.{name}_duration is 0")

    @property
    def any(self) -> bool:
        """True when at least one fault is configured."""
        return any(_on(getattr(self, n + "_time")) for n in FAULT_NAMES)


def _on(start: float) -> bool:
    return 0.0 <= start < math.inf


def _window(start: float, duration: float, t: float, eps: float = 1e-9) -> bool:
    """``start <= t < start + duration`` with the tick times' rounding tolerated."""
    return _on(start) and start - eps <= t < start + duration - eps


class FaultInjector:
    """Applies :class:`Faults` to measurements and commands, tick by tick."""

    def __init__(self, faults: Faults = Faults()):
        self.faults = faults
        self._rng = np.random.default_rng(faults.seed)
        self._stuck_value: float | None = None
        self.active: frozenset[str] = frozenset()  # faults acting on the last sample/step
        self.ticks = {name: 0 for name in FAULT_NAMES}  # ticks each fault has acted
        self._idle = not faults.any  # nothing configured: readings and commands pass unchanged

    def actuator_lost(self, t_command: float) -> bool:
        f = self.faults
        return _window(f.actuator_loss_time, f.actuator_loss_duration, t_command)

    def voltage(self, t_command: float, u: float) -> float:
        """The voltage the bridge applies for a command issued at ``t_command``."""
        if self._idle:
            return u
        f = self.faults
        if self.actuator_lost(t_command):
            self.ticks["actuator_loss"] += 1
            return 0.0
        if _window(f.drive_short_time, f.drive_short_duration, t_command):
            self.ticks["drive_short"] += 1
            return f.drive_short_value
        return u

    def measure2(self, t: float, y2: float) -> float:
        """The second sensor's reading at time ``t`` for its healthy reading ``y2``."""
        if self._idle:
            return y2
        f = self.faults
        if _on(f.sensor2_offset_time) and t >= f.sensor2_offset_time - 1e-9:
            self.ticks["sensor2_offset"] += 1
            return y2 + f.sensor2_offset_value
        return y2

    def measure(self, t: float, y: float) -> float:
        """The angle the sensor reports at time ``t`` for the healthy reading ``y``."""
        if self._idle:
            return y
        f = self.faults
        active = set()
        if _on(f.sensor_offset_time) and t >= f.sensor_offset_time - 1e-9:
            y = y + f.sensor_offset_value
            active.add("sensor_offset")
        if _window(f.noise_burst_time, f.noise_burst_duration, t):
            y = y + float(self._rng.normal(0.0, f.noise_burst_std))
            active.add("noise_burst")
        if _on(f.sensor_stuck_time) and t >= f.sensor_stuck_time - 1e-9:
            if self._stuck_value is None:
                self._stuck_value = y
            y = self._stuck_value
            active.add("sensor_stuck")
        if _window(f.dropout_time, f.dropout_duration, t):
            y = math.nan
            active.add("dropout")
        for name in active:
            self.ticks[name] += 1
        self.active = frozenset(active)
        return y
