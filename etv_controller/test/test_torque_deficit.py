"""The push a small move shows its body lacks, and the law's use of the observer near its
set point."""

from __future__ import annotations

import pytest

from etv_controller.pdc import ControllerConfig, PDCController
from etv_controller.torque_deficit import DEADBAND, SLIDING, TorqueDeficit
from etv_design.synthesis import loop_gains

DT = 1e-3
MU, B = 135.0, 121.6  # [rad/s^2], [rad/s^2 / V]: dv-e5's friction and torque per volt


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


def test_the_designs_friction_along_the_motion_is_no_deficit():
    t = TorqueDeficit()
    t.update(1.0, 0.5, -MU, MU, B)
    assert t.push(1.0) == 0.0
    t.update(-1.0, -0.5, MU, MU, B)  # sliding down: the friction pushes up
    assert t.push(-1.0) == 0.0


def test_a_torque_the_model_lacks_is_pushed_on_the_side_it_was_seen():
    t = TorqueDeficit()
    t.update(1.0, 0.5, -MU - 0.8 * B, MU, B)  # the body resists 0.8 V more than the model
    assert t.push(1.0) == pytest.approx(0.8 - DEADBAND)
    assert t.push(-1.0) == 0.0
    t.edge()
    assert t.push(1.0) == 0.0


def test_a_stuck_plate_or_a_body_needing_less_says_nothing():
    t = TorqueDeficit()
    t.update(1.0, 0.5, -MU - 0.8 * B, MU, B)
    held = t.push(1.0)
    t.update(1.0, 0.5 * SLIDING, -MU - 5.0 * B, MU, B)  # not sliding: friction holds
    assert t.push(1.0) == held
    t.update(1.0, 0.5, 0.0, MU, B)  # sliding on less than the model's friction
    assert t.push(1.0) == 0.0


@pytest.mark.parametrize("speed", [0.6, 2.0])
def test_near_the_set_point_the_law_takes_the_lesser_velocity(gains, speed):
    """A plate moving at 0.6 rad/s (within the certified box) 5 mrad behind its reference
    (inside ``eso_zone``): a NUIO estimate 1.5 rad/s high (a weak motor's, off design) moves
    the command by less than 0.1 V with the observer's velocity near the set point, by
    ``K2`` x 1.5 without; a plate at 2 rad/s (outside the box) is braked on the NUIO's."""
    k2 = float(gains.K[0, 0, 1])
    diff = {}
    for near in (True, False):
        cfg = ControllerConfig(ki=0.0, adapt=False, eso_near=near)
        true, biased = PDCController(gains, cfg), PDCController(gains, cfg)
        for k in range(200):
            angle = 0.5 + speed * k * DT
            dt = DT if k else 0.0
            u_true = true.update(dt, (angle, speed), angle + 0.005)
            u_biased = biased.update(dt, (angle, speed + 1.5), angle + 0.005)
        diff[near] = u_true - u_biased
    if speed < 1.0:
        assert abs(diff[True]) < 0.1
    else:
        assert diff[True] == diff[False]
    assert diff[False] == pytest.approx(1.5 * k2, rel=0.05)
