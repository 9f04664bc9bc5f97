"""The throttle-body plant core: model (8) with stiction, limp-home detent and hard stops.

State: plate angle ``theta`` [rad], plate velocity ``omega`` [rad/s], armature
current ``current`` [A]. With plate-side constants (gear folded in)::

    theta' = omega + D1 d
    J omega' = Kt i - B omega - Fs sgn(omega) - m1 (theta - theta0)
               - D sgn(theta - theta0) + tau_load + J D2 d
    L i' = u - R i - Kv omega,        u = clip(command, -v_supply, v_supply)

``d`` is the paper's unknown input along ``D = (D1, D2)`` (reduced coordinates);
``D1 d`` moves only a free plate (stiction holds a resting one against it), the
torque ``J D2 d`` acts on both. The step perturbation (a knock, a step in ``d``, or
the old displacement named ``teleport``) is :mod:`etv_plant.disturbance`.

Integration: each control period is split into equal sub-steps of at most
``max_substep``. Between switching events the model is linear with a constant
forcing, so every sub-step is the exact zero-order-hold solution
(``expm`` of the augmented matrix). Switching is handled as a hybrid system
(Karnopp): when the velocity reaches zero the plate sticks if the net torque
lies inside the friction band; at theta0 the spring preload is set-valued, so
a slow plate is captured there (the limp-home detent) while
``|Kt i + tau_load| <= D + Fs``; at a hard stop the plate stops dead (velocity
zeroed, no penetration) and stays while the net torque presses it there.
While stuck only the current evolves, again exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams
from etv_plant.disturbance import StepPerturbation, check_step
from etv_plant.noise import Gaussian
from etv_plant.power_stage import PowerStage

BREAKAWAY_SPLIT = 32
"""A sub-step in which the plate breaks away is finished in pieces of h / 32 (the
breakaway instant is then placed within h / 64, under 1 us; with h / 8 the 10 s
solve_ivp comparison grew from 5.6e-5 to 9.9e-5 rad)."""

CAPTURE_VELOCITY = 0.05
"""[rad/s] below this speed a plate crossing theta0 is captured by the detent
when the preload can hold it (its overshoot is then below 1e-6 rad)."""


@dataclass(frozen=True)
class Disturbances:
    """Unknown inputs of the plant.

    * ``d_std``: standard deviation of the paper's white Gaussian ``d(t)``,
      drawn once per control period and held over it (band-limited white noise),
      entering along ``d_direction = (D1, D2)`` (the paper's ``1e3 [1, 1]``).
    * ``step_kind``/``step_time``/``step_amplitude``/``step_width``: the step
      perturbation (:mod:`etv_plant.disturbance`): a ``knock`` (torque pulse,
      amplitude = angular impulse [N m s] over ``step_width`` s), an
      ``unknown-input`` step in ``d``, or a ``teleport`` (displacement [rad]).
      Disabled when ``step_amplitude == 0``.
    * ``load_torque`` from ``load_time`` on: a physical torque on the plate
      (airflow), positive opening.
    """

    d_std: float = 0.0
    d_direction: tuple[float, float] = (1e3, 1e3)
    seed: int = 0
    step_time: float = 6.0
    step_amplitude: float = 0.0
    step_kind: str = ""  # required with a non-zero step_amplitude
    step_width: float = 1e-3
    load_torque: float = 0.0
    load_time: float = 0.0

    def __post_init__(self):
        check_step(self.step_kind, self.step_width, self.step_amplitude)
        for name in ("d_std", "step_time", "step_amplitude", "load_torque", "load_time"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(f"{name} must be finite, got {getattr(self, name)!r}")
        if self.d_std < 0.0:
            raise ParameterError(f"d_std must be >= 0, got {self.d_std!r}")
        try:
            direction = tuple(float(v) for v in self.d_direction)
        except (TypeError, ValueError):
            direction = ()
        if len(direction) != 2 or not all(math.isfinite(v) for v in direction):
            raise ParameterError(
                f"d_direction must be two finite numbers, got {self.d_direction!r}"
            )
        object.__setattr__(self, "d_direction", direction)


@dataclass(frozen=True)
class Sensor:
    """Angle sensor: additive white Gaussian noise, then quantisation."""

    noise_std: float = 0.0  # rad
    resolution: float = 0.0  # rad per count, 0 = ideal
    seed: int = 1

    def __post_init__(self):
        for name in ("noise_std", "resolution"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0.0:
                raise ParameterError(f"{name} must be finite and >= 0, got {v!r}")


class PlantOutput(NamedTuple):
    """What the plant reports at one instant."""

    angle_measured: float
    theta: float
    omega: float
    current: float
    voltage_applied: float
    disturbance: float


class ThrottlePlant:
    """Fixed-step simulator of one throttle body; ``step(dt, voltage)`` then ``sample()``."""

    def __init__(
        self,
        params: PhysicalParams,
        disturbances: Disturbances = Disturbances(),
        sensor: Sensor = Sensor(),
        theta_init: float | None = None,
        max_substep: float = 5e-5,
    ):
        if not (math.isfinite(max_substep) and max_substep > 0.0):
            raise ParameterError(f"max_substep must be > 0, got {max_substep!r}")
        self.p = params
        self.dist = disturbances
        self.sensor = sensor
        self.max_substep = max_substep
        theta = params.theta0 if theta_init is None else float(theta_init)
        if not (math.isfinite(theta) and params.theta_min <= theta <= params.theta_max):
            raise ParameterError(
                f"theta_init ({theta_init!r}) must lie within [theta_min, theta_max]"
            )
        self.t = 0.0
        self.theta = theta
        self.omega = 0.0
        self.current = 0.0
        self.voltage_applied = 0.0
        self.disturbance = 0.0
        self.stuck = True
        self.rejected_commands = 0
        self._dir = 0.0
        self._step = StepPerturbation(
            disturbances.step_kind,
            disturbances.step_time,
            disturbances.step_amplitude,
            disturbances.step_width,
        )
        self._d_rng = Gaussian(disturbances.seed)
        self._sensor_rng = Gaussian(sensor.seed)
        self._zoh_cache: dict[float, tuple] = {}
        self.power_stage = PowerStage(params.v_supply, params.Kv)

    # -- public ---------------------------------------------------------------
    def step(self, dt: float, voltage: float) -> None:
        """Advance by ``dt`` seconds with ``voltage`` held (zero-order hold).

        ``dt == 0`` holds the state; a negative or non-finite ``dt`` raises
        ``ValueError``; a non-finite voltage applies 0 V (the driver's safe
        state) and is counted in ``rejected_commands``. The command reaches the
        motor through :attr:`power_stage` (drive, brake or off).
        """
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        if dt == 0.0:
            return
        if not math.isfinite(voltage):
            self.rejected_commands += 1
            voltage = 0.0
        p = self.p
        u = self.power_stage.fixed_voltage(voltage)
        self.voltage_applied = u
        self.disturbance = (
            self._d_rng.draw(self.dist.d_std) if self.dist.d_std > 0.0 else 0.0
        ) + self._step.unknown_input(self.t, dt)
        jump = self._step.displacement(self.t, dt)
        if jump:
            self.theta = min(max(self.theta + jump, p.theta_min), p.theta_max)
            self.stuck = False
            self._dir = 0.0
        n = max(1, math.ceil(dt / self.max_substep - 1e-9))
        h = dt / n
        tau_load = self.dist.load_torque if self.t + 0.5 * dt >= self.dist.load_time else 0.0
        tau_load += self._step.torque(self.t, dt)
        if u is None:
            self._steps_open(n, h, tau_load)
        else:
            i = 0
            while i < n:
                if self.stuck:
                    i += self._rest(n - i, h, u, tau_load)
                else:
                    self._substep_free(h, u, tau_load)
                    i += 1
        self.t += dt

    def _steps_open(self, n: int, h: float, tau_load: float) -> None:
        """``n`` sub-steps with the bridge off; ``voltage_applied`` is their mean."""
        stage, total = self.power_stage, 0.0
        for _ in range(n):
            before = self.current
            u = stage.terminal_voltage(before, self.omega)
            total += u
            if self.stuck:
                self._substep_stuck(h, u, tau_load)
            else:
                self._substep_free(h, u, tau_load)
            self.current = stage.settle(before, self.current, self.omega)
        self.voltage_applied = total / n

    def sample(self) -> PlantOutput:
        """The current outputs; draws one sensor-noise sample."""
        y = self.theta
        if self.sensor.noise_std > 0.0:
            y += self._sensor_rng.draw(self.sensor.noise_std)
        if self.sensor.resolution > 0.0:
            y = round(y / self.sensor.resolution) * self.sensor.resolution
        return PlantOutput(
            y, self.theta, self.omega, self.current, self.voltage_applied, self.disturbance
        )

    # -- dynamics -------------------------------------------------------------
    def _zoh(self, h: float):
        """Exact ZOH matrices (Phi, Gamma) of the free linear dynamics for step ``h``."""
        cached = self._zoh_cache.get(h)
        if cached is None:
            p = self.p
            a = np.array(
                [
                    [0.0, 1.0, 0.0],
                    [-p.m1 / p.J, -p.B / p.J, p.Kt / p.J],
                    [0.0, -p.Kv / p.L, -p.R / p.L],
                ]
            )
            m = np.zeros((6, 6))
            m[:3, :3] = a
            m[:3, 3:] = np.eye(3)
            e = expm(m * h)
            cached = (tuple(map(tuple, e[:3, :3])), tuple(map(tuple, e[:3, 3:])))
            self._zoh_cache[h] = cached
        return cached

    def _band(self) -> tuple[float, float]:
        """Range of the external torque inside which a resting plate stays put [N m]."""
        p, th = self.p, self.theta
        if th >= p.theta_max:
            return p.D - p.Fs, math.inf
        if th <= p.theta_min:
            return -math.inf, p.Fs - p.D
        if th == p.theta0:
            return -(p.D + p.Fs), p.D + p.Fs
        preload = math.copysign(p.D, th - p.theta0)
        return preload - p.Fs, preload + p.Fs

    def _offset(self, tau_load: float) -> float:
        """Torque on a resting plate except motor, preload and friction [N m]."""
        p = self.p
        return (
            tau_load
            + p.J * self.dist.d_direction[1] * self.disturbance
            - p.m1 * (self.theta - p.theta0)
        )

    def _edges(self, tau_load: float) -> tuple[float, float, float]:
        """``(lo, hi, offset)``: :meth:`_band` and :meth:`_offset`, which stay while the
        plate rests (they depend on the angle and d(t), not on the current)."""
        lo, hi = self._band()
        return lo, hi, self._offset(tau_load)

    def _try_breakaway(self, tau_load: float, edges: tuple | None = None) -> bool:
        """Stick (False) or leave rest in the direction of the net torque (True);
        ``edges``: :meth:`_edges` if known."""
        lo, hi, offset = edges or self._edges(tau_load)
        tau = self.p.Kt * self.current + offset
        if lo <= tau <= hi:
            self.omega = 0.0
            self.stuck = True
            return False
        self.stuck = False
        self._dir = 1.0 if tau > hi else -1.0
        return True

    def _clamp_to_stops(self) -> bool:
        p = self.p
        if self.theta >= p.theta_max or self.theta <= p.theta_min:
            self.theta = min(max(self.theta, p.theta_min), p.theta_max)
            self.omega = 0.0
            return True
        return False

    def _rest(self, count: int, h: float, u: float, tau_load: float) -> int:
        """A resting plate over up to ``count`` sub-steps of ``h`` at once (while it rests,
        only the current moves, exactly: d(t) does not move a plate that stiction holds);
        returns the sub-steps done. Stops short of the sub-step in which the plate breaks
        away: that one goes on its own."""
        p = self.p
        k = count
        edges = self._edges(tau_load)
        lo, hi, offset = edges
        timing = None
        if not lo <= p.Kt * self.current + offset <= hi:
            k = 1  # already beyond the band (a knock's torque): breaks away in this sub-step
        if k > 1:
            timing = self._breakaway_time(k * h, u, edges)
            if timing[0] < k * h:
                k, timing = int(timing[0] / h), None
        if k <= 1:
            self._substep_stuck(h, u, tau_load, edges)
            return 1
        self._substep_stuck(k * h, u, tau_load, edges, timing)
        return k

    def _breakaway_time(self, h: float, u: float, edges: tuple[float, float, float]):
        """``(s, i_inf, i_lim)``: when within ``h`` the current of a resting plate reaches
        the edge ``i_lim`` of the band it moves toward (``s = h``: not within ``h``)."""
        p = self.p
        i_inf = u / p.R
        lo, hi, offset = edges
        i_lim = (hi - offset) / p.Kt if i_inf > self.current else (lo - offset) / p.Kt
        s = h
        if (
            math.isfinite(i_lim)
            and i_inf != i_lim
            and (i_inf - i_lim) * (i_lim - self.current) >= 0.0
        ):
            s = min(h, p.L / p.R * math.log((self.current - i_inf) / (i_lim - i_inf)))
        return s, i_inf, i_lim

    def _substep_stuck(
        self, h: float, u: float, tau_load: float, edges: tuple | None = None, timing=None
    ) -> None:
        """Resting plate: the current rises exactly; break away at the exact instant
        (``edges``, ``timing``: :meth:`_edges` and :meth:`_breakaway_time` if known)."""
        p = self.p
        edges = edges or self._edges(tau_load)
        s, i_inf, i_lim = timing or self._breakaway_time(h, u, edges)
        self.current = i_inf + (self.current - i_inf) * math.exp(-p.R * s / p.L)
        if s < h:
            self.current = i_lim
            self.stuck = False
            self._dir = 1.0 if i_inf > i_lim else -1.0
            # the rest of the sub-step in BREAKAWAY_SPLIT pieces, rounded, so only a few
            # step lengths (h, h / 32, rarely smaller) ever need a matrix exponential
            piece = h / BREAKAWAY_SPLIT
            for _ in range(round((h - s) / piece)):
                if self.stuck:
                    self._substep_stuck(piece, u, tau_load)
                else:
                    self._substep_free(piece, u, tau_load)
        else:
            self._try_breakaway(tau_load, edges)

    def _substep_free(self, h: float, u: float, tau_load: float) -> None:
        p = self.p
        if self.omega == 0.0 and self._dir == 0.0 and not self._try_breakaway(tau_load):
            self._substep_stuck(h, u, tau_load)
            return
        s_w = math.copysign(1.0, self.omega) if self.omega != 0.0 else self._dir
        dth = self.theta - p.theta0
        s_th = math.copysign(1.0, dth) if dth != 0.0 else s_w
        d = self.disturbance
        c0 = self.dist.d_direction[0] * d
        c1 = (p.m1 * p.theta0 - p.D * s_th - p.Fs * s_w + tau_load) / p.J + self.dist.d_direction[
            1
        ] * d
        c2 = u / p.L
        (f0, f1, f2), (g0, g1, g2) = self._zoh(h)
        z0, z1, z2 = self.theta, self.omega, self.current
        self.theta = f0[0] * z0 + f0[1] * z1 + f0[2] * z2 + g0[0] * c0 + g0[1] * c1 + g0[2] * c2
        self.omega = f1[0] * z0 + f1[1] * z1 + f1[2] * z2 + g1[0] * c0 + g1[1] * c1 + g1[2] * c2
        self.current = f2[0] * z0 + f2[1] * z1 + f2[2] * z2 + g2[0] * c0 + g2[1] * c1 + g2[2] * c2
        self._dir = 0.0
        if self._clamp_to_stops():
            self.stuck = True
            self._try_breakaway(tau_load)
            return
        new_dth = self.theta - p.theta0
        if (
            new_dth * s_th < 0.0
            and abs(self.omega) < CAPTURE_VELOCITY
            and abs(p.Kt * self.current + self._offset(tau_load) + p.m1 * new_dth) <= p.D + p.Fs
        ):
            self.theta = p.theta0  # captured by the limp-home detent
            self.omega = 0.0
            self.stuck = True
            self._try_breakaway(tau_load)
            return
        if self.omega * s_w <= 0.0:  # velocity reached zero: stick or reverse
            lo, hi = self._band()
            if lo <= p.Kt * self.current + self._offset(tau_load) <= hi:
                self.omega = 0.0
                self.stuck = True
