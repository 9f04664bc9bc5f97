"""The switched-system baseline's per-mode state feedback plus integrator.

Design (models, LMIs, gains): :mod:`etv_design.switched_design`; the integrator
is the T-S tracking law's conditional integration
(:func:`etv_controller.pdc.conditional_integral`) with the baseline's own gain and
zone (:data:`INTEGRATOR`: the values both laws used before the T-S law got friction
compensation and its 5 mrad zone; the baseline has no friction compensation, so it
needs the wide zone to pull the plate out of stiction).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from etv_controller.pdc import conditional_integral
from etv_design.switched_design import SwitchedDesign

INTEGRATOR = {"ki": 3000.0, "integral_zone": 0.05}
"""The baseline's integrator gain [V/(rad s)] and zone [rad]."""


class SwitchedController:
    """Per-mode state feedback plus integrator: ``update(dt, x_hat, y_d) -> u``.

    ``config`` is a :class:`etv_controller.pdc.ControllerConfig`: ``v_supply``
    saturates; the integrator runs as in the T-S tracking law (integrate
    ``y_d - x_hat_1`` only inside the zone and while unsaturated; reset outside the
    zone) with :data:`INTEGRATOR`'s gain and zone. The feedback gain is that of the mode of
    ``x_hat_1`` (which the UIO makes equal to the measured angle), the feedforward
    that of the reference's mode.
    """

    def __init__(self, design: SwitchedDesign, config):
        self.design = design
        self.config = config
        self._integrator = dataclasses.replace(config, **INTEGRATOR)
        self._m = design.model
        self._K = design.feedback.K[:, 0, :]
        self.z = 0.0
        self.u = 0.0
        self.mode = 1
        self.rejected = 0

    def reset(self) -> None:
        self.z = 0.0
        self.u = 0.0

    def update(self, dt: float, x_hat, y_d: float) -> float:
        """The voltage command for this tick; ``dt == 0`` holds the integrator.

        A negative or non-finite ``dt`` raises; a non-finite estimate or reference is
        rejected (counted) and the last command held.
        """
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        x1, x2 = float(x_hat[0]), float(x_hat[1])
        if not (math.isfinite(x1) and math.isfinite(x2) and math.isfinite(y_d)):
            self.rejected += 1
            return self.u
        q = self.mode = self._m.mode(x1)
        u = self._m.hold_voltage(y_d) - float(self._K[q] @ np.array([x1 - y_d, x2])) + self.z
        vs = self.config.v_supply
        self.z = conditional_integral(self.z, y_d - x1, u, dt, self._integrator)
        self.u = min(max(u, -vs), vs)
        return self.u
