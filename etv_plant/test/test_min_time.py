"""The bang-bang minimum-time floor against an analytic case and the plant itself."""

import math

import pytest

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams
from etv_plant.min_time import min_move_time


def test_pure_inertia_matches_the_double_integrator_formula():
    """Tiny L, no friction, spring, damping or back-EMF: t = 2 sqrt(d / a)."""
    p = PhysicalParams(B=0.0, m1=0.0, D=0.0, Fs=0.0, Kv=1e-4, L=1e-6, theta_min=-1.0, theta_max=3.0)
    accel = p.Kt * p.v_supply / p.R / p.J
    assert min_move_time(p, 0.1, 1.1, dt=1e-5) == pytest.approx(
        2 * math.sqrt(1.0 / accel), rel=2e-3
    )


def test_default_body_limp_home_to_full_open_is_about_91_ms():
    t = min_move_time(PhysicalParams(), 0.1, math.pi / 2)
    assert 0.085 < t < 0.097


def test_bad_targets_are_rejected():
    with pytest.raises(ParameterError, match="theta_to"):
        min_move_time(PhysicalParams(), 0.1, 2.0)
