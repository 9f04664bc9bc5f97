"""The discrete NUIO core against the exact reduced model (12) with an unknown input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from etv_core.parameters import PhysicalParams
from etv_design.synthesis import loop_gains
from etv_observer.nuio import NUIO

P = PhysicalParams()
DT = 1e-3


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


def _truth(u_of_t, d_of_t, x0, n):
    """Exact samples of (12) with d along the paper's D, for a run with x1 > x10, x2 > 0
    throughout (fixed signs: linear with constant forcing, so matrix exponentials are exact)."""
    r = P.reduced()
    a = np.array([[0.0, 1.0], [r.a21, r.av]])
    m = np.zeros((4, 4))
    m[:2, :2], m[:2, 2:] = a, np.eye(2)
    ex = expm(m * DT)
    phi, gam = ex[:2, :2], ex[:2, 2:]
    xs, x = [np.array(x0, float)], np.array(x0, float)
    for k in range(n):
        u, d = u_of_t(k * DT), d_of_t(k * DT)
        c = np.array([1e3 * d, -r.a21 * r.x10 - r.lam - r.mu + r.b * u + 1e3 * d])
        x = phi @ x + gam @ c
        assert x[0] > r.x10 and x[1] > 0.0  # the signs really stayed fixed
        xs.append(x)
    return np.array(xs)


def test_estimate_converges_and_is_invariant_to_the_unknown_input(gains):
    rng = np.random.default_rng(4)
    d_samples = rng.normal(0.0, 5e-2, 400)  # large unknown input

    def u_of_t(t):
        return 6.0 + 2.0 * math.sin(2 * math.pi * 3 * t)  # keeps x2 > 0

    xs = _truth(u_of_t, lambda t: d_samples[int(round(t / DT))], (0.6, 5.0), 400)
    obs = NUIO(gains, emf_lag=0.0)  # the truth's current is instant
    est = [obs.update(0.0, xs[0, 0], 0.0).copy()]
    for k in range(1, len(xs)):
        est.append(obs.update(DT, xs[k, 0], u_of_t((k - 1) * DT)).copy())
    err = np.abs(np.array(est) - xs)
    assert err[0, 1] == pytest.approx(5.0)  # started at velocity 0
    without_d = _truth(u_of_t, lambda t: 0.0, (0.6, 5.0), 400)
    d_effect = np.abs(xs - without_d)[:, 1].max()
    assert d_effect > 1.0  # d moves the plate a lot ...
    assert err[-100:, 1].max() < 0.03 * d_effect  # ... the estimate does not see it
    assert err[-100:, 0].max() < 1e-12  # x_hat_1 = y exactly here


def test_discretisation_is_stable_at_1khz(gains):
    obs = NUIO(gains)
    phi = [np.reshape(rule[:4], (2, 2)) for rule in obs._matrices(DT)]  # per rule, as run
    assert len(phi) == 4
    assert max(np.abs(np.linalg.eigvals(m)).max() for m in phi) < 1.0


def test_dt_and_bad_input_contract(gains):
    obs = NUIO(gains)
    x0 = obs.update(0.0, 0.5, 0.0).copy()
    assert x0.tolist() == [0.5, 0.0]
    assert obs.update(0.0, 0.7, 3.0).tolist() == x0.tolist()  # dt == 0 holds
    for bad in (-1e-3, math.nan, math.inf):
        with pytest.raises(ValueError):
            obs.update(bad, 0.5, 0.0)
    held = obs.update(DT, math.nan, 0.0).copy()
    assert held.tolist() == x0.tolist() and obs.rejected == 1
    obs.update(DT, 0.5, math.inf)
    assert obs.rejected == 2
    assert np.all(np.isfinite(obs.update(DT, 0.5, 1.0)))


def _lagged_truth(body, u_of_k, x0, n):
    """Exact samples of the body with its current's lag, ``L i' = u - R i - Kv x2`` (the
    plant's model (8) without the unknown input), for a run with x1 > x10, x2 > 0 throughout;
    the command ``u_of_k(k)`` held over ``[k dt, (k+1) dt)``."""
    p = body
    a = np.array(
        [
            [0.0, 1.0, 0.0],
            [-p.m1 / p.J, -p.B / p.J, p.Kt / p.J],
            [0.0, -p.Kv / p.L, -p.R / p.L],
        ]
    )
    m = np.zeros((5, 5))
    m[:3, :3] = a
    m[1, 3] = 1.0  # the constant forcing: spring offset, preload and friction
    m[2, 4] = 1.0 / p.L  # the command
    ex = expm(m * DT)
    force = (p.m1 * p.theta0 - p.D - p.Fs) / p.J
    x = np.array([x0[0], x0[1], (p.Kv * x0[1]) / -p.R])
    xs = []
    for k in range(n):
        xs.append(x.copy())
        x = ex[:3, :3] @ x + ex[:3, 3] * force + ex[:3, 4] * u_of_k(k)
    return np.array(xs)


def test_the_back_emf_lags_with_the_current(tmp_path):
    """On a body whose back-EMF damps strongly (``b Kv L/R`` 0.2) the plate braking at the
    supply decelerates faster than the instant-current model says: the core that lags the
    back-EMF's voltage as the current does follows it; the one that does not reads high."""
    from etv_core.parameters import as_dict
    from etv_observer.command_lag import CurrentLag

    body = dataclasses.replace(P, Kt=P.Kt * 1.5, Kv=P.Kv * 1.5, L=P.L * 1.6)
    path = tmp_path / "emf.yaml"
    values = "".join(f"    {k}: {v!r}\n" for k, v in as_dict(body).items())
    path.write_text("/**:\n  ros__parameters:\n    model: physical\n" + values)
    g = loop_gains(str(path))
    b_kv_tau = body.Kt * body.Kv / (body.R * body.J) * body.L / body.R
    assert 0.15 < b_kv_tau < 0.25

    def u_of_k(k):
        return 12.0 if k < 40 else -12.0  # drive, then brake hard (x2 stays > 0)

    xs = _lagged_truth(body, u_of_k, (0.4, 0.0), 46)
    assert xs[1:, 1].min() > 0.2 and xs[40, 1] - xs[-1, 1] > 10.0  # braking, still moving
    errors = []
    for lag in (None, 0.0):
        obs, command = NUIO(g, emf_lag=lag), CurrentLag(body.L / body.R)
        obs.reset(xs[0, 0])
        est = [obs.x_hat.copy()]
        for k in range(1, len(xs)):  # the command through the current's lag, as the monitor
            est.append(obs.update(DT, xs[k, 0], command.update(DT, u_of_k(k - 1))).copy())
        errors.append(np.array(est)[40:, 1] - xs[40:, 1])
    with_lag, instant = errors
    assert instant.max() > 1.0  # reads more than 1 rad/s above the braking plate
    assert np.abs(with_lag).max() < 0.25 * instant.max()
