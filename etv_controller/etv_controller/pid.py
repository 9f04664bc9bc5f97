"""The PID baseline's discrete core (design: :mod:`etv_design.pid_design`)."""

from __future__ import annotations

import math

from etv_core.ts_model import sgn
from etv_design.pid_design import PIDDesign


class PIDController:
    """Discrete PID: ``update(dt, y, y_d) -> u``, on the measured angle ``y``.

    Forward-Euler integrator, backward-difference filtered derivative. ``config``
    (a :class:`etv_controller.pdc.ControllerConfig`) gives ``v_supply``; its T-S
    integrator settings do not apply. ``dt == 0`` (the first tick) only records ``y``.

    Bumpless start: the first sample (and the first after :meth:`reset`) sets the
    integrator to what it holds at rest at the measured angle, ``kp (1 - w) (y - theta0)``
    (the setpoint weight ``w`` leaves that share of the spring's hold to it), so a loop
    started at a plate away from limp-home continues from it instead of commanding
    ``kp (w - 1) (y - theta0)`` (-12 V at 1.3 rad) on its first tick.
    """

    def __init__(self, design: PIDDesign, config=None):
        self.design = design
        self.config = config
        self.integral = 0.0
        self.derivative = 0.0
        self._y_prev: float | None = None
        self.u = 0.0
        self.rejected = 0

    @property
    def v_supply(self) -> float:
        return self.config.v_supply if self.config is not None else self.design.v_supply

    def reset(self) -> None:
        self.integral = 0.0
        self.derivative = 0.0
        self._y_prev = None
        self.u = 0.0

    def update(self, dt: float, y: float, y_d: float) -> float:
        """The voltage command for this tick. A negative or non-finite ``dt`` raises; a
        non-finite ``y`` or ``y_d`` is rejected (counted) and the last command held."""
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        y, y_d = float(y), float(y_d)
        if not (math.isfinite(y) and math.isfinite(y_d)):
            self.rejected += 1
            return self.u
        d = self.design
        if self._y_prev is None:
            self.integral = d.kp * (1.0 - d.setpoint_weight) * (y - d.theta0)
        elif dt > 0.0:
            a = d.tf / (d.tf + dt)
            self.derivative = a * self.derivative + d.kd * (1.0 - a) * (y - self._y_prev) / dt
        self._y_prev = y
        e = y_d - y
        vs = self.v_supply
        base = (
            d.feedforward(y_d)
            + d.friction_compensation(e)
            + d.kp * (d.setpoint_weight * (y_d - d.theta0) - (y - d.theta0))
            - self.derivative
        )
        u = base + self.integral
        if dt > 0.0:
            saturated = abs(u) >= vs
            if not saturated or sgn(e) != sgn(u):
                self.integral += d.ki * e * dt
                u = base + self.integral
        self.u = min(max(u, -vs), vs)
        return self.u
