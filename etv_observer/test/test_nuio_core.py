"""The discrete NUIO core against the exact reduced model (12) with an unknown input."""

from __future__ import annotations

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
    obs = NUIO(gains)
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
