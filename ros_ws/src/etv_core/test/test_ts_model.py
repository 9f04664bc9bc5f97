"""T-S model (13)-(19): memberships, local matrices against hand-derived values, exactness."""

from __future__ import annotations

import math

import numpy as np
import pytest

from etv_core.errors import ParameterError
from etv_core.parameters import load_parameter_set
from etv_core.ts_model import RULE_SIGNS, Membership, TSModel, build_ts_model, reduced_rhs

DVE5 = load_parameter_set("dv-e5")
PAPER = load_parameter_set("paper-table1")
CRISP = Membership("crisp")
SMOOTH = Membership("smooth", (0.02, 2.0))


@pytest.mark.parametrize(
    "z, rule", [((-0.2, -3.0), 0), ((0.3, -1.0), 1), ((-0.1, 2.0), 2), ((0.5, 5.0), 3)]
)
def test_crisp_weights_select_the_rule_of_the_signs(z, rule):
    h = CRISP.weights(z)
    assert h.tolist() == [1.0 if i == rule else 0.0 for i in range(4)]
    assert RULE_SIGNS[rule] == tuple(int(np.sign(v)) for v in z)


def test_crisp_weights_split_evenly_on_a_switching_line():
    assert CRISP.weights((0.0, -1.0)).tolist() == [0.5, 0.5, 0.0, 0.0]
    assert CRISP.weights((0.0, 0.0)).tolist() == [0.25] * 4


def test_smooth_weights_are_tanh_sectors_that_tend_to_crisp():
    assert np.allclose(SMOOTH.weights((0.0, 0.0)), 0.25)
    z = (0.01, -1.0)  # half a width on each premise
    p1, p2 = 0.5 * (1 + np.tanh(0.5)), 0.5 * (1 + np.tanh(-0.5))
    assert np.allclose(
        SMOOTH.weights(z), [(1 - p1) * (1 - p2), p1 * (1 - p2), (1 - p1) * p2, p1 * p2]
    )
    far = SMOOTH.weights((0.3, 30.0))  # 15 widths away
    assert far[3] > 1 - 1e-9
    narrow = Membership("smooth", (0.002, 0.2)).weights((0.01, 1.0))
    assert narrow[3] > SMOOTH.weights((0.01, 1.0))[3]


@pytest.mark.parametrize("membership", [CRISP, SMOOTH, Membership("smooth", (1e-6, 1e3))])
def test_weights_are_nonnegative_and_sum_to_one_for_every_input(membership):
    rng = np.random.default_rng(20180505)
    z = np.concatenate(
        [
            rng.normal(scale=[0.5, 50.0], size=(3000, 2)),
            rng.normal(scale=[1e-7, 1e-5], size=(500, 2)),
            rng.choice([0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300, np.inf, -np.inf], size=(500, 2)),
        ]
    )
    h = membership.weights(z)
    assert h.shape == (4000, 4)
    assert (h >= 0.0).all() and (h <= 1.0).all()
    assert np.allclose(h.sum(axis=-1), 1.0, rtol=0, atol=1e-12)


def test_membership_rejects_nan_and_bad_settings():
    with pytest.raises(ParameterError, match="NaN"):
        CRISP.weights((np.nan, 0.0))
    with pytest.raises(ParameterError, match="membership must be"):
        Membership("gaussian")
    with pytest.raises(ParameterError, match="width"):
        Membership("smooth", (0.0, 1.0))
    with pytest.raises(ParameterError, match="shape"):
        CRISP.weights((1.0, 2.0, 3.0))


def test_dv_e5_offset_model_matrices_by_hand():
    # a21 = -m1/J, av = -B/J - (Kt/J) Kv / R, b = Kt/(J R), lam = D/J, mu = Fs/J
    a21, av, b = -41.428571428571, -50.758412698413, 121.587301587302
    lam, mu = 188.571428571429, 135.238095238095
    m = build_ts_model(DVE5, "offset")
    for i in range(4):
        assert np.allclose(m.A[i], [[0.0, 1.0], [a21, av]], rtol=1e-11)
        assert np.allclose(m.B[i], [[0.0], [b]], rtol=1e-11)
        assert np.array_equal(m.C[i], [[1.0, 0.0]])
        assert np.array_equal(m.D[i], [[1e3], [1e3]])
    assert np.allclose(
        m.f, [[0, lam + mu], [0, -lam + mu], [0, lam - mu], [0, -lam - mu]], rtol=1e-11
    )
    assert np.array_equal(m.x_eq, [0.1, 0.0])


