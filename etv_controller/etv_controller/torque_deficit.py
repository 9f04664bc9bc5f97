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
supply after a knock reads 4 V short, which it is not at the hold). It is kept for the
side of the set point it was learned on (a weak motor lacks volts pushing against the
spring and has them to spare letting it pull); every new set point clears it (carried to
set points within 0.05 rad it did not fix the return edges it was meant for, and where
the limp-home detent lies between two set points it pushed the wrong way,
``docs/CONTROL.md``).
"""

from __future__ import annotations

SLIDING = 0.1
"""[rad/s] observer velocity towards the set point that counts as sliding (2.5 x its noise,
0.041 rad/s standard deviation at 300 1/s on the paper's sensor)."""
DEADBAND = 0.1
"""[V] deficit ignored (2.5 x the observer's ``d`` noise, 0.040 V standard deviation)."""


class TorqueDeficit:
    """``update`` each tick within the zone; ``push(side)`` [V, >= 0] towards ``side``."""

    def __init__(self):
        self.volts = 0.0
        self.side = 0.0

    def edge(self) -> None:
        """A new set point: what the last move showed belonged to its place and side."""
        self.volts = self.side = 0.0

    def update(self, side: float, omega: float, d: float, mu: float, b: float) -> None:
        """``side`` +-1 of the set point from the plate, the observer's velocity ``omega``
        [rad/s] and torque error ``d`` [rad/s^2], the model's friction ``mu`` [rad/s^2] and
        torque per volt ``b``."""
        if omega * side > SLIDING:
            self.volts = max(0.0, -(d * side + mu) / b - DEADBAND)
            self.side = side

    def push(self, side: float) -> float:
        """The deficit learned on ``side`` (0 on the other)."""
        return self.volts if side == self.side else 0.0
