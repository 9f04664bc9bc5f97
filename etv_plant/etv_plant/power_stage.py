"""The H-bridge power stage between the command and the motor (pure core, no ROS).

Three states, as a production throttle driver has them:

* ``drive``: the bridge applies the command, clamped to the supply.
* ``brake``: both low sides on, 0 V across the motor: the back-EMF drives a
  current through the armature resistance, so the motor brakes the plate
  (electrical damping ``Kt Kv / R``).
* ``off``: every switch open. A current still flowing free-wheels through the
  body diodes back into the supply, so the motor sees ``-sgn(i) (v_supply + 2
  v_diode)`` until the current reaches zero; then the diodes block, no current
  flows and the terminals show the back-EMF (unless it exceeds the supply plus two
  diode drops, when the diodes conduct again). The spring alone returns the plate.

The plant asks :meth:`PowerStage.terminal_voltage` for the voltage of every
sub-step and, in ``off``, lets :meth:`PowerStage.settle` stop a current the
diodes block (a current that crossed zero within the sub-step is set to zero).
"""

from __future__ import annotations

import math

from etv_core import contract
from etv_core.errors import ParameterError

DRIVE, BRAKE, OFF = "drive", "brake", "off"
STATES = (DRIVE, BRAKE, OFF)
CODE_OF = {
    DRIVE: contract.POWER_STAGE_DRIVE,
    BRAKE: contract.POWER_STAGE_BRAKE,
    OFF: contract.POWER_STAGE_OFF,
}
"""The /etv/power_stage/status code of each state."""
CODES = {
    contract.POWER_STAGE_DRIVE: DRIVE,
    contract.POWER_STAGE_BRAKE: BRAKE,
    contract.POWER_STAGE_OFF: OFF,
}
"""The ``/etv/power_stage`` request codes and the state each selects."""
DIODE_DROP = 0.7
"""[V] forward drop of one free-wheel (body) diode."""


def state_of(code: float) -> str | None:
    """The state a ``/etv/power_stage`` request selects, or None for an unknown code."""
    return CODES.get(code) if math.isfinite(code) else None


class PowerStage:
    """The bridge state and the voltage it puts across the motor."""

    def __init__(self, v_supply: float, kv: float, diode_drop: float = DIODE_DROP):
        if not (math.isfinite(diode_drop) and diode_drop >= 0.0):
            raise ParameterError(f"diode_drop must be finite and >= 0, got {diode_drop!r}")
        self.v_supply = float(v_supply)
        self.kv = float(kv)
        self.v_clamp = self.v_supply + 2.0 * diode_drop
        self.state = DRIVE

    def set(self, state: str) -> None:
        if state not in STATES:
            raise ValueError(f"power stage state must be one of {STATES}, got {state!r}")
        self.state = state

    def fixed_voltage(self, command: float) -> float | None:
        """The voltage held over a whole step (drive, brake), or None (off: per sub-step)."""
        if self.state == DRIVE:
            return min(max(float(command), -self.v_supply), self.v_supply)
        return 0.0 if self.state == BRAKE else None

    def terminal_voltage(self, current: float, omega: float) -> float:
        """``off``: the motor's terminal voltage at the start of a sub-step."""
        if current != 0.0:
            return -math.copysign(self.v_clamp, current)  # free-wheeling into the supply
        return min(max(self.kv * omega, -self.v_clamp), self.v_clamp)  # open: back-EMF

    def settle(self, before: float, after: float, omega: float) -> float:
        """``off``: the current after a sub-step that started at ``before``."""
        if before != 0.0:
            return 0.0 if after * before <= 0.0 else after
        return 0.0 if abs(self.kv * omega) <= self.v_clamp else after
