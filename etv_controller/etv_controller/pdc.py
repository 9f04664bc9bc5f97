"""The PDC controller core: ``update(dt, x_hat, y_d) -> u``.

Strategies:

* ``tracking`` (default), a 2-DOF law:
  ``u = sat( -sum h_i K_i (x_hat - x_ref) + u_ff + u_fc + z )`` with
  ``x_ref = (y_d, r')``; ``r'``, ``r''`` are the reference's derivatives
  (:mod:`etv_controller.reference_ff`; 0 on steps). ``u_ff`` inverts the model along
  the reference, ``u_ff = (r'' - av r' - a21 (y_d - x10) - sum h_i f_i,2) / b``, with
  the weights at ``(x_hat_1, r')``: the preload where the plate is, the friction in
  the reference's direction of motion (the noisy velocity estimate is not used: its
  sign chatters by ``mu/b = 1.1 V`` at rest). At rest (``r' = 0``) ``u_fc`` pushes
  through stiction towards the reference, ``(mu/b) sat(e / friction_band)``.
  ``z`` is integral action on ``e = y_d - x_hat_1`` with conditional integration
  (only inside ``integral_zone``, while unsaturated, and, for a reference at rest,
  only once the plate has stopped: no windup on the approach); reset on every
  reference edge and outside the zone. While the angle rests (same test) under a
  reference at rest, the velocity feedback and premise use the angle's rate over the
  window instead of the estimate, which drifts at rest when the plant is off design.
  Feedback, feed-forward and friction compensation are scaled down by a ratio learned at
  holds when the body needs less voltage than the model (a stronger motor:
  :mod:`etv_controller.static_gain`); the friction compensation also by a scale a plate
  that hunts around its set point cuts (:mod:`etv_controller.hunting`). With ``adapt``
  the law estimates the body online
  (:mod:`etv_controller.body_estimate`) and uses the estimate in the feed-forward
  (``a21, av, b, c``, the preload at the estimated limp-home side), the friction
  compensation (``mu / b``), the feedback's scale (``b / b_hat``: the certified ``b K``)
  and the NUIO's velocity bias it predicts (:mod:`etv_controller.velocity_bias`);
  deviations within the nominal body's scatter (``USE_DEADBAND``) are ignored.
  Towards a reference at rest, outside the certified box, the feedback's angle error is cut
  to where the body's own braking curve lies when that is the earlier point to brake
  (:mod:`etv_controller.braking`).
  Farther than ``eso_zone`` from the reference the velocity feedback and premise use
  the velocity of an extended-state observer whose third state absorbs the lumped torque
  error (:mod:`etv_controller.torque_observer`): the NUIO's drifts when the plant is off
  design and brakes a knocked plate on a phantom velocity. Its model takes the body
  estimate's ``b`` (not dead-banded): with the design's, a motor weaker than it takes the
  braking command for more torque than it gives, and the observer read a braking plate
  slow until its third state caught up (a weak motor's approach braked late).
  Within ``eso_zone`` (``eso_near``) the velocity is the lesser of the NUIO's and the
  observer's where both have one sign and the observer's lies within the certified box's
  speed (both read a weak motor's small move fast: the NUIO integrates the torque error at
  its fixed pole, the observer until its ``d`` has caught up), and towards a reference at
  rest the law adds to the friction compensation the push the observer shows the body
  lacks while the plate slides towards it (:mod:`etv_controller.torque_deficit`).
  See ``docs/CONTROL.md`` for the derivation from (12), (20) and (21).
* ``paper``: the paper's law (20), ``u = -sum h_i (K_i x_hat + y_d)``, kept so
  users can see that it does not make the angle follow ``y_d``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from etv_controller.body_estimate import STUCK, BodyEstimate
from etv_controller.braking import BrakingCurve
from etv_controller.hunting import HuntingGuard
from etv_controller.reference_ff import ReferenceDerivatives
from etv_controller.static_gain import StaticGain
from etv_controller.torque_deficit import TorqueDeficit
from etv_controller.torque_observer import TorqueObserver
from etv_controller.velocity_bias import VelocityBias
from etv_core.errors import ParameterError
from etv_core.parameters import as_parameter_set
from etv_core.ts_model import sgn as _sgn
from etv_design.pid_design import DEFAULT_OMEGA
from etv_design.synthesis import LOOP_DESIGN

PDC_STRATEGIES = ("tracking", "paper")
REST_WINDOW = 5
"""[ticks] the window over which the tracking law judges the plate at rest (integrator)."""
EDGE_HOLDOFF = 10
"""[ticks] after a reference edge the integrator waits this long before it may judge the
plate at rest (the plate needs 2-3 ticks to break away: current rise L/R = 1 ms)."""


VELOCITY_SIGN = 0.3
"""[rad/s] below this corrected velocity the body estimate takes the plate's sign as 0."""


