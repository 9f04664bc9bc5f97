"""The power stage: drive, brake and off, against an event-driven reference."""

from __future__ import annotations

import math

import pytest
from hybrid_reference import spring_return_time

from etv_core.parameters import load_parameter_set
from etv_plant.plant import ThrottlePlant
from etv_plant.power_stage import BRAKE, DRIVE, OFF, PowerStage, state_of

P = load_parameter_set("dv-e5")
DT = 1e-4


def _at_open_stop() -> ThrottlePlant:
    plant = ThrottlePlant(P)
    for _ in range(3000):  # 0.3 s at 12 V: on the stop, current at 12 V / R
        plant.step(DT, 12.0)
    assert plant.theta == P.theta_max and plant.current == pytest.approx(12.0 / P.R)
    return plant


def return_times(state: str) -> tuple[float, float, float]:
    """(first reaching theta0, captured at theta0, closest to the closed stop) after the
    bridge leaves drive on the open stop; the crossing interpolated within a step."""
    plant = _at_open_stop()
    plant.power_stage.set(state)
    first, low, prev = None, math.inf, plant.theta
    for k in range(1, 30001):
        plant.step(DT, 12.0)  # the command is ignored unless driving
        low = min(low, plant.theta)
        if first is None and plant.theta <= P.theta0:
            first = (k - 1 + (prev - P.theta0) / (prev - plant.theta)) * DT
        prev = plant.theta
        if first is not None and plant.stuck and plant.theta == P.theta0:
            return first, k * DT, low
    raise AssertionError("never captured at theta0")


@pytest.mark.parametrize("state", [OFF, BRAKE])
def test_return_to_limp_home_matches_the_event_driven_reference(state):
    first, captured, low = return_times(state)
    ref = spring_return_time(P, 12.0 / P.R, state)
    assert first == pytest.approx(ref, abs=2e-5)  # measured: 1.4 us (off), 0.2 us (brake)
    if state == OFF:  # fast: undershoots to the closed stop, captured on the way back
        assert ref < 0.25 and low == P.theta_min and captured < 0.4
    else:  # the shorted motor brakes the plate: slow, no undershoot
        assert ref > 0.9 and low > P.theta_min and captured < 1.05


def test_off_current_free_wheels_to_zero_and_stays():
    plant = _at_open_stop()
    plant.power_stage.set(OFF)
    decay = P.L / P.R * math.log(1.0 + 8.0 * P.R / (P.v_supply + 1.4))  # 0.64 ms
    for _ in range(math.ceil(decay / DT) + 1):
        plant.step(DT, 12.0)
    assert plant.current == 0.0
    for _ in range(2000):
        plant.step(DT, 12.0)
        assert plant.current == 0.0
        assert plant.voltage_applied == pytest.approx(P.Kv * plant.omega, abs=0.05)  # back-EMF


def test_drive_is_the_clamped_command_and_brake_is_zero():
    stage = PowerStage(12.0, 0.383)
    assert stage.state == DRIVE and stage.fixed_voltage(20.0) == 12.0
    stage.set(BRAKE)
    assert stage.fixed_voltage(5.0) == 0.0
    stage.set(OFF)
    assert stage.fixed_voltage(5.0) is None
    assert stage.terminal_voltage(2.0, 0.0) == -13.4  # free-wheel into the supply
    assert stage.terminal_voltage(0.0, 100.0) == 13.4  # back-EMF beyond it: diodes conduct
    assert stage.settle(2.0, -0.1, 0.0) == 0.0 and stage.settle(0.0, 1e-6, 1.0) == 0.0
    with pytest.raises(ValueError, match="power stage state"):
        stage.set("coast")
    assert state_of(2.0) == DRIVE and state_of(0.0) == OFF and state_of(math.nan) is None
