"""A body's time scale: exact for time-compressed dv-e5, the closed-form floor checked."""

from __future__ import annotations

import dataclasses

import pytest

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, load_parameter_set
from etv_core.time_scale import bang_bang_time, reference_move_time, time_scale

NOMINAL = PhysicalParams()


def compressed(c: float) -> PhysicalParams:
    """dv-e5 with time compressed by ``c``: b, a21, lam, mu x c^2, av x c, L/R / c."""
    p = NOMINAL
    return dataclasses.replace(p, J=p.J / c**2, B=p.B / c, Kv=p.Kv / c, L=p.L / c)


def test_dv_e5_has_time_scale_one_exactly():
    assert time_scale(NOMINAL) == 1.0
    assert time_scale(load_parameter_set("dv-e5")) == 1.0


@pytest.mark.parametrize("c", [0.6, 1.3, 2.0])
def test_time_compressed_body_has_exactly_that_time_scale(c):
    r, n = compressed(c).reduced(), NOMINAL.reduced()
    assert r.b == pytest.approx(c**2 * n.b) and r.av == pytest.approx(c * n.av)
    assert time_scale(compressed(c)) == pytest.approx(c, rel=1e-12)


def test_closed_form_floor_matches_a_fine_integration():
    accel, brake, k, step = 1400.0, 1700.0, 50.0, 0.3
    t_floor = bang_bang_time(step, accel, brake, k)

    def arrival(switch: float, dt: float = 1e-6) -> tuple[float, float]:
        """(angle, time) at rest after pushing until ``switch``, semi-implicit Euler."""
        x = v = t = 0.0
        while t < switch or v > 0.0:
            v += dt * (-k * v + (accel if t < switch else -brake))
            x += dt * v
            t += dt
        return x, t

    lo, hi = 0.0, t_floor  # the switch whose arrival is the step, by bisection
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if arrival(mid)[0] < step else (lo, mid)
    assert arrival(hi)[1] == pytest.approx(t_floor, abs=5e-6)
    assert 0.0 < reference_move_time(NOMINAL.reduced()) < 0.05


def test_a_body_without_time_scale_is_refused_in_one_line():
    with pytest.raises(ParameterError, match="no time scale: .*b = -30"):
        time_scale(load_parameter_set("paper-table1"))
    with pytest.raises(ParameterError, match="needs step, accel, brake, k > 0"):
        bang_bang_time(0.3, 1.0, 1.0, 0.0)
