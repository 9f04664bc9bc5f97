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

**Strongly damped bodies: a switching-curve law.** Following the line from speed ``v``
needs the deceleration ``v / ratio`` (``ratio = K2 / K1``), of which the damping gives ``k v``
at 0 V; from the body's top speed ``b V / k`` the line therefore asks for at most
``reach V``, ``reach = 1 / (k ratio) - 1`` (:attr:`BrakingCurve.reach`; 1.64 on dv-e5). Where
``reach < 1`` the line never brakes at the supply: it leaves saturation far before the
body's curve and approaches along its own exponential (seed 3 of the loop benchmark: at
most -4 V, 1.5 x floor on 0.3 rad). For such a design (``switching``) a move to a new set
point is instead driven at the supply until the body's braking curve, with the current's
lag ``L / R`` and one tick of delay (``d(v) + v (dt + L/R) <= far``), and from then on the
command slides on the curve at :data:`AUTHORITY` of the supply, judged on the state
predicted ``dt + L/R`` ahead with the current the law's own commands have built (its lag
modelled as in the torque observer): ``u_fb = (V / band) (v_c(e_p) - v_p)``, ``band``
:data:`SLIDE_BAND` or the speed one period at the supply changes, ``b V dt``, if larger: a
narrower band asks within one period for more correction than the period makes, and the
command chattered +-V from tick to tick (seed 3: ``b V dt`` = 4 rad/s; with the back-EMF
through the current's lag in the velocity estimates, 2 rad/s overshot its 0.3 rad moves by
up to 1.9 % and stopped one 6 mrad short). Inside the box the linear law as before; on
every design with ``reach >= 1`` (dv-e5, and every envelope plant, which run dv-e5's
design) the law is the one above, bit for bit.
"""

from __future__ import annotations

import math

from etv_core.parameters import as_parameter_set

AUTHORITY = 0.9
"""Fraction of the supply the switching curve plans its braking with (the rest corrects)."""
SLIDE_BAND = 2.0
"""[rad/s] speed error off the switching curve over which the command spans the supply, or
the speed one period at the supply changes (``b V dt``), whichever is larger."""


class BrakingCurve:
    """``error(e, x2, y_d, dt)``: the error the linear feedback sees (``e = y_d - x1``);
    armed by :meth:`edge` (a new set point), disarmed once the plate is inside the box;
    :meth:`track` follows the law's commands every tick."""

    def __init__(self, gains, v_supply: float, box: float):
        k = gains.K[:, 0, :].mean(axis=0)
        self.ratio = float(k[1] / k[0])  # K2 / K1 [s]
        self.k = -float(gains.A[0, 1, 1])
        self.b = abs(float(gains.B[0, 1, 0]))
        self.drive = self.b * v_supply
        self.plate = gains.reduced_params()
        self.box = float(box)
        self.armed = False
        self.k1, self.v_supply = float(k[0]), float(v_supply)
        body = as_parameter_set(gains.params)
        self.tau = body.L / body.R  # the current's lag
        kr = self.k * self.ratio
        self.reach = 1.0 / kr - 1.0 if kr > 0.0 else math.inf
        self.switching = self.reach < 1.0
        self.braking = False  # switching: past the switch of this move
        self.current = 0.0  # [V] the command through the current's lag

    def edge(self) -> None:
        """A reference edge: the move to the new set point is shaped until it reaches the box."""
        self.armed = True
        self.braking = False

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

    def reset(self) -> None:
        self.armed = self.braking = False
        self.current = 0.0

    def track(self, dt: float, u_prev: float) -> None:
        """Every tick: the command ``u_prev`` held over the last ``dt`` through the current's
        lag (used by the switching-curve law only)."""
        if self.switching:
            lag = math.exp(-dt / self.tau) if self.tau > 0.0 else 0.0
            self.current = u_prev + (self.current - u_prev) * lag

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
        if self.switching:
            return s * self._switching(far, abs(x2), s, brake, v_in, dt, y_d)
        v_c = self.stop_speed(far + self.distance(v_in, brake, dt), brake, dt)
        return s * min(abs(e), self.ratio * v_c)

    def _switching(
        self, far: float, v: float, s: float, brake: float, v_in: float, dt: float, y_d: float
    ) -> float:
        """The error magnitude of the switching-curve law (``reach < 1``): at the supply until
        the curve (with the lag ``dt + L/R``), then sliding on it at :data:`AUTHORITY`."""
        late = dt + self.tau
        if not self.braking:
            if v < self.stop_speed(far + self.distance(v_in, brake, late), brake, late):
                return self.ratio * v + 2.0 * self.v_supply / self.k1  # u_fb = 2 V: drive
            self.braking = True
        acc = s * self.b * self.current - self.k * v + self.drive - brake
        v_p = max(v + acc * late, 0.0)  # the state the command now acts on
        e_p = max(far - 0.5 * (v + v_p) * late, 0.0)
        planned = brake - (1.0 - AUTHORITY) * self.drive
        v_c = self.stop_speed(e_p + self.distance(v_in, planned), planned)
        band = max(SLIDE_BAND, self.drive * dt)  # no more correction than one period makes
        return self.ratio * v + self.v_supply / (band * self.k1) * (v_c - v_p)
