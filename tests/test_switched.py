"""Switched-system baseline: models from (9), per-mode UIO and state feedback (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from etv_controller.pdc import ControllerConfig
from etv_controller.switched import SwitchedController
from etv_core.errors import DesignError, ParameterError, RankConditionError
from etv_core.parameters import load_parameter_set
from etv_design.switched_design import (
    MODES,
    build_switched_model,
    design_feedback,
    design_switched,
    design_uio,
    model_transfer_function,
    spring_gain_fit,
    transfer_function_9,
    uio_decoupling,
    verify_feedback,
    verify_uio,
)
from etv_observer.switched_uio import SwitchedUIO

P = load_parameter_set("dv-e5")


@pytest.fixture(scope="module")
def design():
    return design_switched("dv-e5")


# --- the two models ----------------------------------------------------------------


@pytest.mark.parametrize("lo, hi", [(0.0, 0.1), (0.1, math.pi / 2), (0.1, 0.5)])
def test_spring_gain_is_the_least_squares_fit_of_6(lo, hi):
    theta = np.linspace(lo, hi, 200001)[1:-1]
    d = theta - P.theta0
    torque = P.m1 * d + P.D * np.sign(d)
    ks_numeric = float(np.dot(d, torque) / np.dot(d, d))
    assert spring_gain_fit(P, lo, hi) == pytest.approx(ks_numeric, rel=1e-4)


def test_spring_gain_fit_rejects_a_range_across_limp_home():
    with pytest.raises(ParameterError, match="one side"):
        spring_gain_fit(P, 0.0, 0.5)


def test_below_mode_is_stiffer_and_models_match_the_fit():
    m = build_switched_model("dv-e5")
    ks = [spring_gain_fit(P, 0.0, P.theta0), spring_gain_fit(P, P.theta0, math.pi / 2)]
    assert ks[0] > 10 * ks[1] > 10 * P.m1  # the preload over 0.1 rad is a stiff spring
    for q in range(2):
        assert m.a21[q] == pytest.approx(-ks[q] / P.J, rel=1e-12)
        np.testing.assert_allclose(m.A[q], [[0.0, 1.0], [-ks[q] / P.J, P.reduced().av]])
    np.testing.assert_allclose(m.B, [[0.0], [P.Kt / (P.R * P.J)]])
    assert m.mode(P.theta0 - 1e-12) == 0 and m.mode(P.theta0) == 1 and MODES == ("below", "above")


@pytest.mark.parametrize("q", [0, 1])
def test_mode_model_is_9_without_inductance(q):
    m = build_switched_model("dv-e5")
    ks = -m.a21[q] * P.J
    num, den = model_transfer_function(m, q)
    num9, den9 = transfer_function_9(P, ks, inductance=False)
    np.testing.assert_allclose(num / den[0], num9 / den9[0], rtol=1e-12)
    np.testing.assert_allclose(den / den[0], den9 / den9[0], rtol=1e-12)


@pytest.mark.parametrize("ks", [0.087, 0.49, 6.03])
def test_9_is_the_linear_part_of_8(ks):
    """State space of (8) with a linear spring ``ks`` and no sgn terms, (theta, omega, i)."""
    A = np.array(
        [[0.0, 1.0, 0.0], [-ks / P.J, -P.B / P.J, P.Kt / P.J], [0.0, -P.Kv / P.L, -P.R / P.L]]
    )
    num, den = signal.ss2tf(A, [[0.0], [0.0], [1.0 / P.L]], [[1.0, 0.0, 0.0]], [[0.0]])
    num9, den9 = transfer_function_9(P, ks)
    np.testing.assert_allclose(den, den9 / den9[0], rtol=1e-9)
    np.testing.assert_allclose(num[0][:-1], 0.0, atol=1e-9 * abs(num[0][-1]))
    assert num[0][-1] == pytest.approx(num9[0] / den9[0], rel=1e-9)
    # neglecting L costs about w L / R: within 10 % up to 100 rad/s, 2 % up to 15 rad/s
    n2, d2 = transfer_function_9(P, ks, inductance=False)
    w = np.linspace(0.1, 100.0, 1000)
    h3 = np.polyval(num9, 1j * w) / np.polyval(den9, 1j * w)
    h2 = np.polyval(n2, 1j * w) / np.polyval(d2, 1j * w)
    rel = np.abs(h3 / h2 - 1.0)
    assert rel.max() < 100.0 * P.L / P.R and rel[w <= 15.0].max() < 0.02
    assert num9[0] / den9[-1] == pytest.approx(P.Kt / (ks * P.R), rel=1e-12)  # DC gain


# --- UIO ---------------------------------------------------------------------------


def test_uio_decoupling_and_rank_condition(design):
    m, o = design.model, design.uio
    np.testing.assert_allclose(o.H @ m.C @ m.E, m.E, atol=1e-12)
    np.testing.assert_allclose(o.T @ m.E, 0.0, atol=1e-9)
    np.testing.assert_allclose(o.T, np.eye(2) - o.H @ m.C, atol=1e-15)
    with pytest.raises(RankConditionError, match="rank"):
        uio_decoupling(m.C, np.array([[0.0], [1.0]]))  # a torque: C E = 0


def test_uio_error_dynamics_do_not_see_d_or_u(design):
    """e' = F e + (T A - F T - K C) x + (T B - G) u + T E d: the last three vanish."""
    m, o = design.model, design.uio
    for q in range(2):
        np.testing.assert_allclose(o.T @ m.A[q] - o.F[q] @ o.T - o.K[q] @ m.C, 0.0, atol=1e-9)
        np.testing.assert_allclose(o.K[q], o.K1[q] + o.F[q] @ o.H, atol=1e-12)
    np.testing.assert_allclose(o.T @ m.B - o.G, 0.0, atol=1e-12)


