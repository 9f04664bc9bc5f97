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

from etv_plant.errors import ParameterError
from etv_plant.parameters import PhysicalParams, ReducedParams, load_parameter_set

DEFAULT_OMEGA = 150.0
"""Triple closed-loop pole [rad/s]: the decay rate every method of the comparison is
designed for (the T-S loop design's ``alpha``, ``ros_ws.gains.LOOP_DESIGN``). On the
ITAE sweep of :func:`tune_omega` (docs/BASELINES.md) it is within 10 % of the best
value (200 rad/s) with two thirds of its voltage noise at rest; by 300 rad/s the
sampled loop with the sensor's noise falls apart."""
DERIVATIVE_FILTER_N = 10.0
DEFAULT_FRICTION_BAND = 0.01
"""[rad] error below which the friction compensation is proportional (no chatter at rest)."""
TUNING_OMEGAS = (20.0, 40.0, 60.0, 80.0, 100.0, 150.0, 200.0, 300.0)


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
        return -(self.a21 * (y_d - self.theta0) - self.lam * _sgn(y_d - self.theta0)) / self.b

    def friction_compensation(self, e: float) -> float:
        return self.mu / self.b * min(max(e / self.friction_band, -1.0), 1.0)

    def closed_loop_poles(self) -> np.ndarray:
        """Roots of ``s^3 + (b kd - av) s^2 + (b kp - a21) s + b ki`` (filter neglected)."""
        return np.roots([1.0, self.b * self.kd - self.av, self.b * self.kp - self.a21,
                         self.b * self.ki])


def _sgn(v: float) -> float:
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def design_pid(params="dv-e5", omega: float = DEFAULT_OMEGA,
               friction_band: float = DEFAULT_FRICTION_BAND,
               weight: float | None = None) -> PIDDesign:
    """Pole placement of a triple pole at ``-omega`` on the reduced model of ``params``."""
    if isinstance(params, str):
        params = load_parameter_set(params)
    if not isinstance(params, (PhysicalParams, ReducedParams)):
        raise ParameterError(f"params must be a parameter set or its name, got {params!r}")
    p = params.reduced()
    if not (isinstance(omega, (int, float)) and math.isfinite(omega)):
        raise ParameterError(f"omega must be a finite number, got {omega!r}")
    if 3.0 * omega <= -p.av:
        raise ParameterError(f"omega must exceed -av / 3 = {-p.av / 3:.4g} rad/s (the open loop's "
                             f"damping already gives more), got {omega!r}")
    if not (math.isfinite(friction_band) and friction_band > 0.0):
        raise ParameterError(f"friction_band must be > 0, got {friction_band!r}")
    if p.b <= 0.0:
        raise ParameterError(f"the input gain b must be > 0 for this PID, got {p.b:.4g}")
    kd = (3.0 * omega + p.av) / p.b
    kp = (3.0 * omega**2 + p.a21) / p.b
    ki = omega**3 / p.b
    if kp <= 0.0:
        raise ParameterError(f"omega={omega!r} gives kp = {kp:.4g} <= 0")
    return PIDDesign(omega=float(omega), kp=kp, ki=ki, kd=kd,
                     tf=kd / kp / DERIVATIVE_FILTER_N, a21=p.a21, av=p.av, b=p.b, lam=p.lam,
                     mu=p.mu, theta0=p.x10, v_supply=p.v_supply,
                     setpoint_weight=(ki / omega + p.a21 / p.b) / kp if weight is None
                     else float(weight),
                     friction_band=float(friction_band))


class PIDController:
    """Discrete PID: ``update(dt, y, y_d) -> u``, on the measured angle ``y``.

    Forward-Euler integrator, backward-difference filtered derivative. ``config``
    (a :class:`etv_controller.pdc.ControllerConfig`) gives ``v_supply``; its T-S
    integrator settings do not apply. ``dt == 0`` (the first tick) only records ``y``.
    """

    def __init__(self, design: PIDDesign, config=None):
        self.design = design
        self.config = config
        self.integral = 0.0
        self.derivative = 0.0
        self._y_prev = None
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
        if self._y_prev is not None and dt > 0.0:
            a = d.tf / (d.tf + dt)
            self.derivative = a * self.derivative + d.kd * (1.0 - a) * (y - self._y_prev) / dt
        self._y_prev = y
        e = y_d - y
        vs = self.v_supply
        base = (d.feedforward(y_d) + d.friction_compensation(e)
                + d.kp * (d.setpoint_weight * (y_d - d.theta0) - (y - d.theta0))
                - self.derivative)
        u = base + self.integral
        if dt > 0.0:
            saturated = abs(u) >= vs
            if not saturated or _sgn(e) != _sgn(u):
                self.integral += d.ki * e * dt
                u = base + self.integral
        self.u = min(max(u, -vs), vs)
        return self.u


# --- tuning --------------------------------------------------------------------------

TUNING_PROFILE = ((0.0, 0.8), (0.4, 0.3), (0.8, 1.2), (1.2, 0.05))
"""(time [s], reference [rad]) steps of the tuning run (1.6 s): up, down, up across and
down to near the lower end. Not the report's PWM 0 <-> pi/2."""


def tuning_run(params: PhysicalParams, omega: float, profile=TUNING_PROFILE,
               duration: float = 1.6, dt: float = 1e-3, noise_std: float = 2e-4,
               resolution: float = 4e-4, seed: int = 7) -> dict:
    """Closed loop of the PID on the physical plant core over ``profile``; ITAE etc."""
    from etv_plant.plant import Sensor, ThrottlePlant
    plant = ThrottlePlant(params, sensor=Sensor(noise_std, resolution, seed),
                          theta_init=params.theta0)
    ctl = PIDController(design_pid(params, omega))
    times = np.array([t for t, _ in profile])
    refs = np.array([r for _, r in profile])
    n = int(round(duration / dt))
    u, itae, peak_over = 0.0, 0.0, 0.0
    volts = np.empty(n)
    for k in range(n):
        t = k * dt
        plant.step(dt if k else 0.0, u)
        s = plant.sample()
        i = int(np.searchsorted(times, t, side="right")) - 1
        r = refs[max(i, 0)]
        u = ctl.update(dt if k else 0.0, s.angle_measured, r)
        volts[k] = u
        itae += (t - times[max(i, 0)]) * abs(r - s.theta) * dt
        if i > 0:
            step = refs[i] - refs[i - 1]
            peak_over = max(peak_over, (s.theta - r) * math.copysign(1.0, step) / abs(step))
    return {"omega": float(omega), "itae": itae, "max_overshoot_pct": 100.0 * peak_over,
            "rest_voltage_std": float(np.std(volts[int(0.3 / dt):int(0.4 / dt)]))}


def tune_omega(params="dv-e5", omegas=TUNING_OMEGAS, **kwargs) -> tuple[float, list[dict]]:
    """The ``omega`` of ``omegas`` with the least ITAE on :func:`tuning_run`, and the sweep."""
    if isinstance(params, str):
        params = load_parameter_set(params)
    rows = [tuning_run(params, w, **kwargs) for w in omegas]
    best = min(rows, key=lambda r: r["itae"])
    return best["omega"], rows
