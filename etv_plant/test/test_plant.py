"""Unit tests of the plant core against analytic facts and an independent solver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hybrid_reference import HybridReference
from scipy import signal

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, ReducedParams, available_sets, load_parameter_set
from etv_plant.plant import Disturbances, Sensor, ThrottlePlant

P = PhysicalParams()
DT = 1e-3


def run(plant, volts, dt=DT):
    out = []
    for u in volts:
        plant.step(dt, u)
        out.append(plant.theta)
    return np.array(out)


@pytest.mark.parametrize("theta", [0.15, 0.4, 0.8, 1.2, 1.6, P.theta_max])
def test_zero_volts_returns_to_limp_home_and_stays(theta):
    plant = ThrottlePlant(P, theta_init=theta)
    angles = run(plant, [0.0] * 2000)
    assert angles[-1] == P.theta0
    assert np.all(angles[-500:] == P.theta0)
    assert np.all(np.diff(angles[angles > P.theta0 + 1e-3]) <= 1e-12)  # no bounce on the way


def test_zero_volts_from_below_limp_home_returns_up():
    plant = ThrottlePlant(P, theta_init=P.theta_min)
    assert run(plant, [0.0] * 1000)[-1] == P.theta0


@pytest.mark.parametrize("angle", [0.3, 0.7, 1.2])
def test_holding_voltage_lies_in_the_spring_friction_band(angle):
    """A resting plate at ``angle`` holds exactly for u in R/Kt (m1 dth + D -+ Fs)."""
    lo = P.R / P.Kt * (P.m1 * (angle - P.theta0) + P.D - P.Fs)
    hi = P.R / P.Kt * (P.m1 * (angle - P.theta0) + P.D + P.Fs)
    for u, moves in ((lo * 1.02, False), (hi * 0.98, False), (lo * 0.95, True), (hi * 1.05, True)):
        plant = ThrottlePlant(P, theta_init=angle)
        plant.current = u / P.R
        angles = run(plant, [u] * 300)
        assert (abs(angles[-1] - angle) > 1e-6) == moves, (u, lo, hi)


def test_plate_never_passes_a_stop():
    rng = np.random.default_rng(7)
    plant = ThrottlePlant(P)
    volts = np.repeat(rng.uniform(-12, 12, 100), 50)
    angles = run(plant, volts)
    assert angles.max() == P.theta_max and angles.min() == P.theta_min
    assert np.all((angles >= P.theta_min) & (angles <= P.theta_max))


def test_supply_saturation_and_non_finite_command():
    plant = ThrottlePlant(P)
    plant.step(DT, 40.0)
    assert plant.voltage_applied == P.v_supply
    plant.step(DT, -1e300)
    assert plant.voltage_applied == -P.v_supply
    plant.step(DT, math.nan)
    assert plant.voltage_applied == 0.0 and plant.rejected_commands == 1


def test_dt_contract():
    plant = ThrottlePlant(P, theta_init=1.0)
    before = (plant.theta, plant.omega, plant.current, plant.t)
    plant.step(0.0, 12.0)
    assert (plant.theta, plant.omega, plant.current, plant.t) == before
    for bad in (-1e-3, math.nan, math.inf):
        with pytest.raises(ValueError):
            plant.step(bad, 1.0)


def test_small_signal_response_matches_transfer_function_9():
    """Without friction and preload the plant is linear: compare with H(s) of (9) in rad."""
    p = PhysicalParams(Fs=0.0, D=0.0, theta_min=-10.0, theta_max=10.0)
    plant = ThrottlePlant(p)
    t = np.arange(1, 501) * DT
    u = 0.5 * np.sin(2 * np.pi * 5 * t) + 0.2
    # (9) with plate-side constants (gamma folded in) and angles in rad:
    num = [p.Kt]
    den = [p.L * p.J, p.R * p.J + p.L * p.B, p.R * p.B + p.Kv * p.Kt + p.m1 * p.L, p.m1 * p.R]
    a, b, c, d = signal.tf2ss(np.array(num) / den[0], np.array(den) / den[0])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), DT, method="zoh")
    x = np.zeros((ad.shape[0], 1))
    expected = []
    for uk in u:  # u[k] held over (k dt, (k+1) dt]
        x = ad @ x + bd * uk
        expected.append((cd @ x)[0, 0])
    angles = run(plant, u)
    np.testing.assert_allclose(angles - p.theta0, expected, atol=1e-9)
    assert np.ptp(angles) > 1e-3  # the test signal really moved the plate


def test_matches_event_driven_solve_ivp_over_paper_scenario():
    """Closed loop on the PWM reference for 10 s: |theta - theta_ref| < 1e-4 rad throughout."""
    kp, kd = 40.0, 0.8

    def control(theta, omega, t):
        r = math.pi / 2 if (t % 5.0) < 2.5 else 0.0
        ff = P.R / P.Kt * (P.m1 * (r - P.theta0) + math.copysign(P.D, r - P.theta0))
        return max(-12.0, min(12.0, kp * (r - theta) - kd * omega + ff))

    plant = ThrottlePlant(P, theta_init=0.1)
    ref = HybridReference(P, theta=0.1)
    worst = 0.0
    for k in range(10_000):
        t = k * DT
        u_core = control(plant.theta, plant.omega, t)
        u_ref = control(ref.x[0], ref.x[1], t)
        plant.step(DT, u_core)
        ref.advance(u_ref, DT)
        worst = max(worst, abs(plant.theta - ref.x[0]))
    assert worst < 1e-4, worst


def test_unknown_input_is_seeded_and_never_moves_a_stuck_plate():
    dist = Disturbances(d_std=1e-4, seed=3, d_direction=(1e3, 1e3))
    a, b = ThrottlePlant(P, dist, theta_init=0.8), ThrottlePlant(P, dist, theta_init=0.8)
    hold = P.R / P.Kt * (P.m1 * 0.7 + P.D)
    a.current = b.current = hold / P.R
    ra, rb = run(a, [hold] * 200), run(b, [hold] * 200)
    np.testing.assert_array_equal(ra, rb)
    assert a.disturbance != 0.0
    assert np.all(ra == 0.8) and a.stuck  # J D2 d is far inside the friction band


def test_unknown_input_moves_a_free_plate_along_D1():
    dist = Disturbances(step_kind="unknown-input", step_time=0.0, step_amplitude=1e-3)
    kw = dict(theta_init=0.8)
    pushed, free = ThrottlePlant(P, dist, **kw), ThrottlePlant(P, **kw)
    for plant in (pushed, free):
        run(plant, [12.0] * 5)  # moving: D1 d = 1 rad/s adds to the angle's rate
    assert pushed.theta - free.theta == pytest.approx(5e-3, rel=0.2)
    assert pushed.disturbance == 1e-3


def test_knock_is_a_torque_pulse_that_stiction_can_hold():
    width, impulse = 1e-3, -0.05
    held = ThrottlePlant(
        P,
        Disturbances(step_kind="knock", step_time=0.01, step_amplitude=-0.1 * P.Fs * width),
        theta_init=0.8,
    )
    hold = P.R / P.Kt * (P.m1 * 0.7 + P.D)
    held.current = hold / P.R
    assert np.all(run(held, [hold] * 20) == 0.8)  # 10 % of Fs: no motion
    plant = ThrottlePlant(
        P, Disturbances(step_kind="knock", step_time=0.01, step_amplitude=impulse), theta_init=0.8
    )
    plant.current = hold / P.R
    angles = run(plant, [hold] * 12)
    assert angles[9] == 0.8 and angles[10] < 0.8  # continuous: no jump of the angle
    kick = impulse / P.J  # -23.8 rad/s, less what friction and back-EMF take
    assert angles[10] > 0.8 + kick * 1e-3 and kick < plant.omega < 0.7 * kick


def test_a_step_without_its_kind_is_rejected():
    with pytest.raises(ParameterError, match="step_kind must be one of .* 'teleport'"):
        Disturbances(step_amplitude=-0.2)  # rad in old files: not silently a knock


def test_teleport_displaces_the_plate_once():
    dist = Disturbances(step_kind="teleport", step_time=0.01, step_amplitude=-0.2)
    plant = ThrottlePlant(P, dist, theta_init=1.0)
    hold = P.R / P.Kt * (P.m1 * 0.9 + P.D)
    plant.current = hold / P.R
    angles = run(plant, [hold] * 20)
    assert angles[8] == pytest.approx(1.0)
    assert angles[10] == pytest.approx(0.8, abs=1e-3)


def test_load_torque_opens_the_plate():
    plant = ThrottlePlant(P, Disturbances(load_torque=1.0))
    assert run(plant, [0.0] * 500)[-1] > P.theta0 + 0.5


def test_sensor_noise_and_resolution():
    plant = ThrottlePlant(P, sensor=Sensor(noise_std=1e-3, resolution=1e-3, seed=5))
    ys = np.array([plant.sample().angle_measured for _ in range(2000)])
    np.testing.assert_allclose(ys / 1e-3, np.round(ys / 1e-3), atol=1e-9)
    assert 0.5e-3 < ys.std() < 1.5e-3
    assert abs(ys.mean() - P.theta0) < 1e-4


def test_parameter_sets_load_and_validate():
    assert {"dv-e5", "paper-table1"} <= set(available_sets())
    assert isinstance(load_parameter_set("dv-e5"), PhysicalParams)
    paper = load_parameter_set("paper-table1")
    assert isinstance(paper, ReducedParams)
    assert paper.lam / abs(paper.b) > 5 * paper.v_supply  # cannot leave limp-home at 12 V
    with pytest.raises(ParameterError, match="R must be > 0"):
        PhysicalParams(R=-1.0)
    with pytest.raises(ParameterError, match="theta_min"):
        PhysicalParams(theta_min=2.0)
    with pytest.raises(ParameterError, match="J must be finite"):
        PhysicalParams(J=math.nan)
    with pytest.raises(ParameterError, match="unknown parameter set"):
        load_parameter_set("nope")


def test_parameter_file_errors(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    model: physical\n    R: -2.0\n")
    with pytest.raises(ParameterError, match="R must be > 0"):
        load_parameter_set(str(f))
    f.write_text("")
    with pytest.raises(ParameterError, match="not a ROS params file"):
        load_parameter_set(str(f))
    f.write_text("/**:\n  ros__parameters:\n    model: reduced\n    a21: 1.0\n")
    with pytest.raises(ParameterError, match="missing field"):
        load_parameter_set(str(f))
    f.write_text("/**: [unclosed\n")
    with pytest.raises(ParameterError, match="invalid YAML"):
        load_parameter_set(str(f))
