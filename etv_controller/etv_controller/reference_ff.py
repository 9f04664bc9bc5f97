"""The reference's velocity and acceleration, from its samples, for the 2-DOF tracking law.

The reference node publishes only the angle ``y_d``; the controller differentiates
it: ``r'_k = (y_d,k - y_d,k-1) / dt`` and ``r''_k = (r'_k - r'_k-1) / dt``. A sample
whose implied acceleration exceeds ``max_acceleration`` (the plant's own limit at the
supply, ``|b| v_supply``) or whose velocity exceeds ``max_velocity`` is an *edge*
(a step, a jump in a recorded trace): no trajectory the plate could follow, so both
derivatives are reported as 0 for that tick and the move is left to the saturated
feedback, which is the minimum-time move. Smooth references (sines, ramps, pedal
traces) get their derivatives back, delayed by half a tick (velocity) and one tick
(acceleration).
"""

from __future__ import annotations

import math


class ReferenceDerivatives:
    """``update(dt, y_d) -> (r', r'')``; ``(0, 0)`` on the first tick and on edges
    (``edge`` is True on the tick the reference jumped)."""

    def __init__(self, max_acceleration: float, max_velocity: float):
        self.max_acceleration = float(max_acceleration)
        self.max_velocity = float(max_velocity)
        self.reset()

    def reset(self) -> None:
        self._r: float | None = None
        self._v = 0.0
        self.edge = False

    def update(self, dt: float, y_d: float) -> tuple[float, float]:
        self.edge = False
        if self._r is None or dt <= 0.0:
            self._r = y_d if self._r is None else self._r
            return 0.0, 0.0
        v = (y_d - self._r) / dt
        a = (v - self._v) / dt
        jumped = abs(v) > self.max_velocity or abs(a) > self.max_acceleration
        self.edge = jumped and v != 0.0  # the jump itself, not the tick after (v = 0)
        self._r, self._v = y_d, v
        if jumped or not math.isfinite(a):
            return 0.0, 0.0
        return v, a
