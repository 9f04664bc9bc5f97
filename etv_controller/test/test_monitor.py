"""The level-2 monitor's pure core: each fault class, its debounce, and no false alarm."""

from __future__ import annotations

import math

import pytest

from etv_controller.monitor import Level2Monitor, MonitorConfig
from etv_core.errors import ParameterError

DT = 1e-3
LO, HI = -0.05, 1.65


def _run(m, ticks, y1, y2=None, y_d=None, driving=True, speed=0.0):
    """``ticks`` ticks; the plate moves at ``speed``; returns the tick of the fault."""
    for _ in range(ticks):
        a = y2 if y2 is not None else LO + HI - y1
        m.update(DT, y1, a, y1 if y_d is None else y_d, driving)
        y1 += speed * DT
    return m.fault_tick


def test_disagreement_needs_its_debounce_and_latches():
    m = Level2Monitor(MonitorConfig(), LO, HI)
    _run(m, 199, 0.8, y2=LO + HI - 0.8 + 0.1)  # 0.1 rad apart for 199 ms: not yet
    assert m.fault is None
    _run(m, 1, 0.8, y2=LO + HI - 0.8 + 0.1)
    assert m.fault == "sensor_disagreement" and m.fault_tick == 199
    _run(m, 1000, 0.8)  # agreeing again: stays latched until restart
    assert m.fault == "sensor_disagreement"


def test_a_dropout_is_not_a_disagreement_and_small_differences_pass():
    m = Level2Monitor(MonitorConfig(), LO, HI)
    _run(m, 1000, math.nan)
    _run(m, 1000, 0.8, y2=LO + HI - 0.8 + 0.08)  # 0.08 rad < 5 % of travel
    assert m.fault is None


def test_jam_and_runaway():
    jam = Level2Monitor(MonitorConfig(), LO, HI)
    assert _run(jam, 200, 0.1, y_d=0.8) == 149  # 0.7 rad off and not moving: jam at 150 ms
    assert jam.fault == "jam"
    moving = Level2Monitor(MonitorConfig(), LO, HI)
    _run(moving, 150, 0.1, y_d=1.5, speed=5.0)  # a slow move towards the demand: fine
    assert moving.fault is None
    run = Level2Monitor(MonitorConfig(), LO, HI)
    _run(run, 100, 0.3, y_d=0.0, speed=10.0)  # away from the demand at 10 rad/s
    assert run.fault == "runaway" and run.fault_tick < 45
    off = Level2Monitor(MonitorConfig(), LO, HI)
    _run(off, 1000, 0.1, y_d=0.8, driving=False)  # the bridge is off: limp-home is meant
    assert off.fault is None


def test_config_is_checked():
    with pytest.raises(ParameterError, match="monitor.jam_time"):
        MonitorConfig(jam_time=0.0)
    with pytest.raises(ParameterError, match="monitor.enabled"):
        MonitorConfig(enabled="yes")
    disabled = Level2Monitor(MonitorConfig(enabled=False), LO, HI)
    assert _run(disabled, 500, 0.1, y_d=0.8) is None
