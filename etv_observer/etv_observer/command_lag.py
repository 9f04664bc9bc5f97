"""The armature current's lag behind the command, as the observer's model input.

The reduced model (12) takes the current as ``(u - Kv omega) / R`` at once; the motor's
current follows the command with the time constant ``L / R`` (1 ms on dv-e5). While a
braking command swings from -12 V to +4.5 V within 5 ms, the instant model decelerates
the plate earlier than the real current does: the NUIO's velocity estimate ran 0.3-0.4
rad/s (20 %) short of the plate's approach speed (``b (L/R) du/dt``), the feedback braked
too little and the closing 0.1 rad steps overshot 2.04-2.07 mrad. Feeding the core the
command through this first-order lag (averaged over the period, the command held as the
bridge holds it) removes that error.
"""

from __future__ import annotations

import math

from etv_core.parameters import as_parameter_set


def electrical_lag(gains) -> float:
    """``L / R`` [s] of the parameter set the gains were designed for."""
    p = as_parameter_set(gains.params)
    return p.L / p.R


class CurrentLag:
    """``update(dt, u) -> mean over the period of u through the lag 1 / (tau s + 1)``
    (``u`` held over the period); ``tau = 0`` passes ``u`` through."""

    def __init__(self, tau: float):
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"tau must be finite and >= 0, got {tau!r}")
        self.tau = float(tau)
        self.state = 0.0

    def update(self, dt: float, u: float) -> float:
        if self.tau == 0.0 or dt <= 0.0:
            return u
        a = math.exp(-dt / self.tau)
        start, self.state = self.state, u + (self.state - u) * a
        return u + (start - u) * (1.0 - a) * self.tau / dt
