"""The online body estimate on a simulated body of known coefficients."""

from __future__ import annotations

import math

import numpy as np
import pytest

from etv_controller.body_estimate import NAMES, BodyEstimate
from etv_controller.velocity_bias import VelocityBias

NOMINAL = dict(a21=-41.4, lam=188.6, av=-50.8, mu=135.2, b=121.6, c=0.0)
X10, TAU, DT = 0.1, 1e-3, 1e-3


def simulate(body: dict, volts, quantum=4e-4, substeps=50, x0=0.6, x10=X10):
    """Angle samples of (12) with the current's lag ``TAU`` and stiction, driven by ``volts``
    (one command a tick); ``x10`` the body's limp-home angle."""
    x1, x2, i = x0, 0.0, 0.0
    h = DT / substeps
    out = []
    for u in volts:
        out.append(round(x1 / quantum) * quantum)
        for _ in range(substeps):
            i += h * (u - i) / TAU
            s = 1.0 if x1 > x10 else -1.0
            drive = body["a21"] * (x1 - x10) - body["lam"] * s + body["b"] * i + body["c"]
            if x2 == 0.0 and abs(drive) <= body["mu"]:
                continue  # stuck
            f = body["mu"] * (math.copysign(1.0, x2) if x2 else math.copysign(1.0, drive))
            x2_new = x2 + h * (drive + body["av"] * x2 - f)
            if x2 and x2_new * x2 < 0.0:
                x2_new = 0.0  # friction stops the plate, never reverses it
            x2 = x2_new
            x1 += h * x2
    return np.array(out)


def run(body: dict, volts, **kw) -> BodyEstimate:
    est = BodyEstimate(tuple(NOMINAL[n] for n in NAMES), X10, TAU)
    y = simulate(body, volts, **kw)
    u_prev = 0.0
    for k, x1 in enumerate(y):
        v = (y[k] - y[k - 2]) if k >= 2 else 0.0
        est.update(DT if k else 0.0, float(x1), u_prev, float(np.sign(v)))
        u_prev = float(volts[k])
    est.solve()
    return est


def square(n: int, level: float, amp: float, period: int = 120):
    return np.array([level + (amp if (k // (period // 2)) % 2 else -amp) for k in range(n)])


def test_converges_to_the_coefficients_of_a_body_off_design():
    body = dict(a21=-41.4 * 1.2, lam=188.6 * 0.8, av=-50.8 * 0.75, mu=135.2 * 1.2, b=121.6 * 0.75)
    body["c"] = 0.0
    est = run(body, square(2000, 3.0, 6.0))
    assert est.samples > 500
    got = dict(zip(NAMES, est.theta))
    for name in ("b", "av", "mu"):
        assert got[name] == pytest.approx(body[name], rel=0.08), name
    # the static terms: the voltage they need within 0.1 V over the range moved
    for x in (0.3, 0.6, 0.9):
        need = (-body["a21"] * (x - X10) + body["lam"]) / body["b"]
        model = (-got["a21"] * (x - X10) + got["lam"] - got["c"]) / got["b"]
        assert model == pytest.approx(need, abs=0.1), x


def test_nominal_body_stays_near_the_prior():
    est = run(dict(NOMINAL), square(2000, 3.0, 6.0))
    for name, v in zip(NAMES, est.theta):
        if name != "c":
            assert v == pytest.approx(NOMINAL[name], rel=0.05), name


def test_frozen_on_a_plate_that_does_not_move():
    body = dict(NOMINAL, b=121.6 * 0.7)
    hold = (188.6 + 41.4 * 0.5) / 121.6  # within the friction band: the plate stays stuck
    est = run(body, np.full(1500, hold))
    assert est.samples == 0
    assert np.array_equal(est.theta, est.theta0) and est.x10_hat == X10


@pytest.mark.parametrize("x10", [0.07, 0.1, 0.13])
def test_limp_home_angle_from_moves_across_it(x10):
    """A body whose limp-home angle is off (the spring's offset moves with it) driven back
    and forth across it: the estimate lands on the candidate nearest the true angle."""
    body = dict(NOMINAL, c=NOMINAL["a21"] * (X10 - x10))
    est = run(body, square(1500, 0.0, 4.0, period=160), x0=0.2, x10=x10)
    assert est.samples > 100
    assert est.x10_hat == pytest.approx(x10, abs=2.6e-3)


def test_bounded():
    est = BodyEstimate(tuple(NOMINAL[n] for n in NAMES), X10, TAU)
    assert np.all(est._hi >= est.theta0) and np.all(est._lo <= est.theta0)


def test_velocity_bias_follows_the_error_equation():
    pole, delta = -51.8, 100.0
    bias = VelocityBias(pole)
    for _ in range(500):  # 0.5 s: 26 time constants
        bias.update(1e-3, delta)
    assert bias.beta == pytest.approx(-delta / pole, rel=1e-6)  # the steady state
    bias.beta = 1.0
    bias.update(1e-3, 0.0)
    assert bias.beta == pytest.approx(math.exp(pole * 1e-3))
    with pytest.raises(ValueError):
        VelocityBias(1.0)
