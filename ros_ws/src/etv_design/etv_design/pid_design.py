"""Industry baseline: PID with limp-home and friction feedforward and anti-windup.

The structure production ECUs run (Deur et al. 2004, ref. [10] of the paper;
Åström and Hägglund 2006 for the PID details), on the measured angle only:

    u = sat( u_ff(y_d) + u_fc(e) + kp (w y_d' - y') + ki int(e) - kd s / (Tf s + 1) y ),
    e = y_d - y,   y' = y - theta0,   y_d' = y_d - theta0 (about the limp-home position)

* ``u_ff``: static feedforward of the spring at the reference, preload across the
  limp-home position included: ``-(a21 (y_d - theta0) - lam sgn(y_d - theta0)) / b``
  (= ``R/Kt (m1 (y_d - theta0) + D sgn(y_d - theta0))`` for a physical set).
* ``u_fc``: Coulomb-friction compensation ``(mu / b) sat(e / friction_band)``,
  in the direction the plate has to move.
* derivative on the measurement (no derivative kick on reference steps), first-order
  filter ``Tf = Td / N``, ``Td = kd / kp``, ``N = 10``.
* anti-windup by clamping (conditional integration): the integrator is frozen while
  the output saturates and the error would drive it further into saturation.

Gains by pole placement on the reduced model with the spring cancelled at the
reference, ``P(s) = b / (s^2 - av s - a21)``: a triple closed-loop pole at
``-omega`` gives ``kd = (3 omega + av) / b``, ``kp = (3 omega^2 + a21) / b``,
``ki = omega^3 / b`` (:func:`design_pid`); the proportional term acts on
``w y_d' - y'`` with the setpoint weight ``w = (ki / omega + a21 / b) / kp``, which
puts the reference zero ``-b ki / (b kp w - a21)`` (the spring feedforward
included) on one closed-loop pole, so the linear reference response is
``omega^2 / (s + omega)^2`` (no overshoot). ``omega`` is the one tuning
knob: :data:`DEFAULT_OMEGA`, the decay rate of the other two designs; the sweep
:func:`tune_omega` on the physical plant (a tuning profile separate from the
report's scenario) documents the trade-off. See ``docs/BASELINES.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etv_core.errors import ParameterError
from etv_core.parameters import as_parameter_set
from etv_core.ts_model import sgn

DEFAULT_OMEGA = 150.0
"""Triple closed-loop pole [rad/s]: the decay rate every method of the comparison is
designed for (the T-S loop design's ``alpha``, ``etv_design.synthesis.LOOP_DESIGN``). On the
ITAE sweep of :func:`tune_omega` (docs/BASELINES.md) it is within 10 % of the best
value (200 rad/s) with two thirds of its voltage noise at rest; by 300 rad/s the
sampled loop with the sensor's noise falls apart."""


DERIVATIVE_FILTER_N = 10.0


DEFAULT_FRICTION_BAND = 0.01
"""[rad] error below which the friction compensation is proportional (no chatter at rest)."""


@dataclass(frozen=True)
class PIDDesign:
    """Gains and feedforward terms of the PID baseline (all in V, rad, s)."""

    omega: float
    kp: float
    ki: float
    kd: float
    tf: float
    a21: float
    av: float
    b: float
    lam: float
    mu: float
    theta0: float
    v_supply: float
    setpoint_weight: float = 1.0
    friction_band: float = DEFAULT_FRICTION_BAND

    def feedforward(self, y_d: float) -> float:
        """Static voltage that holds the plate at ``y_d`` against the spring and preload."""
        return -(self.a21 * (y_d - self.theta0) - self.lam * sgn(y_d - self.theta0)) / self.b

    def friction_compensation(self, e: float) -> float:
        return self.mu / self.b * min(max(e / self.friction_band, -1.0), 1.0)

    def closed_loop_poles(self) -> np.ndarray:
        """Roots of ``s^3 + (b kd - av) s^2 + (b kp - a21) s + b ki`` (filter neglected)."""
        return np.roots(
            [1.0, self.b * self.kd - self.av, self.b * self.kp - self.a21, self.b * self.ki]
        )


def design_pid(
    params="dv-e5",
    omega: float = DEFAULT_OMEGA,
    friction_band: float = DEFAULT_FRICTION_BAND,
    weight: float | None = None,
) -> PIDDesign:
    """Pole placement of a triple pole at ``-omega`` on the reduced model of ``params``."""
    p = as_parameter_set(params).reduced()
    if not (isinstance(omega, (int, float)) and math.isfinite(omega)):
        raise ParameterError(f"omega must be a finite number, got {omega!r}")
    if 3.0 * omega <= -p.av:
        raise ParameterError(
            f"omega must exceed -av / 3 = {-p.av / 3:.4g} rad/s (the open loop's "
            f"damping already gives more), got {omega!r}"
        )
    if not (math.isfinite(friction_band) and friction_band > 0.0):
        raise ParameterError(f"friction_band must be > 0, got {friction_band!r}")
    if p.b <= 0.0:
        raise ParameterError(f"the input gain b must be > 0 for this PID, got {p.b:.4g}")
    kd = (3.0 * omega + p.av) / p.b
    kp = (3.0 * omega**2 + p.a21) / p.b
    ki = omega**3 / p.b
    if kp <= 0.0:
        raise ParameterError(f"omega={omega!r} gives kp = {kp:.4g} <= 0")
    return PIDDesign(
        omega=float(omega),
        kp=kp,
        ki=ki,
        kd=kd,
        tf=kd / kp / DERIVATIVE_FILTER_N,
        a21=p.a21,
        av=p.av,
        b=p.b,
        lam=p.lam,
        mu=p.mu,
        theta0=p.x10,
        v_supply=p.v_supply,
        setpoint_weight=(ki / omega + p.a21 / p.b) / kp if weight is None else float(weight),
        friction_band=float(friction_band),
    )
