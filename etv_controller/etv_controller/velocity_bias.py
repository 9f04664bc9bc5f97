"""The NUIO's velocity error predicted from a model error, for the tracking law.

With ``E = -[1; 1]`` the NUIO's angle estimate is the measured angle and its velocity
error obeys ``e2' = (av - 1) e2 + delta`` (one eigenvalue no observer gain moves,
``docs/DESIGN_LMI.md``), ``delta`` the body's acceleration minus the one the observer's
model predicts. Given an estimate of the body's coefficients (:mod:`.body_estimate`),
``delta`` is known up to that estimate's error and so is the estimate's bias:
``x2 = x_hat_2 + beta`` (on a 30 %-weak motor the bias while moving is 2.6 rad/s RMS on
the staircase; with the true coefficients the predicted bias leaves 0.19 rad/s).
"""

from __future__ import annotations

import math


class VelocityBias:
    """``update(dt, delta) -> beta``: ``beta' = pole beta + delta``, ``delta`` held over
    the period (exact discretisation)."""

    def __init__(self, pole: float):
        if not (math.isfinite(pole) and pole < 0.0):
            raise ValueError(f"pole must be finite and < 0, got {pole!r}")
        self.pole = float(pole)
        self.beta = 0.0

    def update(self, dt: float, delta: float) -> float:
        if dt > 0.0 and math.isfinite(delta):
            a = math.exp(self.pole * dt)
            self.beta = a * self.beta + (a - 1.0) / self.pole * delta
        return self.beta
