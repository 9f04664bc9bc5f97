"""The friction compensation's scale, cut when the plate hunts around its set point.

At rest the tracking law pushes through stiction with ``c sat(e / band)``, ``c = mu/b``
in volts of the design's motor. On a body with more torque per volt (or less friction)
than the design, ``c`` exceeds the friction ``f`` it meets. The loop switches the relay
``tau`` late (sampling, the current's ``L/R``, the estimate), so over a cycle
``x = A sin(w t)`` about the set point the relay's first harmonic has a part
``(4 c / pi A) sin(w tau)`` in phase with the velocity, against Coulomb friction's
``(4 f / pi A)``: a limit cycle wherever ``c sin(w tau) > f`` in the body's volts
(describing function; both scale as ``1/A``, so no amplitude is safe). Seeded bodies with
1.2-1.3 x the torque per volt hunt +-1.3 mrad with a 15 ms period (``docs/CONTROL.md``).

A hunting plate says so itself: it reverses across the set point by more than the sensor
can fake (``REVERSAL``: from beyond ``-0.8`` to beyond ``+0.8 mrad`` or back) in
excursions no larger than the relay's own range (``NEAR``, ``c / K1 = 4 mrad``: beyond it
the linear loop dominates), ``CHAIN`` times in a row, and periodically, as a limit cycle
does: each half period at most ``HALF`` ticks and within ``SPACING`` of the one before
(the bodies that hunt: 7-8 ticks; an arrival's ringing decays 99 % a half cycle and
sensor noise reverses at random spacings). From the ``CHAIN``-th reversal on, each
multiplies the scale by ``cut`` (down to ``FLOOR``) until the cycle dies. A plate stuck
beyond ``STALL_ERROR`` for ``STALL`` ticks (the compensation now too weak to break it
away) divides it by ``cut`` again (up to 1). Every new set point restores 1: the approach
and its creep get the full compensation (a scale kept across edges slowed the +-20 %
campaign's small steps more than the cycles it prevented cost), and a body that hunts is
seen again within two periods. A plate that never hunts keeps 1, the law of before.
"""

from __future__ import annotations

REVERSAL = 8e-4
"""[rad] an excursion beyond this (2 sensor quanta, 4 noise deviations) is the plate's."""
NEAR = 4e-3
"""[rad] excursions larger than this are the linear loop's, not the relay's (mu / (b K1))."""
CHAIN = 4
"""Reversals in a row, each ending an excursion within ``NEAR``, that make a cycle."""
HALF = 12
"""[ticks] longest half period of a cycle (the relay's: 7-8 ticks on the bodies that hunt)."""
SPACING = 2.0
"""A cycle is periodic: each half period within this factor of the one before."""
FLOOR = 0.5
"""Smallest scale: with it the nominal body still stalls within 1 mrad of the set point
(``F / (s F / band + K1) <= 1 mrad`` needs ``s >= 0.38``)."""
STALL = 10
"""[ticks] a plate stuck this long beyond ``STALL_ERROR`` needs more compensation."""
STALL_ERROR = 5e-4
"""[rad] the compensation's ramp (``friction_band``): beyond it the plate already gets all of
the scaled compensation."""


class HuntingGuard:
    """``update(e, holding, stuck)`` each tick; ``scale`` multiplies the compensation."""

    def __init__(self, cut: float):
        self.cut = float(cut)
        self.edge()

    def edge(self) -> None:
        """A new set point: the full compensation for its approach, whose first excursion
        is not a reversal."""
        self.scale = 1.0
        self._side = 0  # side of the set point the plate was last seen beyond REVERSAL
        self._peak = 0.0  # largest |e| since it got there
        self._chain = 0  # reversals in a row, each ending an excursion within NEAR
        self._since = 0  # ticks since the last reversal
        self._half = 0  # ticks between the last two reversals (0: none yet)
        self._stuck = 0  # ticks stuck beyond STALL_ERROR

    def _count(self) -> None:
        """A reversal ends an excursion: it continues the cycle if within ``NEAR``, at most
        ``HALF`` after the last reversal and within ``SPACING`` of the half period before."""
        h, t = self._half, self._since
        if self._peak >= NEAR:
            self._chain, self._half = 0, 0
        elif self._chain and t <= HALF and (not h or h <= SPACING * t and t <= SPACING * h):
            self._chain, self._half = self._chain + 1, t
        else:
            self._chain, self._half = 1, 0
        self._since = 0

    def update(self, e: float, holding: bool, stuck: bool) -> None:
        """One tick: the angle error ``e``; ``holding``: the reference is at rest;
        ``stuck``: the angle has not moved over the last ticks."""
        if not holding:
            self.edge()
            return
        side = 1 if e > REVERSAL else (-1 if e < -REVERSAL else 0)
        self._since += 1
        if side and side != self._side:
            if self._side:  # a reversal: it ends the excursion on the other side
                self._count()
                if self._chain >= CHAIN:
                    self.scale = max(self.scale * self.cut, FLOOR)
            self._side, self._peak = side, 0.0
        self._peak = max(self._peak, abs(e))
        self._stuck = self._stuck + 1 if stuck and abs(e) > STALL_ERROR else 0
        if self._stuck >= STALL:
            self.scale = min(self.scale / self.cut, 1.0)
            self._stuck = 0