def test_paper_table1_paper_model_matrices_by_hand():
    # av = -1680.1 - (-32.982)(-0.0245)/(-1.098) = -1679.364063; b = -32.982/1.098
    av, b, a21, lam, mu = -1679.3640628415, -30.038251366120, 1 / 18, 2107.3, 474.38
    m = build_ts_model(PAPER, "paper")
    expected = [
        [a21 + lam, av + mu],
        [a21 - lam, av + mu],
        [a21 + lam, av - mu],
        [a21 - lam, av - mu],
    ]
    for i, row in enumerate(expected):
        assert np.allclose(m.A[i], [[0.0, 1.0], row], rtol=1e-11)
        assert np.allclose(m.B[i], [[0.0], [b]], rtol=1e-11)
    assert np.allclose(m.A[0][1], [2107.355555555556, -1204.984062841530], rtol=1e-12)
    assert not m.f.any() and not m.x_eq.any()


def test_disturbance_direction_is_an_argument():
    m = build_ts_model(DVE5, "offset", D=[0.0, 1 / DVE5.J])
    assert np.allclose(m.D[2], [[0.0], [476.190476190476]])
    assert build_ts_model(DVE5, D=np.ones((2, 2))).D.shape == (4, 2, 2)
    with pytest.raises(ParameterError, match="D must be"):
        build_ts_model(DVE5, D=[1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="variant"):
        build_ts_model(DVE5, "folded")


def _random_states(rng, params, n):
    x = np.column_stack(
        [rng.uniform(params.theta_min, params.theta_max, n), rng.uniform(-30.0, 30.0, n)]
    )
    keep = (np.abs(x[:, 0] - params.reduced().x10) > 1e-6) & (np.abs(x[:, 1]) > 1e-6)
    return x[keep]


@pytest.mark.parametrize("params", [DVE5, PAPER])
def test_offset_variant_with_crisp_memberships_is_exactly_model_12(params):
    rng = np.random.default_rng(7)
    m = build_ts_model(params, "offset")
    for x in _random_states(rng, params, 300):
        u, d = rng.uniform(-12, 12), rng.normal()
        assert np.allclose(m.rhs(x, u, d), reduced_rhs(params, x, u, d), rtol=1e-12, atol=1e-9)


def test_paper_variant_is_not_model_12():
    """Folding sgn into A_i drops the constants: the paper model rests at x = 0, (12) does not."""
    m = build_ts_model(PAPER, "paper")
    assert np.allclose(m.rhs([0.0, 0.0], 0.0), 0.0)
    x = np.array([0.05, -1.0])  # rule 1: x1 < x10, x2 < 0
    exact, folded = reduced_rhs(PAPER, x, 0.0), m.rhs(x, 0.0)
    p = PAPER.reduced()
    # (12): -lam sgn(x1 - x10) - mu sgn(x2) = +lam + mu; folded: +lam x1 + mu x2
    assert exact[1] == pytest.approx(p.a21 * (0.05 - 0.1) + p.lam - p.av + p.mu)
    assert folded[1] == pytest.approx((p.a21 + p.lam) * 0.05 - (p.av + p.mu))
    assert abs(folded[1] - exact[1]) > 0.5 * abs(exact[1])
    rng = np.random.default_rng(3)
    rel = [
        abs(m.rhs(x, 0.0)[1] / reduced_rhs(PAPER, x, 0.0)[1] - 1.0)
        for x in _random_states(rng, PAPER, 400)
    ]
    assert np.mean(np.array(rel) > 0.1) > 0.9  # off by > 10 % almost everywhere


def test_smooth_offset_model_is_the_tanh_friction_model():
    m = build_ts_model(DVE5, "offset", membership=SMOOTH)
    p = DVE5.reduced()
    x = np.array([0.11, -0.7])
    z1, z2 = x[0] - p.x10, x[1]
    acc = p.a21 * z1 - p.lam * np.tanh(z1 / 0.02) + p.av * z2 - p.mu * np.tanh(z2 / 2.0) + p.b * 1.5
    assert np.allclose(m.rhs(x, 1.5), [x[1], acc], rtol=1e-12)


def test_model_validates_shapes_and_is_read_only():
    m = build_ts_model(DVE5)
    with pytest.raises(ParameterError, match="B has shape"):
        TSModel("offset", m.A, m.B[:, :1, :], m.C, m.D, m.f, m.x_eq, m.params)
    with pytest.raises(ValueError):
        m.A[0, 0, 0] = 1.0


@pytest.mark.parametrize("membership", [CRISP, SMOOTH], ids=["crisp", "smooth"])
def test_scalar_weights_equal_the_array_ones(membership):
    rng = np.random.default_rng(3)
    zs = [(0.0, 0.0), (0.0, -2.0), (0.3, 0.0)] + [tuple(z) for z in rng.normal(0, 0.02, (50, 2))]
    for z in zs:
        got = membership.weights2(*z)
        if membership.kind == "crisp":
            assert list(got) == membership.weights(z).tolist()
        else:
            np.testing.assert_allclose(got, membership.weights(z), rtol=1e-15, atol=1e-16)
    with pytest.raises(ParameterError):
        membership.weights2(math.nan, 0.0)
