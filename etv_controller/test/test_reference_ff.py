"""Reference derivatives for the 2-DOF law: smooth signals differentiated, jumps are edges."""

from __future__ import annotations

import math

import pytest

from etv_controller.reference_ff import ReferenceDerivatives

DT = 1e-3


def test_sine_derivatives_lag_by_half_and_one_tick():
    d = ReferenceDerivatives(1.5e3, 30.0)
    w = 2 * math.pi * 5.0
    for k in range(200):
        v, a = d.update(DT if k else 0.0, 0.3 * math.sin(w * k * DT))
    t = 199 * DT
    assert v == pytest.approx(0.3 * w * math.cos(w * (t - DT / 2)), abs=1e-3)
    assert a == pytest.approx(-0.3 * w * w * math.sin(w * (t - DT)), abs=0.05)
    assert not d.edge


def test_a_step_is_an_edge_with_no_derivatives():
    d = ReferenceDerivatives(1.5e3, 30.0)
    d.update(0.0, 0.2)
    d.update(DT, 0.2)
    assert d.update(DT, 0.21) == (0.0, 0.0) and d.edge  # 10 rad/s in one tick: 1e4 rad/s^2
    assert d.update(DT, 0.21) == (0.0, 0.0) and not d.edge  # the jump's end is no new edge
    assert d.update(DT, 0.21) == (0.0, 0.0)


def test_a_ramp_from_rest_is_picked_up_after_its_first_tick():
    d = ReferenceDerivatives(1.5e3, 30.0)
    d.update(0.0, 0.2)
    out = [d.update(DT, 0.2 + 3.0 * DT * k) for k in range(1, 5)]
    assert out[0] == (0.0, 0.0)  # 3e3 rad/s^2 at the corner: beyond the plate, an edge
    assert out[-1][0] == pytest.approx(3.0) and out[-1][1] == pytest.approx(0.0, abs=1e-6)
