"""The PDC controller core: feed-forward holds the plate, feedback, saturation, integrator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from etv_controller.pdc import EDGE_HOLDOFF, ControllerConfig, PDCController
from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams
from etv_design.synthesis import loop_gains

P = PhysicalParams()


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


@pytest.mark.parametrize("ref", [0.05, 0.6, 1.4])
def test_feed_forward_at_rest_is_the_spring_hold_voltage(gains, ref):
    ctrl = PDCController(gains, ControllerConfig(ki=0.0))
    u = ctrl.update(1e-3, (ref, 0.0), ref)
    spring = P.m1 * (ref - P.theta0) + math.copysign(P.D, ref - P.theta0)
    assert u == pytest.approx(P.R / P.Kt * spring, rel=1e-9)  # crisp x2 = 0: friction halves cancel


def test_feedback_is_minus_k_times_the_error(gains):
    ctrl = PDCController(gains, ControllerConfig(ki=0.0, friction_band=0.0))
    ref, e = 0.8, np.array([0.004, -0.3])
    u0 = ctrl.update(1e-3, (ref, -0.3), ref)  # same premises, zero angle error
    u1 = ctrl.update(1e-3, (ref + e[0], e[1]), ref)
    k = gains.K[0, 0]
    assert u1 - u0 == pytest.approx(-k[0] * e[0], rel=1e-6)


def test_saturation_and_anti_windup(gains):
    ctrl = PDCController(gains, ControllerConfig(ki=5000.0, integral_zone=0.05))
    assert ctrl.update(1e-3, (0.1, 0.0), 1.5) == 12.0
    assert ctrl.update(1e-3, (1.5, 0.0), 0.1) == -12.0
    assert ctrl.z == 0.0  # outside the zone: no integration
    for _ in range(100):
        ctrl.update(1e-3, (0.59, 0.0), 0.6)  # small constant error inside the zone
    # the jump to 0.6 is an edge: the integrator waits EDGE_HOLDOFF ticks, then integrates
    assert ctrl.z == pytest.approx(5000.0 * 0.01 * 1e-3 * (100 - EDGE_HOLDOFF), rel=1e-6)


def test_no_integration_while_the_plate_approaches(gains):
    ctrl = PDCController(gains, ControllerConfig(ki=5000.0, integral_zone=0.05))
    ctrl.update(1e-3, (0.55, 0.0), 0.55)
    for k in range(40):  # the plate moving at 1 rad/s towards a reference 0.04 rad away
        ctrl.update(1e-3, (0.55 + 1e-3 * k, 1.0), 0.59)
    assert ctrl.z == 0.0


@pytest.mark.parametrize("e", [2e-3, -2e-3, 2e-4])
def test_friction_compensation_at_rest_pushes_towards_the_reference(gains, e):
    plain = PDCController(gains, ControllerConfig(ki=0.0, friction_band=0.0))
    comp = PDCController(gains, ControllerConfig(ki=0.0, friction_band=5e-4))
    ref = 0.8
    mu_volts = P.Fs * P.R / P.Kt  # 1.11 V: the stiction band in volts
    extra = comp.update(1e-3, (ref - e, 0.0), ref) - plain.update(1e-3, (ref - e, 0.0), ref)
    assert extra == pytest.approx(mu_volts * max(-1.0, min(1.0, e / 5e-4)), rel=1e-6)


def test_reference_velocity_and_acceleration_are_fed_forward(gains):
    """On a smooth reference the law adds the model's inverse along the trajectory (velocity,
    acceleration, friction in the direction of motion) and stops braking the velocity."""
    # the estimate fed here is no body's response to the command: nothing to adapt to
    ff = PDCController(gains, ControllerConfig(ki=0.0, adapt=False))
    static = PDCController(
        gains, ControllerConfig(ki=0.0, reference_feedforward=False, adapt=False)
    )
    w, dt = 2 * math.pi * 2.0, 1e-3
    diff = []
    for k in range(60):
        t = k * dt
        r, v = 0.75 - 0.3 * math.cos(w * t), 0.3 * w * math.sin(w * t)
        diff.append(ff.update(dt, (r, v), r) - static.update(dt, (r, v), r))
    # at t = 59 ms: r'' = 0.3 w^2 cos(w t) ~ 31 rad/s^2, r' ~ 3.6 rad/s; b ~ 121.6 rad/s^2/V
    red = gains.reduced_params()
    t = 59 * dt
    acc, vel = 0.3 * w * w * math.cos(w * t), 0.3 * w * math.sin(w * t)
    k2 = float(
        np.array(ff._membership.weights2(r - ff._x10, v)) @ ff._K[:, 1]
    )  # static: -k2 x2; 2-DOF: -k2 (x2 - r')
    expected = k2 * vel + (acc - red.av * vel + red.mu) / red.b  # + friction, moving up
    assert diff[-1] == pytest.approx(expected, rel=0.02)


def test_papers_law_20(gains):
    ctrl = PDCController(gains, ControllerConfig(strategy="paper"))
    x, yd = (0.3, 0.2), 1.0
    expected = -(gains.K[0, 0] @ np.array(x) + yd)
    assert ctrl.update(1e-3, x, yd) == pytest.approx(max(-12, min(12, expected)))


def test_bad_input_and_config(gains):
    ctrl = PDCController(gains)
    u = ctrl.update(1e-3, (0.5, 0.0), 0.5)
    assert ctrl.update(1e-3, (math.nan, 0.0), 0.5) == u and ctrl.rejected == 1
    assert ctrl.update(1e-3, (0.5, 0.0), math.inf) == u and ctrl.rejected == 2
    with pytest.raises(ValueError):
        ctrl.update(-1.0, (0.5, 0.0), 0.5)
    with pytest.raises(ParameterError, match="strategy"):
        ControllerConfig(strategy="bang")
    with pytest.raises(ParameterError, match="ki"):
        ControllerConfig(ki=-1.0)


def test_a_resting_plate_is_not_braked_by_a_drifting_velocity_estimate(gains):
    """Off design the NUIO's velocity drifts while the plate rests; once the angle has not
    moved for the rest window, the law uses the angle's rate (0) instead of the estimate."""
    biased = PDCController(gains, ControllerConfig(ki=0.0))
    clean = PDCController(gains, ControllerConfig(ki=0.0))
    for _ in range(8):
        ub = biased.update(1e-3, (0.795, 3.0), 0.8)
        uc = clean.update(1e-3, (0.795, 0.0), 0.8)
    assert ub == pytest.approx(uc, abs=1e-12)
    moving = PDCController(gains, ControllerConfig(ki=0.0))
    for k in range(8):  # the angle moves at 3 rad/s: the estimate is used
        um = moving.update(1e-3, (0.77 + 3e-3 * k, 3.0), 0.8)
    k2 = float(np.array(moving._membership.weights2(0.791 - moving._x10, 3.0)) @ moving._K[:, 1])
    assert um < clean.update(1e-3, (0.791, 0.0), 0.8) - 0.5 * k2 * 3.0


def test_adaptation_is_the_nominal_law_until_the_plate_slides(gains):
    """A plate that has not slid gives the body estimate nothing: the adaptive law commands
    what the nominal one does, tick for tick."""
    on, off = (PDCController(gains, ControllerConfig(adapt=a)) for a in (True, False))
    rng = np.random.default_rng(3)
    for k in range(300):
        ref = 0.8 if k < 150 else 0.81
        x = (0.8 + 4e-4 * rng.integers(-1, 2), float(rng.normal(0.0, 0.2)))
        assert on.update(1e-3, x, ref) == pytest.approx(off.update(1e-3, x, ref), abs=1e-9)
    assert on._est.samples == 0 and on._bias.beta == 0.0
