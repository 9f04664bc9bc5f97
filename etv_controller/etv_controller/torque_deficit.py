"""The push a small move shows its body needs beyond the model, from the torque observer.

Near a set point the law's static push (the spring's hold, the friction compensation, the
feedback) is in volts of the design's motor. On a body that needs more (a weaker motor, a
stiffer spring, more friction) the plate stops short of a small step and creeps under the
deficit until the integrator has wound it (``ki e``: tens of ms at a few mrad), and no
estimate of the body exists yet at a case's first edge (the online estimate needs 10 ms
of sliding at > 0.5 rad/s, which a 10 mrad move never gives). The torque observer's ``d``
(:mod:`etv_controller.torque_observer`) measures that deficit while the plate slides: its
model has no friction, so on the design's body a plate sliding towards the set point
reads ``d = -mu`` along the motion, and what lies beyond, ``-(d s + mu)`` (``s`` the set
point's side), is a torque the model lacks. It is taken only while the observer sees the
plate slide towards the set point (at rest ``d`` is whatever static friction holds: no
evidence; a stuck plate's ``d`` follows the push, and using it there wound the push up at
the observer's bandwidth), only where it opposes the motion (a body needing less is the
hunting guard's, :mod:`etv_controller.hunting`), beyond ``DEADBAND``, and only within the
small-move zone (the motor's share of ``d`` scales with the command: a weak motor at the
supply after a knock reads 4 V short, which it is not at the hold). It is kept per side
of the set point (a weak motor lacks volts pushing against the spring and has them to
spare letting it pull) and across small steps: a new set point within ``zone`` of the
last (the law's integral zone, 0.05 rad: the spring's torque changes by 0.05 x 41 rad/s^2
over it) keeps what the last moves showed there (a small step's return starts with what
its way out showed); a farther set point clears it.
"""

from __future__ import annotations

SLIDING = 0.1
"""[rad/s] observer velocity towards the set point that counts as sliding (2.5 x its noise,
0.041 rad/s standard deviation at 300 1/s on the paper's sensor)."""
DEADBAND = 0.1
"""[V] deficit ignored (2.5 x the observer's ``d`` noise, 0.040 V standard deviation)."""


class TorqueDeficit:
    """``update`` each tick within the zone; ``push(side)`` [V, >= 0] towards ``side``."""

    def __init__(self, zone: float):
        self.zone = float(zone)
        self.volts = {1.0: 0.0, -1.0: 0.0}
        self.place: float | None = None

    def edge(self, set_point: float | None = None) -> None:
        """A new set point: what the moves showed is kept if it lies within ``zone`` of the
        last one (the same body around the same place), else cleared."""
        if set_point is None or self.place is None or abs(set_point - self.place) > self.zone:
            self.volts = {1.0: 0.0, -1.0: 0.0}
        self.place = set_point

    def update(self, side: float, omega: float, d: float, mu: float, b: float) -> None:
        """``side`` +-1 of the set point from the plate, the observer's velocity ``omega``
        [rad/s] and torque error ``d`` [rad/s^2], the model's friction ``mu`` [rad/s^2] and
        torque per volt ``b``."""
        if omega * side > SLIDING:
            self.volts[side] = max(0.0, -(d * side + mu) / b - DEADBAND)

    def push(self, side: float) -> float:
        """The deficit learned on ``side``."""
        return self.volts[side]
