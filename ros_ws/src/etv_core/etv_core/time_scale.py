"""A body's time scale against dv-e5's: how much faster it completes a reference move.

The loop design (``etv_design.synthesis.LOOP_DESIGN``) and the tracking law's rates
(``ki``, ``rest_speed``) were tuned on dv-e5. A body whose reduced model (12) is dv-e5's
with time compressed by ``c`` (``b, a21, lam, mu`` times ``c^2``, ``av`` times ``c``) moves
exactly ``c`` times faster, and the same loop with every rate times ``c`` does to it
exactly what the nominal loop does to dv-e5. :func:`time_scale` gives that ``c`` for any
body: the bang-bang floor of :data:`REFERENCE_MOVE` on the reduced model, dv-e5's over
the body's (:func:`reference_move_time`).
"""

from __future__ import annotations

import math

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, ReducedParams

REFERENCE_MOVE = 0.3
"""[rad] the move whose floor defines the time scale: upwards, centred between the stops."""


def bang_bang_time(step: float, accel: float, brake: float, k: float) -> float:
    """Floor [s] of a move of ``step`` rad from rest to rest on ``x'' = -k x' + a``: full
    push ``a = accel`` then full braking ``a = -brake`` (``accel, brake, k > 0``), in
    closed form per phase, the switch found by bisection."""
    if not (step > 0.0 and accel > 0.0 and brake > 0.0 and k > 0.0):
        raise ParameterError(
            f"bang_bang_time needs step, accel, brake, k > 0, got {step}, {accel}, {brake}, {k}"
        )

    def push(t: float) -> tuple[float, float]:  # (distance, speed) after t of full push
        e = -math.expm1(-k * t)
        return accel / k * t - accel / k**2 * e, accel / k * e

    def stop(v: float) -> tuple[float, float]:  # (distance, time) to brake from v to rest
        q = math.log1p(k * v / brake)
        return v / k - brake / k**2 * q, q / k

    lo, hi = 0.0, step * k / accel + 1.0 / k  # push(hi) alone covers the step
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        x, v = push(mid)
        if x + stop(v)[0] < step:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    x, v = push(hi)
    return hi + stop(v)[1]


def reference_move_time(params: ReducedParams) -> float:
    """The floor [s] of :data:`REFERENCE_MOVE` on the reduced model at the supply: upwards,
    centred between the stops, the spring, preload and friction taken at the centre."""
    p = params
    centre = 0.5 * (p.theta_min + p.theta_max)
    spring = p.a21 * (centre - p.x10) - p.lam * math.copysign(1.0, centre - p.x10)
    drive = p.b * p.v_supply
    accel, brake = drive + spring - p.mu, drive - spring + p.mu
    if not (p.b > 0.0 and -p.av > 0.0 and accel > 0.0 and brake > 0.0):
        raise ParameterError(
            "no time scale: the reduced model needs b > 0, av < 0 and a supply that moves "
            f"the plate against spring and friction (b = {p.b:.4g}, av = {p.av:.4g}, "
            f"net push {accel:.4g} rad/s^2)"
        )
    return bang_bang_time(REFERENCE_MOVE, accel, brake, -p.av)


def time_scale(params: ReducedParams | PhysicalParams) -> float:
    """``c``: dv-e5's :func:`reference_move_time` over the body's (1.0 for dv-e5 exactly)."""
    return reference_move_time(PhysicalParams().reduced()) / reference_move_time(params.reduced())