def test_uio_common_lyapunov_certificate(design):
    o = design.uio
    assert o.certificate.passed
    w = np.linalg.eigvalsh(o.P)
    assert w.min() > 0
    for q in range(2):
        lmi = o.F[q].T @ o.P + o.P @ o.F[q] + 2 * o.beta * o.P
        assert np.linalg.eigvalsh(lmi).max() < 0
        assert np.linalg.eigvals(o.F[q]).real.max() < -o.beta
    assert o.decay_rate >= o.beta
    # a tampered gain must fail the independent check
    bad = o.K1.copy()
    bad[0] *= -1.0
    F_bad = np.array([o.T @ design.model.A[q] - bad[q] @ design.model.C for q in range(2)])
    cert = verify_uio(design.model, o.H, o.T, F_bad, bad, F_bad @ o.H, o.P, o.beta, o.radius)
    assert not cert.passed


def test_uio_decay_rate_beyond_the_fixed_mode_is_a_design_error(design):
    fixed = min(-z.real for f in design.uio.fixed_eigs for z in f)
    with pytest.raises(DesignError, match="fixed"):
        design_uio(design.model, beta=fixed + 1.0)


def test_uio_error_converges_under_switching_whatever_d(design):
    """Continuous time: the switched linear plant with a large unknown input d(t) along E,
    switching on the measured angle, and the UIO; the error decays at the certified rate."""
    m, o = design.model, design.uio
    rng = np.random.default_rng(3)
    freqs, phases = rng.uniform(1.0, 20.0, 4), rng.uniform(0, 2 * np.pi, 4)

    def d(t):
        return 5e-4 * float(np.sum(np.sin(freqs * t + phases)))

    def u(t):
        return 10.0 * math.sin(30.0 * t) - 4.0

    def rhs(t, s):
        x, z = s[:2], s[2:]
        y = float((m.C @ x)[0])
        q = m.mode(y + m.theta0)
        dx = m.A[q] @ x + m.B[:, 0] * u(t) + m.E[:, 0] * d(t)
        dz = o.F[q] @ z + o.G[:, 0] * u(t) + o.K[q][:, 0] * y
        return np.concatenate([dx, dz])

    x0 = np.array([-0.05, 0.0])
    z0 = np.array([0.0, 2.0])  # wrong initial estimate
    sol = solve_ivp(
        rhs,
        (0.0, 0.3),
        np.concatenate([x0, z0]),
        max_step=1e-4,
        rtol=1e-9,
        atol=1e-12,
        dense_output=True,
    )
    switches = int(np.sum(np.diff(np.sign(sol.y[0])) != 0))
    assert switches >= 3  # the run does switch, both ways
    e = [sol.y[:2, k] - (sol.y[2:, k] + o.H[:, 0] * sol.y[0, k]) for k in (0, -1)]
    Pn = [math.sqrt(v @ o.P @ v) for v in e]
    assert Pn[1] <= Pn[0] * math.exp(-o.beta * 0.3) * 1.01


