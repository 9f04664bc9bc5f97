"""The torque-error observer against analytic cases, and its hook in the T-S law."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from etv_controller.pdc import ControllerConfig, PDCController
from etv_controller.torque_observer import TorqueObserver
from etv_core.errors import ParameterError
from etv_design.synthesis import loop_gains

DT = 1e-3
BRAKE = 69  # [ticks] of driving at the supply before braking in _brake_at_the_supply


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


def _plant(obs: TorqueObserver, u: float, d0: float, n: int, theta0: float = 0.8):
    """Angles of the true plate ``x2' = a21 (x1 - x10) + av x2 + b u + d0`` (no preload),
    exact over each period (an independent 2-state discretisation), and its velocities."""
    aug = np.zeros((3, 3))
    aug[:2, :2] = [[0.0, 1.0], [obs.a21, obs.av]]
    aug[1, 2] = 1.0
    ex = expm(aug * DT)
    x = np.array([theta0, 0.0])
    w = obs.b * u - obs.a21 * obs.x10 + d0
    angles, speeds = [], []
    for _ in range(n):
        angles.append(x[0])
        speeds.append(x[1])
        x = ex[:2, :2] @ x + ex[:2, 2] * w
    return np.array(angles), np.array(speeds)


def test_error_poles_are_the_designed_triple_pole(gains):
    obs = TorqueObserver.for_gains(gains, 300.0)
    phi, _, gain = obs.matrices(DT)
    m = (np.eye(3) - np.outer(gain, [1.0, 0.0, 0.0])) @ phi
    assert np.poly(m) == pytest.approx(np.poly([math.exp(-0.3)] * 3), abs=1e-9)


@pytest.mark.parametrize("d0", [500.0, -150.0])
def test_a_constant_torque_error_is_estimated_with_the_designed_time_constant(gains, d0):
    bw = 50.0  # w dt = 0.05: the discrete triple pole follows (w / (s + w))^3 closely
    obs = TorqueObserver.for_gains(gains, bw)
    obs.tau = 0.0  # the command reaches the torque at once, as in the plant below
    u = 2.0
    angles, speeds = _plant(obs, u, d0, 600)
    d_hat = []
    for k, y in enumerate(angles):
        obs.update(DT if k else 0.0, float(y), u, 0.0)
        d_hat.append(obs.x[2])
    for t in (1.0 / bw, 3.0 / bw, 6.0 / bw):
        k = round(t / DT)
        wt = bw * k * DT
        analytic = 1.0 - math.exp(-wt) * (1.0 + wt + wt * wt / 2.0)
        assert d_hat[k] / d0 == pytest.approx(analytic, abs=0.03)
    assert obs.x[2] == pytest.approx(d0, rel=1e-6)
    assert obs.x[1] == pytest.approx(speeds[-1], abs=1e-6 * abs(d0))  # no velocity bias


def test_a_step_of_the_torque_error_is_caught_up_with_the_same_response(gains):
    obs = TorqueObserver.for_gains(gains, 300.0)
    obs.tau = 0.0
    a, _ = _plant(obs, 1.0, 0.0, 100)
    b, _ = _plant(obs, 1.0, 300.0, 100, theta0=float(a[-1]))
    for k, y in enumerate(np.concatenate([a, b])):
        obs.update(DT if k else 0.0, float(y), 1.0, 0.0)
        if k == 99:
            assert obs.x[2] == pytest.approx(0.0, abs=1e-6)
    assert obs.x[2] == pytest.approx(300.0, rel=1e-3)  # 100 ticks = 30 / bandwidth


def test_noise_gains_match_a_monte_carlo_run(gains):
    obs = TorqueObserver.for_gains(gains, 300.0)
    obs.tau = 0.0
    sigma = 1e-4
    rng = np.random.default_rng(3)
    hold = -(obs.a21 * (0.8 - obs.x10)) / obs.b  # the voltage that holds the plate at 0.8
    omegas, ds = [], []
    for k in range(40000):
        obs.update(DT if k else 0.0, 0.8 + sigma * float(rng.standard_normal()), hold, 0.0)
        if k > 1000:
            omegas.append(obs.x[1])
            ds.append(obs.x[2])
    g = obs.noise_gains(DT)
    assert np.std(omegas) == pytest.approx(g[1] * sigma, rel=0.05)
    assert np.std(ds) == pytest.approx(g[2] * sigma, rel=0.05)


@pytest.mark.parametrize("name", ["bandwidth", "tau"])
def test_bad_tuning_is_refused(name):
    kw = {"bandwidth": 100.0, "tau": 1e-3} | {name: -1.0}
    with pytest.raises(ParameterError, match=name):
        TorqueObserver(-41.0, -50.0, 120.0, 0.1, **kw)


def test_config_refuses_a_negative_bandwidth():
    with pytest.raises(ParameterError, match="eso_bandwidth"):
        ControllerConfig(eso_bandwidth=-1.0)


@pytest.mark.parametrize("bandwidth", [300.0, 0.0])
def test_far_from_the_set_point_the_law_feeds_back_the_observer_velocity(gains, bandwidth):
    """A plate moving at 1 rad/s 20 mrad behind its reference: with the observer on, an
    estimate biased by 3 rad/s (the NUIO off design) does not change the command. (The
    online body estimate is off: this prescribed motion is no body's response to u.)"""
    cfg = ControllerConfig(ki=0.0, eso_bandwidth=bandwidth, eso_zone=0.01, adapt=False)
    true, biased = PDCController(gains, cfg), PDCController(gains, cfg)
    for k in range(200):
        angle = 0.5 + 1.0 * k * DT
        dt = DT if k else 0.0
        u_true = true.update(dt, (angle, 1.0), angle + 0.02)
        u_biased = biased.update(dt, (angle, 4.0), angle + 0.02)
    if bandwidth:
        assert u_biased == u_true
        assert abs(u_true) < 12.0
        assert true._eso.x[1] == pytest.approx(1.0, abs=1e-3)
    else:
        assert u_true - u_biased == pytest.approx(3.0 * gains.K[0, 0, 1], rel=0.05)


def _brake_at_the_supply(body, obs: TorqueObserver, ticks: int):
    """Exact samples of model (8) (the current included) for ``body`` above limp-home: 69 ms at
    +12 V (the torque error settles), then -12 V, fed to ``obs`` tick by tick; the observer's
    velocity error and the plate's velocity at ticks 1 .. ``ticks - 1`` (braking from index
    ``BRAKE - 1``)."""
    p = body
    m = np.zeros((5, 5))  # (theta, omega, i) of model (8), constant forcing, command
    m[:3, :3] = [[0, 1, 0], [-p.m1 / p.J, -p.B / p.J, p.Kt / p.J], [0, -p.Kv / p.L, -p.R / p.L]]
    m[1, 3], m[2, 4] = 1.0, 1.0 / p.L
    ex = expm(m * DT)
    force = (p.m1 * p.theta0 - p.D - p.Fs) / p.J  # above limp-home, moving up throughout
    preload = -p.D / p.J
    x, u, err, speed = np.array([0.4, 0.0, 0.0]), 12.0, [], []
    obs.update(0.0, x[0], 0.0, preload)
    for k in range(1, ticks):
        x = ex[:3, :3] @ x + ex[:3, 3] * force + ex[:3, 4] * u
        obs.update(DT, float(x[0]), u, preload)
        u = 12.0 if k < BRAKE else -12.0
        err.append(obs.x[1] - x[1])
        speed.append(x[1])
    return np.array(err), np.array(speed)


def test_the_back_emf_lags_with_the_current(tmp_path):
    """A body whose back-EMF damps strongly (``b Kv L/R`` 0.17) braking at the supply from
    full speed: its current lags the back-EMF's voltage too, and the observer that models it
    (``kv``) follows the plate; with ``kv = 0`` it reads up to 1 rad/s high."""
    import dataclasses

    from etv_core.parameters import PhysicalParams, as_dict

    p = PhysicalParams()
    p = dataclasses.replace(p, Kt=p.Kt * 1.5, Kv=p.Kv * 1.5, L=p.L * 1.6)
    path = tmp_path / "emf.yaml"
    values = "".join(f"    {k}: {v!r}\n" for k, v in as_dict(p).items())
    path.write_text("/**:\n  ros__parameters:\n    model: physical\n" + values)
    g = loop_gains(str(path))
    errors = []
    for kv in (-g.reduced_params().a32, 0.0):
        obs = TorqueObserver.for_gains(g, 300.0)
        obs.kv = kv
        err, speed = _brake_at_the_supply(p, obs, 75)
        assert (speed > 0.0).all()
        errors.append(err[BRAKE - 1 :])
    with_kv, without = errors
    assert without.max() > 0.9
    assert np.abs(with_kv).max() < 0.3 * without.max()


def test_a_weak_motor_brakes_as_the_estimated_b_says():
    """A motor with 0.8 of the design's torque per volt (``Kt = Kv`` -20 %) driven at the
    supply, then braking at it (exact samples of model (8)): on the design's ``b`` the
    observer takes the braking voltage for more torque than the motor gives and reads the
    braking plate up to 1.1 rad/s slow; on the body's ``b`` (what the law feeds it from the
    online body estimate) never more than 0.1 rad/s slow."""
    import dataclasses

    from etv_core.parameters import PhysicalParams

    n = PhysicalParams()
    p = dataclasses.replace(n, Kt=n.Kt * 0.8, Kv=n.Kv * 0.8)
    g = loop_gains("dv-e5")
    slowest = []
    for b in (None, p.Kt / (p.J * p.R)):
        obs = TorqueObserver.for_gains(g, 300.0)
        obs.b = obs.b if b is None else b
        err, speed = _brake_at_the_supply(p, obs, 85)
        braking = slice(BRAKE - 1, None)
        slowest.append(err[braking][speed[braking] > 0.0].min())
    design, estimated = slowest
    assert design < -0.9
    assert estimated > -0.1


def test_the_law_feeds_the_observer_the_estimated_b(gains):
    """The torque observer's ``b`` is the online body estimate's, tick by tick."""
    ctrl = PDCController(gains, ControllerConfig())
    assert ctrl._est is not None
    theta = list(ctrl._est.solve())
    theta[4] *= 0.8
    ctrl._est.solve = lambda: tuple(theta)
    for k in range(3):
        ctrl.update(DT if k else 0.0, (0.5, 0.0), 0.6)
    assert ctrl._eso.b == pytest.approx(0.8 * float(gains.B[0, 1, 0]))
