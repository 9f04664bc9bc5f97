"""The braking curve: the law's switching line lies on the body's own braking curve."""

from __future__ import annotations

import math

import pytest

from etv_controller.braking import BrakingCurve
from etv_design.synthesis import loop_gains

BOX, DT = 0.01, 1e-3


@pytest.fixture
def curve():
    c = BrakingCurve(loop_gains("dv-e5"), 12.0, BOX)
    c.edge()
    return c


def test_stop_speed_inverts_the_stopping_distance(curve):
    for brake in (800.0, 1600.0, 4000.0):
        for d in (1e-4, 0.01, 0.1, 0.5):
            for dt in (0.0, DT):
                v = curve.stop_speed(d, brake, dt)
                assert curve.distance(v, brake, dt) == pytest.approx(d, rel=1e-10)
    # the undamped limit: v^2 / (2 a) for speeds far below a / k
    assert curve.distance(0.01, 1600.0) == pytest.approx(0.01**2 / 3200.0, rel=1e-3)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("v", [20.0, 30.0, 40.0])
def test_on_the_curve_the_feedback_switches_exactly(curve, sign, v):
    """At the state where the body, braking at the supply from ``v``, stops at the box's
    edge with the linear law's speed there, ``K1 e_seen = K2 v``: the command switches."""
    y_d = 0.8
    brake = curve.drive + curve.plate.mu - sign * curve.spring(y_d)
    v_in = BOX / curve.ratio
    e = BOX + curve.distance(v, brake, DT) - curve.distance(v_in, brake, DT)
    seen = curve.error(sign * e, sign * v, y_d, DT)
    if curve.ratio * v < e:  # the line would brake later than the body can: the curve rules
        assert seen == pytest.approx(sign * curve.ratio * v, rel=1e-9)
    else:
        assert seen == sign * e


def test_unchanged_inside_the_box_moving_away_and_never_later(curve):
    assert curve.error(0.009, 30.0, 0.8, DT) == 0.009
    curve.edge()
    assert curve.error(0.3, -5.0, 0.8, DT) == 0.3  # moving away from the reference
    assert curve.error(-0.3, 5.0, 0.8, DT) == -0.3
    for e in (0.02, 0.1, 0.3, 1.0):
        for v in (1.0, 10.0, 30.0, 60.0):
            assert 0.0 < curve.error(e, v, 0.8, DT) <= e
            assert 0.0 > curve.error(-e, -v, 0.8, DT) >= -e
    # continuous at the box's edge
    assert curve.error(BOX * (1 + 1e-9), 30.0, 0.8, DT) == pytest.approx(BOX, rel=1e-6)
    assert math.isfinite(curve.error(1.5, 1e-9, 0.8, DT))


def test_only_moves_to_a_new_set_point_are_shaped(curve):
    """Armed by an edge, disarmed in the box: a knock at a hold meets the line."""
    assert curve.error(0.3, 30.0, 0.8, DT) < 0.3
    assert curve.error(0.005, 1.0, 0.8, DT) == 0.005  # reached the box
    assert curve.error(0.3, 30.0, 0.8, DT) == 0.3  # knocked away: not shaped
    curve.edge()
    assert curve.error(0.3, 30.0, 0.8, DT) < 0.3
