"""The NUIO (28)-(29) as a discrete-time core: ``update(dt, y, u_prev) -> x_hat``.

Each rule ``v' = N_i v + G_i u + L_i y + F_i`` is discretised exactly (matrix
exponential, ``u`` and ``y`` held over the period) and the rules are blended by
``h_i(z)``; forward Euler on these dynamics is unstable at 1 kHz with the
paper's coefficients. The premises are ``z = (y - x10, x_hat_2)``: the measured
angle and the *estimated* velocity. Theorem 3 assumes known premises, so with
an estimated one the error is not guaranteed to be invariant to ``d``; the
closed-loop tests measure how much this matters.

The reduced model takes the armature current as ``(u - Kv x2) / R`` at once. The command
reaches the core through the current's lag ``L / R`` already (the residual monitor lags
the command it clamps, :mod:`etv_observer.command_lag`); the back-EMF's share of the
current lags the velocity just as much, which the core models itself (it needs the
core's own velocity estimate): it adds ``Kv (x_hat_2 - lag(x_hat_2))`` to the command,
the voltage by which the lagged back-EMF differs from the instant one. A plate braking
hard is decelerated by that lag as by a lighter inertia, ``(1 - b Kv L/R)`` times the
model's (0.95 on dv-e5, 0.78 on the most damped bodies of the loop benchmark); without it
the estimate read 1-2 rad/s above such a plate as it stopped.
"""

from __future__ import annotations

import math

import numpy as np

from etv_design.nuio_design import discretize
from etv_observer.command_lag import CurrentLag, electrical_lag


class NUIO:
    """Discrete NUIO for the gains of a :class:`etv_design.synthesis.Gains`-like object.

    The update runs on plain floats (two states, four rules: numpy costs more than the
    arithmetic), skipping rules of weight 0, which adds nothing."""

    def __init__(self, gains, emf_lag: float | None = None):
        """``emf_lag``: the back-EMF's lag [s], ``L / R`` of the gains' set when None (0:
        the reduced model's instant current)."""
        self.gains = gains
        self._membership = gains.membership_functions()
        self._x10 = gains.reduced_params().x10
        self._E = np.asarray(gains.E, dtype=float)[:, 0]
        self._e1, self._e2 = float(self._E[0]), float(self._E[1])
        self._disc: dict[float, tuple] = {}
        self.v: tuple[float, float] | None = None
        self.x_hat = np.zeros(2)
        self._y_prev = 0.0
        self.rejected = 0
        self._kv = -gains.reduced_params().a32  # the motor's Kv [V s/rad]
        self._emf = CurrentLag(electrical_lag(gains) if emf_lag is None else emf_lag)

    def _matrices(self, dt: float) -> tuple:
        """Per rule ``(phi00, phi01, phi10, phi11, gu0, gu1, gy0, gy1, gf0, gf1)``."""
        m = self._disc.get(dt)
        if m is None:
            d = discretize(self.gains, dt)
            gu, gy = d.Gu[:, :, 0], d.Gy[:, :, 0]
            m = tuple(
                tuple(
                    float(v)
                    for v in (*d.Phi[i].ravel(), gu[i, 0], gu[i, 1], gy[i, 0], gy[i, 1], *d.Gf[i])
                )
                for i in range(d.Phi.shape[0])
            )
            self._disc[dt] = m
        return m

    def reset(self, y: float, velocity: float = 0.0) -> np.ndarray:
        """Start from ``x_hat = (y, velocity)``."""
        self.x_hat = np.array([float(y), float(velocity)])
        self.v = (float(y) + self._e1 * y, float(velocity) + self._e2 * y)
        self._y_prev = float(y)
        self._emf.state = float(velocity)
        return self.x_hat

    def update(self, dt: float, y: float, u_prev: float) -> np.ndarray:
        """New estimate from this tick's angle ``y`` and the command held since the last one.

        ``dt == 0`` (or the first call) only (re)starts at ``y``; a negative or
        non-finite ``dt`` raises; a non-finite ``y`` or ``u_prev`` is rejected
        (counted, estimate held).
        """
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        if not (math.isfinite(y) and math.isfinite(u_prev)):
            self.rejected += 1
            return self.x_hat
        if self.v is None:
            return self.reset(y)
        if dt == 0.0:
            return self.x_hat
        y_prev = self._y_prev
        x2 = float(self.x_hat[1])
        u_prev += self._kv * (x2 - self._emf.update(dt, x2))  # the back-EMF through the lag
        h = self._membership.weights2(y_prev - self._x10, x2)
        v0, v1 = self.v
        n0 = n1 = 0.0
        for w, (a, b, c, d, gu0, gu1, gy0, gy1, gf0, gf1) in zip(h, self._matrices(dt)):
            if w:
                n0 += w * (a * v0 + b * v1 + gu0 * u_prev + gy0 * y_prev + gf0)
                n1 += w * (c * v0 + d * v1 + gu1 * u_prev + gy1 * y_prev + gf1)
        self.v = (n0, n1)
        self.x_hat = np.array((n0 - self._e1 * y, n1 - self._e2 * y))
        self._y_prev = float(y)
        return self.x_hat
