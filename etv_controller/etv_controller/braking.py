"""The tracking law's braking point outside the certified box: no later than the body's own.

Outside the box the LMI gains certify nothing and the command saturates; the linear
feedback ``K1 e - K2 x2`` then brakes on the line ``e = (K2 / K1) x2``, whatever the body
needs. Below some speed that is early (slow, but safe); above it, late: a body with less
damping than dv-e5 (back-EMF and viscous ``av``) overshot its large moves (seed 1 of
``benchmarks/bench_identify_loop.py``: 3.9 % on 0.6 rad). The body's reduced model says how
far it needs to stop from ``v`` at full reverse voltage, braking one tick ``dt`` after the
decision,

    d(v) = v / k - (a / k^2) ln(1 + k v / a) + v dt,   k = -av,  a = |b| v_supply + mu -+ spring

(damping and friction help, the spring and preload at the target help or oppose).
:class:`BrakingCurve` gives the error the linear feedback is to act on: ``e`` within
``box`` of the reference or when the plate moves away from it; beyond, ``min(|e|, (K2/K1)
v_c)``, ``v_c`` the speed from which the body arrives at the box's edge with the linear
law's own speed there, ``(K1/K2) box``. The law then brakes no later than the body's
time-optimal curve, and as before wherever the line is the earlier of the two. Continuous
in ``e``; equal to ``e`` inside the box. Only moves to a new set point are shaped (from its
edge until the plate first reaches the box): a perturbation at a hold (a knock, an unknown
torque the observer reads into its velocity estimate, up to 28 rad/s off) meets the line.
On dv-e5 the paper scenario is unchanged and of the 39 envelope cases only the 0.6 rad
steps change (overshoot 0.04 -> 0.02 %, steady-state mean 0.14 -> 0.09 mrad). Allowing
for the current's ``L / R`` too (one tick plus 1 ms on dv-e5) braked seed 1 earlier still
but changed dv-e5's fastest approaches and, through where the plate then rests in its
stiction band, the paper scenario's knock recovery (70 -> 72 ms): not kept.
"""

from __future__ import annotations

import math


class BrakingCurve:
    """``error(e, x2, y_d, dt)``: the error the linear feedback sees (``e = y_d - x1``);
    armed by :meth:`edge` (a new set point), disarmed once the plate is inside the box."""

    def __init__(self, gains, v_supply: float, box: float):
        k = gains.K[:, 0, :].mean(axis=0)
        self.ratio = float(k[1] / k[0])  # K2 / K1 [s]
        self.k = -float(gains.A[0, 1, 1])
        self.drive = abs(float(gains.B[0, 1, 0])) * v_supply
        self.plate = gains.reduced_params()
        self.box = float(box)
        self.armed = False

    def edge(self) -> None:
        """A reference edge: the move to the new set point is shaped until it reaches the box."""
        self.armed = True

    def spring(self, x: float) -> float:
        """Spring and preload acceleration at ``x`` [rad/s^2]."""
        p = self.plate
        return p.a21 * (x - p.x10) - p.lam * math.copysign(1.0, x - p.x10)

    def distance(self, v: float, brake: float, dt: float = 0.0) -> float:
        """``d(v) + v dt``: the distance to brake from ``v`` to rest at ``brake`` [rad/s^2],
        ``dt`` of travel at ``v`` before the braking starts."""
        return v / self.k - brake / self.k**2 * math.log1p(self.k * v / brake) + v * dt

    def stop_speed(self, dist: float, brake: float, dt: float = 0.0) -> float:
        """``v`` with ``distance(v) = dist`` (Newton on the convex ``distance``: after the
        first step every iterate lies above the root and descends)."""
        v = math.sqrt(2.0 * brake * dist)
        for _ in range(30):
            step = (self.distance(v, brake, dt) - dist) / (v / (self.k * v + brake) + dt)
            v -= step
            if abs(step) <= 1e-13 * v:
                break
        return v

    def error(self, e: float, x2: float, y_d: float, dt: float) -> float:
        far = abs(e) - self.box
        if far <= 0.0:
            self.armed = False
        if not self.armed or far <= 0.0 or e * x2 <= 0.0 or self.k <= 0.0 or self.ratio <= 0.0:
            return e
        s = math.copysign(1.0, e)
        brake = self.drive + self.plate.mu - s * self.spring(y_d)
        if brake <= 0.0:
            return e
        v_in = self.box / self.ratio  # the linear law's own braking speed at the box's edge
        v_c = self.stop_speed(far + self.distance(v_in, brake, dt), brake, dt)
        return s * min(abs(e), self.ratio * v_c)
