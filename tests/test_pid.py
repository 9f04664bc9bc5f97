"""PID baseline: pole placement, feedforward, anti-windup, closed loop on the cores."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from etv_bringup.pid_tuning import tune_omega, tuning_run
from etv_controller.pdc import ControllerConfig
from etv_controller.pid import PIDController
from etv_core.errors import ParameterError
from etv_core.parameters import load_parameter_set
from etv_design.pid_design import DEFAULT_OMEGA, design_pid

P = load_parameter_set("dv-e5")
R = P.reduced()


@pytest.mark.parametrize("omega", [30.0, DEFAULT_OMEGA, 250.0])
def test_pole_placement_gives_a_triple_pole(omega):
    d = design_pid("dv-e5", omega)
    char = [1.0, R.b * d.kd - R.av, R.b * d.kp - R.a21, R.b * d.ki]
    np.testing.assert_allclose(char, np.poly([-omega] * 3), rtol=1e-12)
    # the setpoint weight puts the reference zero (spring feedforward included) on a pole
    zero = -R.b * d.ki / (R.b * d.kp * d.setpoint_weight - R.a21)
    assert zero == pytest.approx(-omega, rel=1e-12)
    assert d.tf == pytest.approx(d.kd / d.kp / 10.0)


def test_design_rejects_a_pole_slower_than_the_open_loop_damping():
    with pytest.raises(ParameterError, match="omega"):
        design_pid("dv-e5", -R.av / 3 - 1.0)
    with pytest.raises(ParameterError):
        design_pid("dv-e5", float("nan"))


def test_feedforward_holds_the_plate_against_spring_and_preload():
    d = design_pid("dv-e5")
    for angle in (0.0, 0.05, 0.5, math.pi / 2):
        s = math.copysign(1.0, angle - P.theta0)
        want = P.R / P.Kt * (P.m1 * (angle - P.theta0) + P.D * s)
        assert d.feedforward(angle) == pytest.approx(want, rel=1e-12)
    assert d.friction_compensation(1.0) == pytest.approx(P.R * P.Fs / P.Kt, rel=1e-12)
    assert d.friction_compensation(-1.0) == -d.friction_compensation(1.0)
    assert d.friction_compensation(0.0) == 0.0


def _linear_loop(d, step: float, t_end: float, dt: float = 1e-3):
    """The PID on the reduced model with a linear spring about theta0 and no sgn terms
    (no preload, no friction: their feedforward is zeroed too), exact ZOH."""
    A = np.array([[0.0, 1.0], [R.a21, R.av]])
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[1, 2] = A, R.b
    ex = expm(aug * dt)
    Ad, Bd = ex[:2, :2], ex[:2, 2]
    ctl = PIDController(dataclasses.replace(d, lam=0.0, mu=0.0))
    dev, u, ys = np.zeros(2), 0.0, []
    for k in range(int(round(t_end / dt))):
        if k:
            dev = Ad @ dev + Bd * u
        u = ctl.update(dt if k else 0.0, P.theta0 + dev[0], P.theta0 + step)
        ys.append(dev[0])
    return np.array(ys)


def test_linear_step_response_is_critically_damped():
    d = design_pid("dv-e5", 100.0)
    e = _linear_loop(d, 0.01, 0.2) / 0.01  # small step: no saturation
    assert e.max() <= 1.0 + 0.01  # no overshoot beyond 1 %
    t = np.arange(e.size) * 1e-3
    settled = np.abs(e - 1.0) <= 0.02
    first = t[np.flatnonzero(~settled)[-1] + 1]
    # omega^2 / (s + omega)^2 reaches 2 % at omega t = 5.83; discrete loop and filter: +50 %
    assert 5.83 / 100.0 * 0.8 <= first <= 5.83 / 100.0 * 1.5


def test_anti_windup_keeps_the_integrator_bounded_while_saturated():
    d = design_pid("dv-e5")
    ctl = PIDController(d, ControllerConfig(strategy="pid"))
    ctl.update(0.0, 0.1, 1.5)
    for _ in range(5000):  # the plate is blocked 1.4 rad short for 5 s
        u = ctl.update(1e-3, 0.1, 1.5)
    assert u == 12.0
    assert abs(ctl.integral) < 1e-9  # clamped from the first saturated tick
    # once the error reverses, the command leaves saturation at once (no wind-down)
    u = ctl.update(1e-3, 1.5, 1.49)
    assert u < 12.0


@pytest.mark.parametrize("angle", [0.02, 0.8, 1.3])
def test_a_loop_started_at_rest_away_from_limp_home_starts_at_its_hold_voltage(angle):
    d = design_pid("dv-e5")
    ctl = PIDController(d, ControllerConfig(strategy="pid"))
    hold = d.feedforward(angle)  # the spring and preload at the plate, no error
    assert ctl.update(0.0, angle, angle) == pytest.approx(hold, abs=1e-9)
    assert ctl.update(1e-3, angle, angle) == pytest.approx(hold, abs=1e-9)
    ctl.reset()  # after a reset (a fallback), again from the plate where it is
    assert ctl.update(0.0, angle, angle) == pytest.approx(hold, abs=1e-9)


def test_core_semantics():
    ctl = PIDController(design_pid("dv-e5"))
    with pytest.raises(ValueError):
        ctl.update(-1e-3, 0.1, 0.2)
    u = ctl.update(1e-3, 0.1, 0.2)
    assert ctl.update(1e-3, float("nan"), 0.2) == u and ctl.rejected == 1
    assert ctl.update(1e-3, 0.1, float("inf")) == u and ctl.rejected == 2
    i = ctl.integral
    ctl.update(0.0, 0.1, 0.2)  # dt == 0: no integration
    assert ctl.integral == i


def test_tuning_sweep_trades_itae_against_voltage_noise():
    rows = tune_omega("dv-e5", omegas=(40.0, DEFAULT_OMEGA))[1]
    slow, fast = rows
    assert fast["itae"] < 0.5 * slow["itae"]
    assert fast["rest_voltage_std"] > slow["rest_voltage_std"]
    assert max(r["max_overshoot_pct"] for r in rows) < 1.0


def test_tuning_run_is_deterministic():
    a = tuning_run(P, 80.0, duration=0.5)
    b = tuning_run(P, 80.0, duration=0.5)
    assert a == b


def test_closed_loop_on_the_cores_follows_the_pwm():
    from etv_bringup.metrics import edge_responses
    from etv_bringup.run import with_controller
    from etv_bringup.scenario import load_scenario
    from etv_bringup.simulate import simulate
    from etv_core import contract
    from etv_design.synthesis import loop_gains

    scenario = with_controller(load_scenario("paper").with_overrides(duration=3.0), "pid")
    assert scenario.sections["controller"]["strategy"] == "pid"
    out = simulate(scenario, loop_gains())
    t, y, r = out["t"], out[contract.TRUTH_ANGLE], out[contract.REFERENCE]
    edges = edge_responses(t, y, r)
    assert len(edges) == 1 and edges[0].settling_time < 0.25
    assert edges[0].overshoot_pct < 2.0
    settled = (t > 1.0) & (t < 2.5)
    assert np.mean(np.abs(r[settled] - y[settled])) < 2e-3
    assert np.max(np.abs(out[contract.VOLTAGE])) <= 12.0
