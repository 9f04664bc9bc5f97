"""The controller's safety layer: input plausibility and the fallback to a safe command.

:class:`SafeController` wraps any controller core of :mod:`etv_controller.strategies`
(pure, no ROS; the node and the pure closed loop both run it):

* An input that is not finite, or of an absurd magnitude (an angle beyond
  :data:`PLAUSIBLE_ANGLE`, a velocity beyond :data:`PLAUSIBLE_VELOCITY`), is
  rejected and counted; the last command is held, as the cores do.
* After ``fallback_ticks`` consecutive rejected ticks the controller falls back
  to the safe state: it requests the power stage off (:attr:`SafeController.power_stage`,
  published on ``/etv/power_stage``) and commands 0 V; the return spring alone takes
  the plate to limp-home, as production ETC systems do. The observer signals a confirmed
  sensor fault by publishing NaN estimates, so a fault latched there lands here.
* The first valid tick after a fallback resets the core (integrator cleared)
  and resumes control (counted in ``recoveries``).

The estimate is checked for every strategy, also for those that control on the
measured angle (``pid``): it carries the observer's fault flag.
"""

from __future__ import annotations

import math

from etv_controller import strategies
from etv_core import contract
from etv_core.errors import ParameterError

PLAUSIBLE_ANGLE = 10.0
"""[rad] no throttle angle, estimate or reference is larger in magnitude."""
PLAUSIBLE_VELOCITY = 1.0e4
"""[rad/s] no plate velocity estimate is larger (the no-load speed at 12 V is ~31 rad/s)."""
SAFE_VOLTAGE = 0.0
"""[V] the command while the power stage is off."""


def _plausible(value: float, limit: float) -> bool:
    return math.isfinite(value) and abs(value) <= limit


class SafeController:
    """Input checks and safe fallback around a controller core."""

    def __init__(self, core, fallback_ticks: int = 10):
        if (
            isinstance(fallback_ticks, bool)
            or not isinstance(fallback_ticks, int)
            or fallback_ticks < 1
        ):
            raise ParameterError(f"fallback_ticks must be an integer >= 1, got {fallback_ticks!r}")
        self.core = core
        self.fallback_ticks = fallback_ticks
        strategy = getattr(getattr(core, "config", None), "strategy", "")
        self.measured = strategies.uses_measured_angle(strategy)
        self.u = 0.0
        self.rejected = 0
        self.fallback = False
        self.fallbacks = 0  # times the fallback engaged
        self.recoveries = 0  # times control resumed after a fallback
        self.fallback_ticks_total = 0
        self._run = 0  # consecutive rejected ticks

    @property
    def power_stage(self) -> float:
        """The ``/etv/power_stage`` request of this tick: off in the fallback, else drive."""
        return contract.POWER_STAGE_OFF if self.fallback else contract.POWER_STAGE_DRIVE

    def valid(self, x_hat, y: float, y_d: float) -> bool:
        x1, x2 = float(x_hat[0]), float(x_hat[1])
        ok = (
            _plausible(x1, PLAUSIBLE_ANGLE)
            and _plausible(x2, PLAUSIBLE_VELOCITY)
            and _plausible(y_d, PLAUSIBLE_ANGLE)
        )
        return ok and (not self.measured or _plausible(y, PLAUSIBLE_ANGLE))

    def update(self, dt: float, x_hat, y: float, y_d: float) -> float:
        """The command of this tick (``dt`` as the cores: 0 holds, negative raises)."""
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        if not self.valid(x_hat, y, y_d):
            self.rejected += 1
            self._run += 1
            if self._run >= self.fallback_ticks:
                if not self.fallback:
                    self.fallback = True
                    self.fallbacks += 1
                self.fallback_ticks_total += 1
                self.u = SAFE_VOLTAGE
            return self.u
        self._run = 0
        if self.fallback:
            self.fallback = False
            self.recoveries += 1
            self.core.reset()
        self.u = strategies.step(self.core, dt, x_hat, y, y_d)
        return self.u
