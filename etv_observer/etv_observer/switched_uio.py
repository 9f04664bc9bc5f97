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
    """

    def __init__(self, design: SwitchedDesign):
        self.design = design
        self._m = design.model
        self._H = design.uio.H[:, 0]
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
        self.z = phi[q] @ self.z + gu[q] * u_prev + gy[q] * (self._y_prev - self._m.theta0)
        x = self.z + self._H * (float(y) - self._m.theta0)
        self.x_hat = np.array([x[0] + self._m.theta0, x[1]])
        self._y_prev = float(y)
        return self.x_hat
