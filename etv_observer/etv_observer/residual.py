"""Sensor-fault detection from the observer's residual, debounced as an ECU does (pure core).

The residual of tick ``k`` compares the measured angle with the observer's
a-priori prediction of it, made from the estimate of the previous tick before
the new measurement is used::

    r_k = y_k - (x_hat_1,k-1 + n dt x_hat_2,k-1)

``n`` is the number of plant samples since the last update (1 in lockstep; in
realtime the observer's timer and the plant's drift, so 0 or 2 happen: with 0 the
plant has not sampled, its simulated time stood still; with 2 or more the observer
integrates over ``n dt``; the residual is judged only on ticks with ``n == 1`` after
a tick with ``n == 1``, so a process that was not scheduled in time is not taken
for a sensor fault). The
NUIO itself is no help a posteriori: with ``E = -(1, 1)`` its angle estimate is
the measurement plus a decaying transient, so ``y - x_hat_1`` tends to 0 for
any sensor signal.

A tick is *bad* when ``|r| > threshold``, when the angle is not finite (sensor
dropout) or outside the plate's travel widened by ``range_margin`` (range
check). An up/down counter (an ECU
debounce counter) adds ``increment`` per bad tick and takes ``decrement`` per
good one, never below 0; the fault is confirmed (``latched``: estimates withheld)
once it reaches ``limit``. A confirmed fault whose cause has gone heals after
``heal_ticks`` judged good ticks in a row (a dropout, a noise burst, a false alarm
under load: the estimates come back and the controller resumes); the
``max_confirmations``-th confirmation in one run latches it until restart
(``permanent``), as a production ECU keeps a recurring fault for the driving cycle,
so a sensor that is really broken does not make the loop cycle between fault and
control. A tick with no new sample, or one judged only irregularly (realtime
timing), is a communication matter, not the sensor's: it neither counts nor heals.

**Model error is not a sensor fault.** With ``E = -(1, 1)`` the residual is, up to
noise, ``dt (theta' - x_hat_2)``: the velocity estimate's error. A torque the model gets
wrong lies along ``B = (0, b)``, which ``D = 1e3 (1, 1)`` does not span, so the NUIO
cannot decouple it: its velocity estimate settles ``delta / (1 - av) = delta / 51.8 1/s``
off. With the limp-home angle 30 % off, a plate resting between the design's and the
body's limp-home angle feels the preload on the other side: ``delta = 2 lam = 377
rad/s^2``, 7.3 rad/s, a residual of 7 mrad on every tick at rest; a 9 V battery under a
12 V command gives 365 rad/s^2 (7.0 rad/s) during a full-voltage move, a motor constant
30 % off at 12 V 438 (8.5 rad/s). The monitor therefore judges ``r - dt beta``, where
``beta`` is a bounded estimate of that bias: a first-order follower of ``r / dt`` (time
constant ``bias_time``; each step's input clipped to ``threshold``, so a spike or a
burst moves it little) held within ``+-beta_max``, the velocity error a model error
*can* cause at this state (:class:`MismatchEnvelope`): every acceleration term of the
model (``|b u|``, spring, preload, friction, damping) ``model_spread`` off, plus the
preload's full ``2 lam`` while the angle is within ``model_spread x10`` of limp-home
(its side is uncertain there) and the part of the command above ``supply_min`` (a weak
battery), passed through the observer's error pole; never above ``bias_max``. A
parameter error is bounded and state-dependent, and the follower absorbs it. A stuck
sensor during a commanded move (all of the model's 1.46e3 rad/s^2: 28 rad/s of
estimate error), a noise burst (uncorrelated from tick to tick), a dropout or a jump
leave ``r - dt beta`` beyond the threshold. The price: a fault whose residual is no
larger than a tolerated model error's is seen later (an actuator loss while the plate
holds pi/2 removes the spring's 3.2 V, 390 rad/s^2, which a 30 % error on every term
nearly explains until the controller's command grows).

What it sees: a stuck sensor as soon as the plate is commanded to move (the
predicted motion does not appear), a noise burst above the threshold, a
dropout, a reading out of range. What it cannot see: a constant offset that
stays in range. The offset's onset is one jump, which a single sensor cannot
tell from a real knock on the plate (the paper's step perturbation); production
bodies carry two sensors (TPS1/TPS2) for that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etv_core.errors import ParameterError
from etv_observer.command_lag import CurrentLag


@dataclass(frozen=True)
class ResidualConfig:
    """Thresholds of the residual monitor."""

    enabled: bool = True
    threshold: float = 0.005  # |r| above which a tick is bad [rad]
    limit: int = 50  # counter value that latches the fault [ticks]
    increment: int = 1  # counter step per bad tick
    decrement: int = 1  # counter step per good tick
    range_margin: float = 0.1  # accepted angles: [theta_min - margin, theta_max + margin] [rad]
    heal_ticks: int = 500  # good ticks in a row that heal a confirmed fault, 0 = never heal
    max_confirmations: int = 3  # the confirmation that latches the fault until restart
    bias_max: float = 16.0  # largest velocity-estimate bias a model error explains [rad/s]
    bias_time: float = 0.01  # time constant of the bias follower [s]
    model_spread: float = 0.3  # relative error of each model term the monitor tolerates
    supply_min: float = 9.0  # lowest battery voltage tolerated under a higher command [V]

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ParameterError(f"residual.enabled must be true or false, got {self.enabled!r}")
        for name in ("bias_max", "bias_time", "model_spread", "supply_min"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v < 0.0
                or (name == "bias_time" and v == 0.0)
            ):
                least = "> 0" if name == "bias_time" else ">= 0"
                raise ParameterError(f"residual.{name} must be a finite number {least}, got {v!r}")
        for name in ("threshold", "range_margin"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v <= 0.0
            ):
                raise ParameterError(f"residual.{name} must be a finite number > 0, got {v!r}")
        for name in ("limit", "increment", "decrement", "heal_ticks", "max_confirmations"):
            v = getattr(self, name)
            least = 0 if name in ("decrement", "heal_ticks") else 1
            if isinstance(v, bool) or not isinstance(v, int) or v < least:
                raise ParameterError(f"residual.{name} must be an integer >= {least}, got {v!r}")


def predicted_angle(x_hat, dt: float, samples: int = 1) -> float:
    """A-priori prediction of the next measured angle from the last estimate."""
    return float(x_hat[0]) + samples * dt * float(x_hat[1])


class ResidualMonitor:
    """Up/down debounce counter on the residual; ``latched`` while a sensor fault is
    confirmed (until it heals, or for good once ``permanent``)."""

    def __init__(
        self,
        config: ResidualConfig = ResidualConfig(),
        angle_range: tuple[float, float] = (-math.inf, math.inf),
    ):
        self.config = config
        lo, hi = angle_range
        self.angle_range = (lo - config.range_margin, hi + config.range_margin)
        self.counter = 0
        self.latched = False
        self.latched_tick: int | None = None  # the latest confirmation
        self.confirmations = 0
        self.heals = 0
        self.permanent = False
        self._good_run = 0  # judged good ticks in a row while confirmed
        self.bad_ticks = 0  # every bad tick so far
        self.out_of_range = 0  # angles outside the plate's travel
        self.non_finite = 0  # NaN / inf angles (dropout)
        self.missing = 0  # ticks without a new sample
        self.max_abs_residual = 0.0
        self.residual = 0.0
        self._ticks = 0

    def in_range(self, y: float) -> bool:
        return math.isfinite(y) and self.angle_range[0] <= y <= self.angle_range[1]

    def update(self, y: float | None, y_pred: float | None) -> bool:
        """Account one tick; ``y`` None = no new sample, ``y_pred`` None = nothing to compare
        yet (the observer has not started). Returns ``latched``."""
        self._ticks += 1
        if not self.config.enabled:
            return False
        if y is None:  # no new sample: scheduling, not the sensor; not judged
            self.missing += 1
            return self.latched
        if not math.isfinite(y):
            self.non_finite += 1
            bad = True
        elif not self.in_range(y):
            self.out_of_range += 1
            bad = True
        elif y_pred is None or not math.isfinite(y_pred):
            return self.latched
        else:
            self.residual = y - y_pred
            self.max_abs_residual = max(self.max_abs_residual, abs(self.residual))
            bad = abs(self.residual) > self.config.threshold
        if bad:
            self.bad_ticks += 1
            self.counter = min(self.counter + self.config.increment, self.config.limit)
            self._good_run = 0
        else:
            self.counter = max(0, self.counter - self.config.decrement)
            self._good_run += 1
        if not self.latched and self.counter >= self.config.limit:
            self.latched, self._good_run = True, 0
            self.latched_tick = self._ticks - 1
            self.confirmations += 1
            self.permanent = self.confirmations >= self.config.max_confirmations
        elif (
            self.latched
            and not self.permanent
            and self.config.heal_ticks
            and self._good_run >= self.config.heal_ticks
        ):
            self.latched, self.counter = False, 0
            self.heals += 1
        return self.latched


class MonitoredObserver:
    """Any observer core (``update(dt, y, u_prev) -> x_hat``) behind input checks and the
    residual monitor: what the observer node runs, and the pure closed loop too.

    * An angle outside the plate's travel (``angle_range`` widened by the margin), or
      not finite, reaches the core as NaN: rejected, estimate held, counted.
    * A non-finite command reaches the core as NaN (rejected); a finite one is
      clamped to ``+-v_supply``, the most the bridge can apply (counted in ``clamped``).
    * Once the monitor latches, :meth:`update` returns NaN estimates: the
      controller rejects them and falls back to its safe command.
    * With the power stage off no current flows: the reduced model sees that as the
      command ``back_emf * velocity`` (``back_emf = -a32``, the motor's Kv), which
      :meth:`update` feeds the core instead of the (meaningless) command. The velocity
      is the difference of the last two valid angles, not the estimate: fed back, the
      estimate would cancel the model's electrical damping and run away.
    * The command reaches the core through the current's lag ``current_lag`` (``L / R``,
      :mod:`etv_observer.command_lag`; 0 = the reduced model's instant current).
    * ``plate`` (the reduced model, :class:`etv_core.parameters.ReducedParams`) bounds the
      velocity bias a model error may explain by :class:`MismatchEnvelope`; without it no
      model error is tolerated (``beta = 0``).
    """

    def __init__(
        self,
        core,
        config: ResidualConfig = ResidualConfig(),
        angle_range: tuple[float, float] = (-math.inf, math.inf),
        v_supply: float = math.inf,
        back_emf: float = 0.0,
        plate=None,
        current_lag: float = 0.0,
    ):
        self.core = core
        self.lag = CurrentLag(current_lag)
        self.envelope = None if plate is None else MismatchEnvelope(plate, config)
        self.back_emf = float(back_emf)
        self.monitor = ResidualMonitor(config, angle_range)
        self.v_supply = float(v_supply)
        self.clamped = 0
        self.rejected = 0
        self._last: tuple[float, float] | None = None  # last estimate from a valid angle
        self._y_prev: float | None = None  # last valid angle
        self._steady = True  # the previous tick had exactly one new sample
        self.irregular = 0  # realtime ticks whose residual was not judged (timing)
        self.bias = 0.0  # [rad/s] the velocity-estimate bias a model error explains
        self.x_hat = core.x_hat

    @property
    def latched(self) -> bool:
        return self.monitor.latched

    def update(
        self, dt: float, y: float, u_prev: float, samples: int = 1, bridge_off: bool = False
    ):
        """One tick; ``samples`` = plant samples since the last tick (always 1 in lockstep);
        ``bridge_off``: the power stage was off over the last period.

        In realtime, 0 means the plant has not sampled since the last tick (its process
        was not scheduled): the plant's time stood still, so the estimate is held and the
        tick not judged (counted in ``monitor.missing``). 2 or more mean this tick came
        late: the core integrates over ``samples * dt``. The residual is judged only on a
        tick with one new sample after another such tick (else counted in ``irregular``);
        range and finiteness are checked on every tick with a new sample.
        """
        if samples <= 0:
            self.monitor.update(None, None)
            self._steady = False
            return self.x_hat
        steady, self._steady = self._steady and samples == 1, samples == 1
        if not steady:
            self.irregular += 1
        dt = dt * samples
        ok = self.monitor.in_range(y)
        if bridge_off:
            moved = y - self._y_prev if self._y_prev is not None and ok else 0.0
            u_prev = self.back_emf * moved / dt if dt > 0.0 else 0.0
        if math.isfinite(u_prev) and abs(u_prev) > self.v_supply:
            self.clamped += 1
            u_prev = math.copysign(self.v_supply, u_prev)
        if not ok or not math.isfinite(u_prev):
            self.rejected += 1
        else:
            u_prev = self.lag.update(dt, u_prev)
        pred = (
            predicted_angle(self._last, dt) + dt * self.bias
            if steady and self._last is not None and dt > 0.0
            else None
        )
        self.monitor.update(y, pred)
        if pred is not None and ok:
            self._follow_bias(self.monitor.residual, dt)
        if self.envelope is not None and ok and math.isfinite(u_prev) and dt > 0.0:
            self.envelope.update(dt, y, u_prev, self._last[1] if self._last else 0.0)
        x = self.core.update(dt, y if ok else math.nan, u_prev)
        if ok and math.isfinite(u_prev):
            self._last = (float(x[0]), float(x[1]))
        if ok:
            self._y_prev = float(y)
        self.x_hat = _NAN2 if self.monitor.latched else x
        return self.x_hat

    def _follow_bias(self, r: float, dt: float) -> None:
        """One step of the bounded bias follower (module docstring)."""
        c = self.monitor.config
        step = min(dt / c.bias_time, 1.0) * min(max(r, -c.threshold), c.threshold) / dt
        bound = 0.0 if self.envelope is None else self.envelope.bound
        self.bias = min(max(self.bias + step, -bound), bound)


class MismatchEnvelope:
    """The velocity-estimate error a model error within ``model_spread`` (and a battery
    down to ``supply_min``) can cause: the acceleration-error bound at the state through
    the observer's error pole ``1 - av`` (that of ``E = -(1, 1)``), capped at ``bias_max``."""

    def __init__(self, plate, config: ResidualConfig):
        self.config = config
        self._p = plate
        self._b = abs(plate.a23 / plate.a33)
        self._av = plate.a22 - plate.a23 * plate.a32 / plate.a33
        self._pole = 1.0 - self._av
        self.bound = 0.0

    def update(self, dt: float, y: float, u: float, velocity: float) -> float:
        c, p = self.config, self._p
        side = y - p.x10
        terms = self._b * abs(u) + abs(p.a21 * side) + p.lam + p.mu + abs(self._av * velocity)
        accel = c.model_spread * terms + self._b * max(0.0, abs(u) - c.supply_min)
        if abs(side) <= c.model_spread * abs(p.x10):  # the preload's side is uncertain here
            accel += 2.0 * p.lam
        phi = math.exp(-self._pole * dt)
        self.bound = min(phi * self.bound + (1.0 - phi) * accel / self._pole, c.bias_max)
        return self.bound


_NAN2 = np.full(2, math.nan)
_NAN2.setflags(write=False)
