"""Online estimate of the body's velocity-equation coefficients and limp-home angle.

The reduced model (12), ``x2' = a21 (x1 - x10) - lam sgn(x1 - x10) + av x2 - mu sgn(x2)
+ b u + c``, is linear in ``theta = (a21, lam, av, mu, b, c)`` (``c``: a constant torque,
e.g. the spring's offset when the limp-home angle is off). Its terms are passed through
the state-variable filter ``F(s) = omega^2 / (s + omega)^2``, so the acceleration is
``s^2 F`` of the measured angle (no double differentiation of a 0.4 mrad-quantised
signal) and every regressor goes through the same filter:

    s^2 F x1 = a21 F(x1 - x10) - lam F sgn(x1 - x10) + av s F x1 - mu F sgn(x2)
               + b F u_i + c F 1,

``u_i`` the command through the current's lag ``L/R``. The estimate minimises the
weighted squared residual of the samples plus a prior at the nominal coefficients,
``(theta - theta_0)' P0^-1 (theta - theta_0)``, ``P0 = diag((spread theta_0)^2)``. The
equation holds only while the plate slides (stuck, friction is anything within
``+-mu``), so a sample counts only once the angle has moved for the filter's whole memory
(``MEMORY / omega``); without such samples the estimate stays where it is (at the prior
on a plate that has not moved). The estimate is clipped to ``theta_0 (1 +- BOUND)``.

The limp-home angle enters through the preload's sign change, not linearly: each of
``CANDIDATES`` angles keeps its own filtered preload sign; sliding samples add each
candidate's squared residual, and a stuck plate whose force balance only one side of the
preload explains within static friction penalises the candidates on the other side.
``x10_hat`` moves when a candidate beats it by ``SWITCH``.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right

import numpy as np

from etv_core.ts_model import sgn as _sgn

NAMES = ("a21", "lam", "av", "mu", "b", "c")
BOUND = 0.5
"""Largest relative distance of an estimate from its nominal value."""
MEMORY = 3.0
"""Filter memories (``1 / omega``) the plate must have moved for before a sample counts."""
OUTLIER = 800.0
"""[rad/s^2] a sample whose residual on the current estimate exceeds this is a torque the
model does not have (a knock, a stop): it and the filter's memory after it are dropped
(a 50 % gain error at 12 V is 730 rad/s^2); after one, and after the start, samples
wait ``SETTLE / omega`` (the filtered pulse has decayed below the noise)."""
SETTLE = 10.0
CANDIDATES = 41
"""Limp-home angles tried, spread evenly over ``x10 (1 +- SPAN)``."""
SPAN = 0.5
SWITCH = 20.0
"""Summed squared residual (in units of the residual's variance) by which a limp-home
candidate must beat the current one before the estimate moves to it."""
STUCK = 1e-3
"""[rad] a window of the last angles lies within this: the plate is stuck (2.5 sensor
quanta; here the last 4, in the law the rest window)."""
DETENT = 3e-3
"""[rad] a stuck plate this close to a candidate may sit in that candidate's detent, where
the preload takes any value within +-lam: it says nothing about that candidate."""
FEASIBLE = 1.25
"""Static friction's bound on a stuck plate's force balance, relative to the estimate
(plus 20 rad/s^2: the estimate's error at a few volts)."""
MOVING = 1.5e-3
"""[rad] the angle moved at least this much over 3 ticks: the plate slides."""


class BodyEstimate:
    """``update(dt, x1, u, v_sign)`` each tick; ``theta`` the current estimate."""

    def __init__(
        self,
        nominal: tuple[float, ...],
        x10: float,
        tau: float,
        omega: float = 300.0,
        spread: float = 0.3,
        noise: float = 30.0,
    ):
        if len(nominal) != len(NAMES):
            raise ValueError(f"nominal needs {len(NAMES)} coefficients {NAMES}")
        self.theta0 = np.asarray(nominal, dtype=float)
        scale = np.abs(self.theta0)
        scale[-1] = max(scale[-1], abs(nominal[0]) * 0.05)  # c: a 50 mrad limp-home error
        self._prior = 1.0 / (spread * scale) ** 2
        self._w = 1.0 / noise**2  # weight of one sample: its residual's variance
        self.x10, self.tau, self.omega = float(x10), float(tau), float(omega)
        n = CANDIDATES
        self.candidates = tuple(
            sorted(self.x10 * (1.0 + SPAN * (2.0 * i / (n - 1) - 1.0)) for i in range(n))
        )
        self._lo = self.theta0 - BOUND * scale
        self._hi = self.theta0 + BOUND * scale
        self.reset()

    def reset(self) -> None:
        self.theta = self.theta0.copy()
        self._theta = tuple(self.theta.tolist())
        self._info = np.zeros((6, 6))
        self._vec = np.zeros(6)
        self._f: list[float] | None = None  # filter states: angle, velocity sign, command
        self._i = 0.0  # current-lag state of the command
        self.u_mean = 0.0  # the command through the lag, mean over the last period
        self._v = 0.0  # the filtered velocity through the lag (the back-EMF's current)
        self._angles: list[float] = []
        self._moved = 0
        self._quiet = 0  # ticks since the last outlier
        self.samples = 0
        self._fresh = False
        n = CANDIDATES
        self._pc = ([0.0] * n, [0.0] * n)  # the preload's filter state per limp-home candidate
        self._mc = [0.0] * n  # its mean over the last period
        self._still = [False] * n  # its last update left it unchanged
        self._awake = (0, n)  # the candidates updated; the others sit at a fixed point
        self._dt = math.nan
        self._cost = [0.0] * n
        self._low: float | None = 0.0  # the least cost, None: not known
        self._sel = n // 2  # the nominal limp-home angle
        self.x10_hat = self.x10

    def _discrete(self, dt: float) -> tuple[float, ...]:
        """Zero-order-hold step of ``xi'' + 2 w xi' + w^2 xi = w^2 x``: ``(p11, p12, p21,
        p22, g1, g2)`` (critically damped, closed form), and the current lag's decay over
        ``dt``; computed again only when ``dt`` changes, which wakes every candidate."""
        if dt != self._dt:
            w = self.omega
            e = math.exp(-w * dt)
            p11 = e * (1.0 + w * dt)
            p21 = -(w**2) * dt * e
            lag = math.exp(-dt / self.tau) if self.tau > 0.0 else 0.0
            self._step = (p11, e * dt, p21, e * (1.0 - w * dt), 1.0 - p11, -p21, lag)
            self._dt, self._awake = dt, (0, CANDIDATES)
        return self._step

    def update(self, dt: float, x1: float, u: float, v_sign: float) -> None:
        """One tick: the angle ``x1`` now, the command ``u`` held since the last tick, the
        sign of the plate's velocity (``v_sign``, 0 at rest).

        The constant regressor's filter state stays exactly ``(1, 0)`` and is not kept; a
        candidate's preload filter whose last update left it unchanged is not updated
        while its input keeps that value (and ``dt`` stays): the same bits, fewer steps.
        """
        if not (0.0 < dt < math.inf and math.isfinite(x1) and math.isfinite(u)):
            return
        p11, p12, p21, p22, g1, g2, lag = self._discrete(dt)
        if self.tau > 0.0:
            start, self._i = self._i, u + (self._i - u) * lag
            u_i = u + (start - u) * (1.0 - lag) * self.tau / dt
        else:
            u_i = u
        self.u_mean = u_i
        f = self._f
        if f is None:  # start as if every input had been held forever
            self._f = [x1, 0.0, 0.0, 0.0, u_i, 0.0]
            self._angles = [x1]
            self._pc = ([_sgn(x1 - c) for c in self.candidates], [0.0] * CANDIDATES)
            return
        angles = self._angles
        mid = 0.5 * (angles[-1] + x1)  # the angle over the period
        x0, v0, s0, w0, c0, d0 = f
        f[0] = p11 * x0 + p12 * v0 + g1 * mid
        f[1] = p21 * x0 + p22 * v0 + g2 * mid
        f[2] = p11 * s0 + p12 * w0 + g1 * v_sign
        f[3] = p21 * s0 + p22 * w0 + g2 * v_sign
        f[4] = p11 * c0 + p12 * d0 + g1 * u_i
        f[5] = p21 * c0 + p22 * d0 + g2 * u_i
        # candidates below ``lo`` see the preload +1, from ``hi`` on -1 (ascending)
        cands = self.candidates
        lo = bisect_left(cands, mid)
        hi = bisect_right(cands, mid, lo)
        a, b = self._awake
        a, b = min(a, lo), max(b, hi)
        q0, q1 = self._pc
        mc, still = self._mc, self._still
        for i in range(a, b):
            x = 1.0 if i < lo else (-1.0 if i >= hi else 0.0)
            s, v = q0[i], q1[i]
            q0[i] = n0 = p11 * s + p12 * v + g1 * x
            q1[i] = n1 = p21 * s + p22 * v + g2 * x
            mc[i] = 0.5 * (s + n0)
            still[i] = n0 == s and n1 == v
        while a < lo and a < b and still[a]:
            a += 1
        while b > hi and b > a and still[b - 1]:
            b -= 1
        self._awake = (a, b)
        v_before = self._v
        self._v = f[1] + (self._v - f[1]) * lag if self.tau > 0.0 else f[1]
        angles.append(x1)
        if len(angles) > 4:
            del angles[0]
        moving = len(angles) == 4 and abs(x1 - angles[0]) > MOVING
        self._moved = self._moved + 1 if moving else 0
        # over the period: the mean acceleration, the regressors at its middle
        acc = (f[1] - v0) / dt
        sel = self._sel
        phi = (
            0.5 * (x0 + f[0]) - self.x10,
            -mc[sel],
            0.5 * (v_before + self._v),
            -0.5 * (s0 + f[2]),
            0.5 * (c0 + f[4]),
            1.0,
        )
        a21, lam, av, mu, b_, c = self.solve()
        r = acc - (phi[0] * a21 + phi[1] * lam + phi[2] * av + phi[3] * mu + phi[4] * b_ + c)
        if abs(r) > OUTLIER:
            self._quiet = 0  # a torque the model does not have, on any tick
        else:
            self._quiet += 1
        w = self.omega * dt
        cost = self._cost
        if len(angles) == 4 and max(angles) - min(angles) <= STUCK and self._quiet * w >= MEMORY:
            # stuck: the forces balance within static friction; a candidate that puts the
            # preload on the other side needs more than that (by up to 2 lam - mu)
            static = b_ * u_i + a21 * (mid - self.x10) + c
            bound = FEASIBLE * mu + 20.0
            above, below = abs(static - lam) - bound, abs(static + lam) - bound
            if min(above, below) <= 0.0 < max(above, below):  # one side explains it (with
                # neither the plate is breaking away or something pushes it: no balance)
                # a candidate within DETENT may hold the plate in its detent: not penalised
                if above > 0.0:  # the candidates below the plate
                    k = lo
                    while k > 0 and not mid - cands[k - 1] > DETENT:
                        k -= 1
                    self._penalise(0, k, self._w * above * above)
                else:
                    k = lo
                    while k < CANDIDATES and not cands[k] - mid > DETENT:
                        k += 1
                    self._penalise(k, CANDIDATES, self._w * below * below)
                self._switch()
        if self._moved * w < MEMORY or self._quiet * w < SETTLE:
            return
        ref = mc[sel]
        for i, q in enumerate(mc):
            cost[i] += self._w * (r + lam * (q - ref)) ** 2
        self._low = None
        self._switch()
        phi = np.array(phi)
        self._info += self._w * np.outer(phi, phi)
        self._vec += self._w * phi * acc
        self.samples += 1
        self._fresh = True

    def _penalise(self, start: int, stop: int, add: float) -> None:
        """Add ``add`` (>= 0) to the costs of the candidates ``start:stop``; added to every
        cost it is added to their least too (the same bits as ``min`` of the sums)."""
        if start >= stop:
            return
        cost = self._cost
        for i in range(start, stop):
            cost[i] += add
        full = start == 0 and stop == CANDIDATES
        self._low = self._low + add if full and self._low is not None else None

    def _switch(self) -> None:
        """If the best candidate beats the current one by ``SWITCH``, move the limp-home
        estimate to the nearest of those within ``SWITCH / 2`` of the best (the data often
        rule out one side only: least change)."""
        cost, sel = self._cost, self._sel
        low = self._low = min(cost) if self._low is None else self._low
        if cost[sel] - low > SWITCH:
            near = min(
                (i for i, q in enumerate(cost) if q <= low + 0.5 * SWITCH),
                key=lambda i: abs(i - sel),
            )
            self._sel, self.x10_hat = near, self.candidates[near]

    def solve(self) -> tuple[float, ...]:
        """The estimate from the samples so far, as floats (re-solved only after new
        samples; ``theta`` holds it as an array)."""
        if self._fresh:
            a = self._info + np.diag(self._prior)
            rhs = self._vec + self._prior * self.theta0
            self.theta = np.clip(np.linalg.solve(a, rhs), self._lo, self._hi)
            self._theta = tuple(self.theta.tolist())
            self._fresh = False
        return self._theta
