"""The NUIO (28)-(29) as a discrete-time core: ``update(dt, y, u_prev) -> x_hat``.

Each rule ``v' = N_i v + G_i u + L_i y + F_i`` is discretised exactly (matrix
exponential, ``u`` and ``y`` held over the period) and the rules are blended by
``h_i(z)``; forward Euler on these dynamics is unstable at 1 kHz with the
paper's coefficients. The premises are ``z = (y - x10, x_hat_2)``: the measured
angle and the *estimated* velocity. Theorem 3 assumes known premises, so with
an estimated one the error is not guaranteed to be invariant to ``d``; the
closed-loop tests measure how much this matters.
"""

from __future__ import annotations

import math

import numpy as np

from etv_design.nuio_design import discretize


class NUIO:
    """Discrete NUIO for the gains of a :class:`etv_design.synthesis.Gains`-like object."""

    def __init__(self, gains):
        self.gains = gains
        self._membership = gains.membership_functions()
        self._x10 = gains.reduced_params().x10
        self._E = np.asarray(gains.E, dtype=float)[:, 0]
        self._disc: dict[float, tuple] = {}
        self.v = None
        self.x_hat = np.zeros(2)
        self._y_prev = 0.0
        self.rejected = 0

    def _matrices(self, dt: float):
        m = self._disc.get(dt)
        if m is None:
            d = discretize(self.gains, dt)
            m = (d.Phi, d.Gu[:, :, 0], d.Gy[:, :, 0], d.Gf)
            self._disc[dt] = m
        return m

    def reset(self, y: float, velocity: float = 0.0) -> np.ndarray:
        """Start from ``x_hat = (y, velocity)``."""
        self.x_hat = np.array([float(y), float(velocity)])
        self.v = self.x_hat + self._E * y
        self._y_prev = float(y)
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
        phi, gu, gy, gf = self._matrices(dt)
        h = self._membership.weights(np.array([self._y_prev - self._x10, self.x_hat[1]]))
        rules = phi @ self.v + gu * u_prev + gy * self._y_prev + gf  # (r, n)
        self.v = h @ rules
        self.x_hat = self.v - self._E * y
        self._y_prev = float(y)
        return self.x_hat