BIAS_DEADBAND = 0.05
"""Relative distance of the estimated b and av from nominal that the velocity-bias
prediction ignores (their scatter on the nominal body is 1-2 %)."""


USE_DEADBAND = (0.12, 0.08, 0.03, 0.08, 0.03)
"""Relative distances of the estimated (a21, lam, av, mu, b) from nominal that the law
ignores: their scatter on the nominal body (a21 up to 9 %, lam and mu 2-6 %, av and b 1-2 %)."""


def _beyond(x: float, tol: float) -> float:
    """``x`` with ``+-tol`` taken off (0 within)."""
    return x - tol if x > tol else (x + tol if x < -tol else 0.0)


def _offset(weights, lam: float, mu: float) -> float:
    """``sum h_i f_i,2``: the rules' offsets ``-lam s1 - mu s2`` (``RULE_SIGNS``) blended
    by ``weights``."""
    w0, w1, w2, w3 = weights
    return -lam * (w1 + w3 - w0 - w2) - mu * (w2 + w3 - w0 - w1)


STRATEGIES = PDC_STRATEGIES + ("switched-uio", "pid")
"""Every controller strategy; the last two are the baselines (``etv_controller.strategies``)."""


@dataclass(frozen=True)
class ControllerConfig:
    """Tuning of the PDC core beyond the LMI gains."""

    strategy: str = "tracking"
    ki: float = 10000.0  # integral gain [V/(rad s)]
    integral_zone: float = 0.05  # |y_d - x_hat_1| below which the integrator runs [rad]
    rest_speed: float = 0.5  # T-S law: integrate only while |x_hat_1 rate over 5 ticks| < this
    friction_band: float = 5e-4  # |e| over which friction compensation ramps in [rad], 0 = off
    reference_feedforward: bool = True  # feed the reference's velocity and acceleration forward
    v_supply: float = 12.0  # saturation [V]
    fallback_ticks: int = 10  # consecutive rejected ticks before the safe 0 V command
    gain_rate: float = 0.8  # T-S law: step of the learned motor-gain ratio per hold, 0 = off
    gain_deadband: float = 0.05  # the learned ratio's distance from 1 ignored (friction scatter)
    hunt_cut: float = 0.7  # T-S law: compensation's factor per hunt reversal (default), 1 = off
    adapt: bool = True  # T-S law: estimate the body's coefficients online and use them
    eso_bandwidth: float = 300.0  # T-S law: torque observer's triple pole [1/s], 0 = off
    eso_zone: float = 0.01  # T-S law: |y_d - x_hat_1| beyond which its velocity is used [rad]
    eso_near: bool = True  # T-S law: within eso_zone, the observer's lesser velocity and deficit
    pid_omega: float = DEFAULT_OMEGA  # strategy pid: triple closed-loop pole [rad/s] (pid_design)

    def __post_init__(self):
        if (
            isinstance(self.fallback_ticks, bool)
            or not isinstance(self.fallback_ticks, int)
            or self.fallback_ticks < 1
        ):
            raise ParameterError(
                f"fallback_ticks must be an integer >= 1, got {self.fallback_ticks!r}"
            )
        if self.strategy not in STRATEGIES:
            raise ParameterError(
                f"strategy must be one of {', '.join(STRATEGIES)}, got {self.strategy!r}"
            )
        for name in ("reference_feedforward", "adapt", "eso_near"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"{name} must be true or false, got {getattr(self, name)!r}")
        for name in (
            "ki",
            "integral_zone",
            "friction_band",
            "rest_speed",
            "v_supply",
            "gain_rate",
            "gain_deadband",
            "hunt_cut",
            "eso_bandwidth",
            "eso_zone",
        ):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v < 0
            ):
                raise ParameterError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.v_supply <= 0:
            raise ParameterError("v_supply must be > 0")
        if not 0.0 < self.hunt_cut <= 1.0:
            raise ParameterError(f"hunt_cut must be within (0, 1], got {self.hunt_cut!r}")
        if self.gain_rate > 1:
            raise ParameterError(f"gain_rate must be within [0, 1], got {self.gain_rate!r}")
        if isinstance(self.pid_omega, bool) or not (
            isinstance(self.pid_omega, (int, float))
            and math.isfinite(self.pid_omega)
            and self.pid_omega > 0
        ):
            raise ParameterError(f"pid_omega must be a finite number > 0, got {self.pid_omega!r}")


