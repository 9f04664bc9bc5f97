"""The physical floor of a move: one-switch bang-bang at the supply voltage.

From rest at ``theta_from`` (zero current), apply ``+v_supply`` towards the
target, switch once to ``-v_supply`` and arrive at rest at ``theta_to``; the
switch instant is found by bisection on the full plant model (inductance,
back-EMF, friction, spring, preload). No controller limited to the supply can
complete the move faster; settling-time figures are quoted against this.
"""

from __future__ import annotations

import math

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams
from etv_plant.plant import ThrottlePlant


def _arrival(
    params: PhysicalParams, theta_from: float, switch: float, sign: float, dt: float, horizon: float
) -> tuple[float, float]:
    """(angle, time) at which the plate first comes to rest after switching at ``switch``."""
    plant = ThrottlePlant(params, theta_init=theta_from, max_substep=dt)
    t = 0.0
    while t < horizon:
        u = sign * params.v_supply if t < switch else -sign * params.v_supply
        plant.step(dt, u)
        t += dt
        if t > switch and (plant.omega * sign <= 0.0):
            return plant.theta, t
    return plant.theta, t


def min_move_time(
    params: PhysicalParams,
    theta_from: float,
    theta_to: float,
    dt: float = 1e-5,
    horizon: float = 1.0,
) -> float:
    """Minimum time [s] to move the plate between two angles at rest, within the stops."""
    for name, v in (("theta_from", theta_from), ("theta_to", theta_to)):
        if not (math.isfinite(v) and params.theta_min < v < params.theta_max):
            raise ParameterError(f"{name} must lie strictly between the stops, got {v!r}")
    if theta_to == theta_from:
        return 0.0
    sign = 1.0 if theta_to > theta_from else -1.0
    lo, hi = 0.0, horizon
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        angle, _ = _arrival(params, theta_from, mid, sign, dt, horizon)
        if (angle - theta_to) * sign < 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < dt:
            break
    return _arrival(params, theta_from, hi, sign, dt, horizon)[1]
