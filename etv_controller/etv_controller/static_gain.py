"""The tracking law's scale-down for a motor stronger than modelled, learned at holds.

The feed-forward, the friction compensation and the feedback are in volts of the design's
motor. A stronger motor (R or Kt=Kv off towards more torque per volt) turns the friction
compensation ``mu/b sat(e / band)`` into a relay stronger than the friction it meets, and
the plate hunts around small set points without settling (R -30 %: 0.01 rad steps never
settle). At the end of a hold where the plate rested within 1 mrad, the voltage that held
it, ``g s + z`` (``s`` the model's static feed-forward, ``z`` the integrator), over ``s``
is a sample of the voltage ratio the body needs. Friction scatters each sample by
+-0.2 (nominal dv-e5), so samples are taken only where the spring's voltage is large
(``|s| >= S_MIN``, at least ``ZONE`` from limp-home, where a preload error would read as a
ratio), clipped to ``[LO, 1]``, the estimate moves ``rate`` of the way to each, and the law
applies it beyond ``deadband`` of 1. Only a scale-down is learned: scaling up for a weaker
motor made stick-slip on other bodies worse (docs/CONTROL.md).
"""

from __future__ import annotations

S_MIN = 1.0  # [V] smallest static feed-forward a hold is sampled at
ZONE = 0.1  # [rad] holds closer to limp-home than this are not sampled
LO = 0.6  # smallest ratio sample
BAND = 1e-3  # [rad] a hold is sampled only if the plate rests this close to the reference


class StaticGain:
    """``g``: the learned voltage ratio; ``applied()`` is what the law multiplies by."""

    def __init__(self, rate: float, deadband: float):
        self.rate, self.deadband = float(rate), float(deadband)
        self.g = 1.0

    @staticmethod
    def informative(error: float, from_limp_home: float) -> bool:
        """Whether a plate resting with ``error`` at ``from_limp_home`` may be sampled."""
        return abs(error) < BAND and abs(from_limp_home) > ZONE

    def applied(self) -> float:
        """``g`` with ``deadband`` taken off its distance from 1."""
        return min(self.g + self.deadband, 1.0)

    def learn(self, s: float, z: float) -> None:
        """One hold's sample: static feed-forward ``s`` [V] and integrator ``z`` [V]."""
        if abs(s) < S_MIN:
            return
        self.g += self.rate * (min(max(self.g + z / s, LO), 1.0) - self.g)