def conditional_integral(z: float, e: float, u: float, dt: float, config) -> float:
    """The integrator after one tick: integrates ``e`` only inside ``integral_zone`` and
    while ``u`` is not saturated (anti-windup), resets outside the zone."""
    if abs(e) >= config.integral_zone:
        return 0.0
    if abs(u) < config.v_supply:
        return z + config.ki * e * dt
    return z


class PDCController:
    """Estimated-state feedback blended by the T-S weights, eq. (21)."""

    def __init__(self, gains, config: ControllerConfig = ControllerConfig()):
        if config.strategy not in PDC_STRATEGIES:
            raise ParameterError(
                f"PDCController runs {', '.join(PDC_STRATEGIES)}, not "
                f"{config.strategy!r} (see etv_controller.strategies)"
            )
        if config.strategy == "tracking" and gains.variant != "offset":
            raise ParameterError(
                "the tracking strategy needs gains designed on the 'offset' "
                f"model (got {gains.variant!r}); use strategy 'paper'"
            )
        self.gains = gains
        self.config = config
        self._membership = gains.membership_functions()
        self._K = np.asarray(gains.K, dtype=float)[:, 0, :]  # (r, n)
        self._k = tuple((float(k1), float(k2)) for k1, k2 in self._K)
        plate = gains.reduced_params()
        self._x10 = plate.x10
        self._mu = plate.mu
        self._a21 = float(gains.A[0, 1, 0])
        self._av = float(gains.A[0, 1, 1])
        self._b = float(gains.B[0, 1, 0])
        vs = config.v_supply
        self._ref = ReferenceDerivatives(abs(self._b) * vs, abs(self._b * vs / self._av))
        self._braking = BrakingCurve(gains, vs, LOOP_DESIGN["region"][0])
        self._box_speed = LOOP_DESIGN["region"][1]  # [rad/s] the certified box's speed bound
        self._angles: deque = deque(maxlen=REST_WINDOW + 1)
        self._since_edge = EDGE_HOLDOFF
        self.z = 0.0
        self.u = 0.0
        self.rejected = 0
        self._gain = StaticGain(config.gain_rate, config.gain_deadband)
        self._hunt = HuntingGuard(config.hunt_cut)
        self._deficit = TorqueDeficit()
        self._hold: tuple[float, bool] | None = None  # (static feed-forward, a hold to learn
        # from) of the last tick
        self._lam = plate.lam
        self._est: BodyEstimate | None = None
        if config.adapt and config.strategy == "tracking":
            nominal = (self._a21, self._lam, self._av, self._mu, self._b, 0.0)
            body = as_parameter_set(gains.params)  # the current's lag L/R
            self._est = BodyEstimate(nominal, self._x10, body.L / body.R)
        self._bias = VelocityBias(self._av - 1.0)
        self._last: tuple[float, float, float] | None = None  # (x1, x2, x_hat_2) of last tick
        self._theta: tuple[float, ...] | None = None  # the body estimate _uses was made for
        self._eso = (
            TorqueObserver.for_gains(gains, config.eso_bandwidth)
            if config.eso_bandwidth > 0.0
            else None
        )

    def _gain_times(self, x1: float, x2: float, e1: float, e2: float) -> float:
        """``sum h_i(x) K_i e`` in plain floats (rules of weight 0 skipped)."""
        acc = 0.0
        for w, (k1, k2) in zip(self._membership.weights2(x1 - self._x10, x2), self._k):
            if w:
                acc += w * (k1 * e1 + k2 * e2)
        return acc

    def _preload(self, x1: float) -> float:
        """``sum h_i(x1 - x10, 0) f_i,2`` of the nominal model: the preload where the plate
        is (at zero velocity the friction offsets cancel)."""
        return _offset(self._membership.weights2(x1 - self._x10, 0.0), self._lam, self._mu)

    def reset(self) -> None:
        self.z = 0.0
        self.u = 0.0
        self._gain.g = 1.0
        self._hunt.edge()
        self._deficit.edge()
        self._hold = None
        self._ref.reset()
        self._braking.reset()
        self._angles.clear()
        self._bias.beta = 0.0
        self._last = None
        if self._est is not None:
            self._est.reset()
        if self._eso is not None:
            self._eso.x = None

    def _at_rest(self, x1: float, dt: float) -> bool:
        """The angle moved less than ``rest_speed`` over the last REST_WINDOW ticks (the
        measured angle's rate: the velocity estimate is biased under model mismatch)."""
        self._angles.append(x1)
        if len(self._angles) <= REST_WINDOW or dt <= 0.0:
            return False
        return abs(self._angles[-1] - self._angles[0]) < self.config.rest_speed * REST_WINDOW * dt

    def _adapt(self, dt: float, x1: float, x2: float) -> tuple[float, ...]:
        """Feed the body estimate this tick's angle and the last command, advance the
        predicted NUIO velocity bias; the coefficients ``(a21, lam, av, mu, b, c)``."""
        est = self._est
        if est is None:
            return (self._a21, self._lam, self._av, self._mu, self._b, 0.0)
        v = x2 + self._bias.beta
        est.update(dt, x1, self.u, _sgn(v) if abs(v) > VELOCITY_SIGN else 0.0)
        theta = est.solve()
        if theta is not self._theta:
            self._theta, self._uses = theta, self._deadbands(theta)
        kb, kav, ka21, klam, used = self._uses
        if self._last is not None and dt > 0.0:  # the model error over the last period
            y, w, w_nuio = self._last
            delta = (
                kb * est.u_mean
                + kav * w
                + ka21 * (y - self._x10)
                - klam * _sgn(y - est.x10_hat)
                + self._lam * _sgn(y - self._x10)
                + self._mu * (_sgn(w_nuio) - _sgn(w))
            )
            self._bias.update(dt, delta)
        return used

    def _deadbands(self, theta: tuple[float, ...]) -> tuple:
        """For the estimate ``theta``: the velocity bias's factors of the command, the
        velocity, the angle and the preload's sign (``BIAS_DEADBAND``), and the
        coefficients the law uses (``USE_DEADBAND``)."""
        a21, lam, av, mu, b, c = theta
        db, tol = BIAS_DEADBAND, USE_DEADBAND
        return (
            _beyond(b - self._b, db * self._b),
            _beyond(av - self._av, db * -self._av),
            _beyond(a21 - self._a21, 2 * db * -self._a21),
            self._lam + _beyond(lam - self._lam, 2 * db * self._lam),
            (
                self._a21 + _beyond(a21 - self._a21, tol[0] * -self._a21),
                self._lam + _beyond(lam - self._lam, tol[1] * self._lam),
                self._av + _beyond(av - self._av, tol[2] * -self._av),
                self._mu + _beyond(mu - self._mu, tol[3] * self._mu),
                self._b + _beyond(b - self._b, tol[4] * self._b),
                c,
            ),
        )

    def update(self, dt: float, x_hat, y_d: float) -> float:
        """The voltage command for this tick; holds on ``dt == 0`` only the integrator.

        A negative or non-finite ``dt`` raises; a non-finite estimate or
        reference is rejected (counted) and the last command is held.
        """
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        x1, x2 = float(x_hat[0]), float(x_hat[1])
        if not (math.isfinite(x1) and math.isfinite(x2) and math.isfinite(y_d)):
            self.rejected += 1
            return self.u
        vs = self.config.v_supply
        if self.config.strategy == "paper":
            u = -(self._gain_times(x1, x2, x1, x2) + y_d)
            self.u = min(max(u, -vs), vs)
            return self.u
        a21, lam, av, mu, b, c = self._adapt(dt, x1, x2)
        x2_nuio, x2 = x2, x2 + self._bias.beta
        self._last = (x1, x2, x2_nuio)
        v, a = self._ref.update(dt, y_d)
        if self._ref.edge:  # a new set point: what the integrator held belonged to the last
            if self._hold is not None and self._hold[1]:
                self._gain.learn(self._hold[0], self.z)
            self.z = 0.0
            self._since_edge = 0
            self._braking.edge()
            self._hunt.edge()
            self._deficit.edge()
        self._since_edge += 1
        if not self.config.reference_feedforward:
            v, a = 0.0, 0.0
        resting = self._at_rest(x1, dt)
        window = self._angles
        self._hunt.update(
            y_d - x1, v == 0.0, len(window) > REST_WINDOW and max(window) - min(window) <= STUCK
        )
        near = abs(y_d - x1) <= self.config.eso_zone
        side = 1.0 if y_d > x1 else -1.0
        if self._eso is not None:
            if self._theta is not None:  # the torque per volt the body has shown so far
                self._eso.b = self._theta[4]
            self._eso.update(dt, x1, self.u, self._preload(x1))
            w = self._eso.x[1]
            if not near:  # far from the set point: unbiased velocity
                x2 = w
            elif self.config.eso_near:  # the lesser velocity, if within the certified box
                if w * x2 > 0.0 and abs(w) < min(abs(x2), self._box_speed):
                    x2 = w
                if v == 0.0:
                    self._deficit.update(side, w, self._eso.x[2], mu, b)
        if resting and v == 0.0:  # the angle's own rate: the NUIO's drifts at rest off design
            x2 = (self._angles[-1] - self._angles[0]) / (REST_WINDOW * dt)
        self._braking.track(dt, self.u)
        e1 = y_d - x1 if v != 0.0 else self._braking.error(y_d - x1, x2, y_d, dt)
        u_fb = -self._gain_times(x1, x2, -e1, x2 - v) * self._b / b
        x10 = self._x10 if self._est is None else self._est.x10_hat
        # the preload where the plate is, friction along r'
        f2 = _offset(self._membership.weights2(x1 - x10, v), lam, mu)
        u_ff = (a - av * v - a21 * (y_d - self._x10) - f2 - c) / b
        self._hold = (
            u_ff,
            v == 0.0 and resting and self._gain.informative(y_d - x1, y_d - self._x10),
        )
        band = self.config.friction_band
        if v == 0.0 and band > 0.0:  # at rest the friction offsets cancel: push through stiction
            ramp = min(max((y_d - x1) / band, -1.0), 1.0)
            u_ff += self._hunt.scale * mu / b * ramp
            if near:  # and what the body has shown it needs beyond the model
                u_ff += self._deficit.push(side) * ramp
        u = self._gain.applied() * (u_fb + u_ff) + self.z
        rest = resting and self._since_edge > EDGE_HOLDOFF
        if rest or v != 0.0 or abs(y_d - x1) >= self.config.integral_zone:  # not on approach
            self.z = conditional_integral(self.z, y_d - x1, u, dt, self.config)
        self.u = min(max(u, -vs), vs)
        return self.u
