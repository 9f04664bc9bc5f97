"""The paper's published K_TS,1..4, X1 (35) and X2 (36) on its own model (paper-table1)."""

from __future__ import annotations

import numpy as np
import pytest

from etv_design.paper_gains import PAPER_K, evaluate_paper_numbers, report
from etv_design.pdc_design import design_pdc


@pytest.fixture(scope="module")
def ev():
    return evaluate_paper_numbers()


def test_published_gains_1_and_3_do_not_stabilise_their_own_local_models(ev):
    assert ev.stabilising == (False, True, False, True)
    assert ev.stabilising_plus == (False, True, False, True)  # whatever the sign convention
    assert ev.closed_loop_eigs[0].real.max() == pytest.approx(1.7875, abs=1e-3)
    assert ev.closed_loop_eigs[2].real.max() == pytest.approx(0.9624, abs=1e-3)
    # A_1, A_3 have a21 + lam = +2107.36: b k1 > 2107.36 needs k1 < -70.16, published |k1| < 1.7
    assert ev.k1_limit[[0, 2]] == pytest.approx([-70.156, -70.156], abs=1e-3)
    assert np.abs(PAPER_K[:, 0, 0]).max() < 1.7


def test_published_X1_is_positive_definite_but_satisfies_no_lmi(ev):
    assert ev.x1_eigs.min() > 0
    assert all(not c.passed for c in ev.lmi24 + ev.lmi25 + ev.lmi26_x1)
    assert ev.lmi24[0].max_eig == pytest.approx(24878, rel=1e-3)
    assert min(c.max_eig for c in ev.lmi24) > 1e4


def test_published_X2_admits_observer_gains(ev):
    assert ev.x2_eigs.min() > 0
    assert np.array_equal(ev.E, [[-1.0], [-1.0]])
    # best lambda_max of (33) = (N^T X2 + X2 N)_22 = 2 (av +/- mu - 1) X2_22, out of reach of K_i
    c = ev.model.A[:, 1, 1] - 1.0
    assert ev.lmi33_best == pytest.approx(2 * c * 0.0002, rel=1e-9)
    assert (ev.lmi33_best < 0).all()
    assert ev.observer_eigs.real.max() < 0
    assert np.sort(ev.observer_eigs.real, axis=1)[:, 0] == pytest.approx(c, rel=1e-9)


def test_our_design_stabilises_the_same_local_models(ev):
    p = design_pdc(ev.model, alpha=1.0, u_max=None)
    assert p.closed_loop_eigs.real.max() < -1.0
    assert (p.K[:, 0, 0] < ev.k1_limit[0]).all()


def test_report_names_the_unstable_rules(ev):
    text = report(ev)
    assert text.count("UNSTABLE") == 4 and "rule 1" in text and "(36)" in text
