"""The learned scale-down of the tracking law for a motor stronger than modelled."""

import pytest

from etv_controller.pdc import ControllerConfig
from etv_controller.static_gain import LO, StaticGain
from etv_core.errors import ParameterError


def test_holds_that_needed_less_voltage_scale_the_law_down():
    g = StaticGain(rate=0.8, deadband=0.05)
    g.learn(1.8, -0.54)  # the body held with 0.7 of the model's voltage
    assert g.g == pytest.approx(1.0 + 0.8 * (0.7 - 1.0))
    assert g.applied() == pytest.approx(g.g + 0.05)
    for _ in range(20):
        g.learn(1.8, (0.7 - g.g) * 1.8)
    assert g.g == pytest.approx(0.7)


def test_friction_scatter_a_weaker_motor_and_small_feedforward_leave_the_law_alone():
    g = StaticGain(rate=0.8, deadband=0.05)
    g.learn(1.8, 0.9)  # needed more: not learned (scaling up made stick-slip worse)
    assert g.g == 1.0 and g.applied() == 1.0
    g.learn(0.5, -0.4)  # |s| too small to tell a ratio
    assert g.g == 1.0
    g.learn(1.8, -0.05)  # scatter within the deadband
    assert g.applied() == 1.0
    g.learn(1.8, -50.0)
    assert g.g >= LO


def test_only_holds_at_rest_away_from_limp_home_are_sampled():
    assert StaticGain.informative(2e-4, 0.7)
    assert not StaticGain.informative(2e-3, 0.7)
    assert not StaticGain.informative(2e-4, 0.05)


@pytest.mark.parametrize("rate", [-0.1, 1.5, float("nan")])
def test_gain_rate_outside_0_1_is_refused(rate):
    with pytest.raises(ParameterError, match="gain_rate"):
        ControllerConfig(gain_rate=rate)