def test_discrete_uio_core_semantics(design):
    obs = SwitchedUIO(design)
    x = obs.update(0.0, 0.3, 0.0)
    np.testing.assert_allclose(x, [0.3, 0.0])
    assert obs.update(0.0, 0.31, 1.0) is x  # dt == 0 holds
    with pytest.raises(ValueError):
        obs.update(-1e-3, 0.3, 0.0)
    obs.update(1e-3, float("nan"), 0.0)
    assert obs.rejected == 1
    # the angle estimate is the measurement once z_1 has decayed (H C = [[1, 0], [1, 0]])
    for _ in range(200):
        x = obs.update(1e-3, 0.3, 1.0)
    assert x[0] == pytest.approx(0.3, abs=1e-6)


# --- state feedback ----------------------------------------------------------------


def test_feedback_common_lyapunov_certificate(design):
    f, m = design.feedback, design.model
    assert f.certificate.passed
    assert f.decay_rate >= f.alpha * (1 - 1e-9)
    for q in range(2):
        assert np.linalg.eigvals(m.A[q] - m.B @ f.K[q]).real.max() <= -f.alpha + 1e-6
    bad = f.K * 0.2
    assert not verify_feedback(m, bad, f.X, f.alpha, f.region).passed


def test_feedback_infeasible_decay_is_a_design_error(design):
    with pytest.raises(DesignError, match="infeasible|no solution|certificate"):
        design_feedback(design.model, alpha=5000.0)


def test_controller_core_feedforward_and_semantics(design):
    ctl = SwitchedController(design, ControllerConfig(strategy="switched-uio", ki=0.0))
    m = design.model
    for y_d in (0.0, 0.8, math.pi / 2):
        u = ctl.update(1e-3, (y_d, 0.0), y_d)  # at the reference: only the feedforward
        assert u == pytest.approx(m.hold_voltage(y_d), abs=1e-12)
    with pytest.raises(ValueError):
        ctl.update(float("inf"), (0.0, 0.0), 0.0)
    held = ctl.u
    assert ctl.update(1e-3, (float("nan"), 0.0), 0.5) == held and ctl.rejected == 1
    assert abs(ctl.update(1e-3, (0.1, 0.0), math.pi / 2)) == 12.0  # saturates


def test_closed_loop_on_the_cores_follows_the_pwm():
    from etv_bringup.metrics import edge_responses
    from etv_bringup.run import with_controller
    from etv_bringup.scenario import load_scenario
    from etv_bringup.simulate import simulate
    from etv_core import contract
    from etv_design.synthesis import loop_gains

    scenario = with_controller(load_scenario("paper").with_overrides(duration=3.0), "switched-uio")
    out = simulate(scenario, loop_gains())
    t, y, r = out["t"], out[contract.TRUTH_ANGLE], out[contract.REFERENCE]
    edges = edge_responses(t, y, r)
    assert [round(e.time, 3) for e in edges] == [2.5]
    assert edges[0].settling_time is not None and edges[0].settling_time < 0.25
    settled = (t > 1.0) & (t < 2.5)  # after the initial move to pi/2
    assert np.mean(np.abs(r[settled] - y[settled])) < 5e-3
    assert np.max(np.abs(out[contract.VOLTAGE])) <= 12.0
