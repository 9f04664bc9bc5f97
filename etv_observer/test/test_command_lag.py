"""The current's lag fed to the observer: exact period mean of a first-order lag."""

import math

import pytest

from etv_core.errors import ParameterError
from etv_observer.command_lag import CurrentLag, electrical_lag
from etv_observer.residual import ResidualConfig


def test_period_mean_of_the_lag_matches_a_fine_integration():
    tau, dt = 1e-3, 1e-3
    lag = CurrentLag(tau)
    fine, x = 1000, 0.0
    for u in (12.0, -12.0, 4.5, 4.5):
        mean = lag.update(dt, u)
        h, acc = dt / fine, 0.0
        for _ in range(fine):  # exact per sub-step: x -> u + (x - u) exp(-h / tau)
            nxt = u + (x - u) * math.exp(-h / tau)
            acc += u * h + (x - u) * tau * (1.0 - math.exp(-h / tau))
            x = nxt
        assert mean == pytest.approx(acc / dt, rel=1e-9)
        assert lag.state == pytest.approx(x, rel=1e-9)
    held = [lag.update(dt, 3.0) for _ in range(50)]
    assert held[-1] == pytest.approx(3.0, abs=1e-12)  # a held command: the current follows
    assert CurrentLag(0.0).update(dt, 7.0) == 7.0  # tau 0: the reduced model's instant current
    with pytest.raises(ValueError, match="tau"):
        CurrentLag(-1.0)


def test_electrical_lag_is_l_over_r_of_the_design():
    from etv_design.synthesis import loop_gains

    assert electrical_lag(loop_gains("dv-e5")) == pytest.approx(0.0015 / 1.5)


@pytest.mark.parametrize(
    "field, value", [("bias_time", 0.0), ("bias_max", -1.0), ("model_spread", math.nan)]
)
def test_residual_model_error_settings_are_checked(field, value):
    with pytest.raises(ParameterError, match=f"residual.{field}"):
        ResidualConfig(**{field: value})
