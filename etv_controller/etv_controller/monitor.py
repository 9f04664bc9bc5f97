"""Level-2 function monitoring, as the E-Gas concept has it (pure core, no ROS).

Watches the level-1 function (the controller) from the outside: it reads the two
position sensors, the demand and the controller's power-stage request, and shares
no code with the controller, its fallback or the observer (this module imports none
of them). Three fault classes, each debounced by its own time:

* ``sensor_disagreement``: sensor 1 and the mirrored sensor 2
  (``theta_min + theta_max - y2``) differ by more than :attr:`MonitorConfig.disagreement`
  (5 % of travel, rusEFI's figure) for ``disagreement_time`` (production ECUs set
  P2135 after about 200 ms). A non-finite reading is a signal dropout, the
  observer's (healing) sensor fault, not a disagreement: it is not judged;
* ``jam``: the plate stays more than ``jam_error`` from the demand, not closing in on
  it at ``runaway_speed`` or more, for ``jam_time`` (a seized plate, a lost actuator:
  command vs position error held too long);
* ``runaway``: the plate is more than ``runaway_error`` from the demand and moving
  away from it faster than ``runaway_speed`` for ``runaway_time`` (a shorted driver,
  a foreign command).

Speeds are sensor 1's difference over :data:`SPEED_TICKS` ticks (one count of a 4e-4
rad sensor in 1 ms is 0.4 rad/s; over 10 ticks 0.04 rad/s).

Jam and runaway are judged only while the power stage drives (a plate the level-1
function has sent to limp-home is meant to be away from the demand). A confirmed
fault latches until restart, as production ECUs keep it for the driving cycle; the
reaction is the power stage off: the spring returns the plate to limp-home.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields

from etv_core.errors import ParameterError

FAULTS = ("sensor_disagreement", "jam", "runaway")
SPEED_TICKS = 10


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds [rad, rad/s] and debounce times [s] of the level-2 monitor."""

    enabled: bool = True
    disagreement: float = 0.085  # 5 % of the 1.7 rad travel
    disagreement_time: float = 0.2
    jam_error: float = 0.05
    jam_time: float = 0.15
    runaway_error: float = 0.15
    runaway_speed: float = 0.5
    runaway_time: float = 0.03

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ParameterError(f"monitor.enabled must be true or false, got {self.enabled!r}")
        for f in fields(self)[1:]:
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0.0:
                raise ParameterError(f"monitor.{f.name} must be a number > 0, got {v!r}")
            if not math.isfinite(v):
                raise ParameterError(f"monitor.{f.name} must be finite, got {v!r}")


class Level2Monitor:
    """``update(dt, y1, y2, y_d, driving) -> fault name or None``; ``fault`` latches."""

    def __init__(self, config: MonitorConfig, theta_min: float, theta_max: float):
        self.config = config
        self.span = theta_min + theta_max
        self.fault: str | None = None
        self.fault_tick: int | None = None
        self.timers = {name: 0.0 for name in FAULTS}  # time each condition has held [s]
        self._limits = (config.disagreement_time, config.jam_time, config.runaway_time)
        self._tick = 0
        self._past: deque = deque(maxlen=SPEED_TICKS + 1)  # finite sensor-1 readings

    def update(self, dt: float, y1: float, y2: float, y_d: float, driving: bool) -> str | None:
        """One tick: the sensor readings of this tick, the demand, and whether the power
        stage drove over the last period. Returns the latched fault, if any."""
        c = self.config
        tick, self._tick = self._tick, self._tick + 1
        if not c.enabled or self.fault is not None:
            return self.fault
        finite = math.isfinite(y1) and math.isfinite(y2)
        if finite:
            self._past.append(y1)
        else:
            self._past.clear()
        n = len(self._past) - 1
        speed = (self._past[-1] - self._past[0]) / (n * dt) if n > 0 and dt > 0 else 0.0
        error = y1 - y_d if finite and math.isfinite(y_d) else 0.0
        away = speed * math.copysign(1.0, error)  # > 0: moving away from the demand
        held = (  # FAULTS order
            finite and abs(y1 - (self.span - y2)) > c.disagreement,
            driving and abs(error) > c.jam_error and away > -c.runaway_speed,
            driving and abs(error) > c.runaway_error and away > c.runaway_speed,
        )
        timers = self.timers
        for name, on, limit in zip(FAULTS, held, self._limits):
            timers[name] = timers[name] + dt if on else 0.0
            if self.fault is None and timers[name] >= limit - 1e-9:
                self.fault, self.fault_tick = name, tick
        return self.fault
