"""The switched-system baseline's per-mode UIO in discrete time.

Design (models, LMIs, gains): :mod:`etv_design.switched_design`; the core takes
``dt`` explicitly, holds on ``dt == 0``, raises on a negative or non-finite ``dt``
and rejects (counts) non-finite inputs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from etv_design.switched_design import SwitchedDesign


class SwitchedUIO:
    """The per-mode UIO in discrete time: ``update(dt, y, u_prev) -> x_hat`` (absolute angle).

    Each mode's ``z' = F_q z + G u + K_q (y - theta0)`` is discretised exactly (``u`` and
    ``y`` held over the period); the mode is that of the angle measured at the start of the
    period. ``z`` is common to both modes (``H`` is), so switching keeps it.

    The mode models fit the spring and preload by one linear gain per side and drop the
    friction; what they leave out (``(a21 - a21_q) (y - theta0) - lam sgn(y - theta0)
    - mu sgn(x_hat_2)``, up to 0.66 N m near limp-home) is fed in as a known input,
    in volts through ``b``. Without it the velocity estimate is biased by up to 6 rad/s
    (0.2 rad/s true) and the residual monitor takes that for a stuck sensor (issue 10).
    """

    def __init__(self, design: SwitchedDesign):
        self.design = design
        self._m = design.model
        self._H = design.uio.H[:, 0]
        self._p = design.model.params
        self._disc: dict[float, tuple] = {}
        self.z = None
        self.x_hat = np.zeros(2)
        self._y_prev = 0.0
        self.mode = 1
        self.rejected = 0

    def _matrices(self, dt: float):
        m = self._disc.get(dt)
        if m is None:
            o = self.design.uio
            phi, gu, gy = [], [], []
            for q in range(2):
                aug = np.zeros((4, 4))
                aug[:2, :2], aug[:2, 2:3], aug[:2, 3:4] = o.F[q], o.G, o.K[q]
                ex = expm(aug * dt)
                phi.append(ex[:2, :2])
                gu.append(ex[:2, 2])
                gy.append(ex[:2, 3])
            m = self._disc[dt] = (phi, gu, gy)
        return m

    def _unmodelled(self, q: int) -> float:
        """The spring, preload and friction the mode model leaves out, as volts."""
        p, dev, w = self._p, self._y_prev - self._m.theta0, float(self.x_hat[1])
        sd = (dev > 0) - (dev < 0)
        sw = (w > 0) - (w < 0)
        return ((p.a21 - self._m.a21[q]) * dev - p.lam * sd - p.mu * sw) / self._m.b

    def reset(self, y: float, velocity: float = 0.0) -> np.ndarray:
        """Start from ``x_hat = (y, velocity)``."""
        dev = float(y) - self._m.theta0
        self.z = np.array([dev, float(velocity)]) - self._H * dev
        self.x_hat = np.array([float(y), float(velocity)])
        self._y_prev = float(y)
        self.mode = self._m.mode(self._y_prev)
        return self.x_hat

    def update(self, dt: float, y: float, u_prev: float) -> np.ndarray:
        """New estimate from this tick's angle and the command held since the last tick."""
        if not math.isfinite(dt) or dt < 0.0:
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        if not (math.isfinite(y) and math.isfinite(u_prev)):
            self.rejected += 1
            return self.x_hat
        if self.z is None:
            return self.reset(y)
        if dt == 0.0:
            return self.x_hat
        phi, gu, gy = self._matrices(dt)
        q = self.mode = self._m.mode(self._y_prev)
        u_eff = u_prev + self._unmodelled(q)
        self.z = phi[q] @ self.z + gu[q] * u_eff + gy[q] * (self._y_prev - self._m.theta0)
        x = self.z + self._H * (float(y) - self._m.theta0)
        self.x_hat = np.array([x[0] + self._m.theta0, x[1]])
        self._y_prev = float(y)
        return self.x_hat
