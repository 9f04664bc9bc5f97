"""The braking curve: the law's switching line lies on the body's own braking curve."""

from __future__ import annotations

import dataclasses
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


def _damped_curve(tmp_path, motor: float = 1.0) -> BrakingCurve:
    """The braking curve of dv-e5 with ``B = 0.05`` and its motor constant times ``motor``,
    designed for that body, after an edge."""
    from etv_core.parameters import PhysicalParams, as_dict

    p = PhysicalParams()
    body = dataclasses.replace(p, B=0.05, Kt=p.Kt * motor, Kv=p.Kv * motor)
    path = tmp_path / "damped.yaml"
    values = "".join(f"    {k}: {v!r}\n" for k, v in as_dict(body).items())
    path.write_text("/**:\n  ros__parameters:\n    model: physical\n" + values)
    c = BrakingCurve(loop_gains(str(path)), 12.0, BOX)
    c.edge()
    return c


@pytest.fixture
def damped(tmp_path):
    """dv-e5 with 5.7 x its viscous damping (``av`` -50.8 -> -70.4 1/s, reach 0.84): a body
    whose linear line never brakes at the supply, as seeds 2, 3, 7, 11 of the loop benchmark."""
    return _damped_curve(tmp_path)


def test_reach_says_whether_the_line_ever_brakes_at_the_supply(curve, damped):
    """``reach = 1 / (k K2/K1) - 1``: the share of the supply the line asks for from the body's
    top speed ``b V / k`` (spring and friction aside)."""
    for c in (curve, damped):
        top = c.drive / c.k
        asked = (top / c.ratio - c.k * top) / c.b  # the line's deceleration less the damping's
        assert asked / c.v_supply == pytest.approx(c.reach, rel=1e-12)
    assert curve.reach == pytest.approx(1.64, abs=0.01) and not curve.switching
    assert damped.reach == pytest.approx(0.84, abs=0.01) and damped.switching


def test_the_closed_form_stopping_distance_is_the_bodys(damped):
    """``d(v)`` against a numerical integration of ``v' = -k v - a`` to rest."""
    from scipy.integrate import solve_ivp

    for v0 in (2.0, 10.0, 20.0):
        for a in (500.0, 1600.0):
            rest = solve_ivp(
                lambda t, y: [y[1], -damped.k * y[1] - a],
                (0.0, 1.0),
                [0.0, v0],
                events=lambda t, y: y[1],
                rtol=1e-11,
                atol=1e-13,
            )
            assert damped.distance(v0, a) == pytest.approx(rest.y_events[0][0][0], rel=1e-7)


def u_fb(c, seen: float, v: float) -> float:
    return c.k1 * seen - c.ratio * c.k1 * v


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("v", [5.0, 10.0, 15.0])
def test_damped_body_switches_on_its_own_curve_with_the_current_lag(damped, sign, v):
    """At the supply until ``far = d(v) + v (dt + L/R)`` (plus the box's entry), then
    braking: the switch is the body's time-optimal one, not the linear line's."""
    y_d, late = 0.8, DT + damped.tau
    brake = damped.drive + damped.plate.mu - sign * damped.spring(y_d)
    v_in = BOX / damped.ratio
    e_s = BOX + damped.distance(v, brake, late) - damped.distance(v_in, brake, late)
    assert e_s < damped.ratio * v  # the line would have left the supply already
    for _ in range(20):  # the current at the supply, driving
        assert sign * u_fb(
            damped,
            (damped.track(DT, sign * 12.0), damped.error(sign * e_s * 1.001, sign * v, y_d, DT))[1],
            sign * v,
        ) == pytest.approx(24.0)
    assert not damped.braking
    seen = damped.error(sign * e_s * 0.999, sign * v, y_d, DT)
    assert damped.braking and sign * u_fb(damped, seen, sign * v) < 0.0  # braking from here


@pytest.mark.parametrize("motor", [1.0, 1.6])
def test_damped_body_slides_on_the_predicted_curve(tmp_path, motor):
    """Once braking, the command is ``(V / band) (v_c(e_p) - v_p)`` on the state predicted
    ``dt + L/R`` ahead with the current the commands have built; ``band`` is SLIDE_BAND or,
    for a motor whose period at the supply changes the speed by more (``b V dt``), that."""
    from etv_controller.braking import AUTHORITY, SLIDE_BAND

    damped = _damped_curve(tmp_path, motor)
    assert damped.switching
    band = SLIDE_BAND if motor == 1.0 else damped.drive * DT
    assert band >= SLIDE_BAND and (motor == 1.0 or band > 1.1 * SLIDE_BAND)

    y_d, v, e = 0.8, 8.0, 0.05
    damped.braking = True
    for _ in range(50):  # full braking current
        damped.track(DT, -12.0)
    seen = damped.error(e, v, y_d, DT)
    late = DT + damped.tau
    brake = damped.drive + damped.plate.mu - damped.spring(y_d)
    acc = -damped.b * 12.0 - damped.k * v + damped.drive - brake
    v_p = v + acc * late
    e_p = e - BOX - 0.5 * (v + v_p) * late
    planned = brake - (1.0 - AUTHORITY) * damped.drive
    v_c = damped.stop_speed(e_p + damped.distance(BOX / damped.ratio, planned), planned)
    assert u_fb(damped, seen, v) == pytest.approx(12.0 / band * (v_c - v_p), rel=1e-9)
    assert damped.error(0.009, v, y_d, DT) == 0.009  # in the box: the linear law
