"""PDC and NUIO synthesis: certificates re-checked here, failures, gains file, CLI."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
from scipy.linalg import expm

import etv_design.pdc_design as pdc_design
from etv_core.errors import DesignError, ParameterError, RankConditionError
from etv_core.gains_format import gains_from_mapping, load_gains, save_gains
from etv_core.parameters import load_parameter_set
from etv_core.ts_model import TSModel, build_ts_model
from etv_design.cli import main
from etv_design.nuio_design import decoupling, design_nuio, discretize
from etv_design.pdc_design import design_pdc, hold_voltage, verify_pdc
from etv_design.synthesis import design

DVE5 = load_parameter_set("dv-e5")
PAPER = load_parameter_set("paper-table1")
DT = 1e-3


@pytest.fixture(scope="module")
def dve5():
    return design("dv-e5")


@pytest.fixture(scope="module")
def paper():
    return design("paper-table1", variant="paper", u_max=None, obs_radius=None)


def _box(region):
    r1, r2 = region
    return [np.array(v) for v in ((r1, r2), (r1, -r2), (-r1, r2), (-r1, -r2))]


def independent_check(d, u_max=None):
    """Re-derive every claim of a design from its matrices alone."""
    m, p, o = d.model, d.pdc, d.nuio
    X = p.X
    assert np.linalg.eigvalsh(X).min() > 0
    Xi = np.linalg.inv(X)
    for i in range(4):
        Q = (m.A[i] - m.B[i] @ p.K[i]) @ X
        assert np.linalg.eigvalsh(Q + Q.T + 2 * p.alpha * X).max() < 0
        assert np.linalg.eigvals(m.A[i] - m.B[i] @ p.K[i]).real.max() < -p.alpha
    for v in _box(p.region):
        assert v @ Xi @ v <= 1.0  # the box is in the ellipsoid
        assert max(abs((k @ v).item()) for k in p.K) <= p.peak_voltage * (1 + 1e-9)
    if u_max is not None:
        assert p.peak_voltage <= u_max
    C, D = m.C[0], m.D[0]
    I2 = np.eye(2)
    assert np.allclose(o.E @ C @ D, -D, rtol=1e-12, atol=1e-9)
    assert np.linalg.eigvalsh(o.X2).min() > 0
    for i in range(4):
        N = (I2 + o.E @ C) @ m.A[i] - o.K[i] @ C
        assert np.allclose(o.N[i], N)
        assert np.allclose(o.G[i], (I2 + o.E @ C) @ m.B[i])
        assert np.allclose(o.L[i], o.K[i] - o.N[i] @ o.E)
        assert np.linalg.eigvalsh(N.T @ o.X2 + o.X2 @ N + 2 * o.beta * o.X2).max() < 0
        eig = np.linalg.eigvals(N)
        assert eig.real.max() < -o.beta
        if o.radius is not None:
            assert np.abs(eig).max() < o.radius
    assert d.pdc.certificate.passed and d.nuio.certificate.passed


def test_default_dv_e5_design_is_certified_and_fits_the_supply(dve5):
    independent_check(dve5, u_max=12.0 - hold_voltage(dve5.model))
    assert dve5.pdc.u_max == pytest.approx(12.0 - hold_voltage(dve5.model))
    assert dve5.pdc.imposed_27 == ()  # equal B_i: (27) is redundant
    # observer faster than the controller, discretisable at 1 kHz
    assert dve5.nuio.eigs.real.max() < 4 * dve5.pdc.closed_loop_eigs.real.max()
    assert np.abs(dve5.nuio.eigs).max() < 1 / (5 * DT)
    # the fixed mode is the invariant zero av - 1 of (A, D = 1e3 [1; 1], C)
    assert dve5.nuio.fixed_eigs[0][0] == pytest.approx(DVE5.reduced().av - 1.0)
    assert dve5.solve_time < 1.0


def test_observer_error_obeys_N_and_ignores_the_unknown_input(dve5):
    """Simulate (12) and the observer with a large d(t): the error decays as exp(N t)."""
    m, o = dve5.model, dve5.nuio
    rng = np.random.default_rng(11)
    x, xhat0 = np.array([0.4, 0.0]), np.array([0.0, 5.0])
    v = xhat0 + (o.E @ m.C[0] @ x)
    dt, e0 = 1e-5, xhat0 - x
    for k in range(2000):  # 20 ms, RK-free: tiny Euler steps
        h = m.weights(x)
        u, d = 3.0, 5.0 * np.sin(300 * k * dt) + rng.normal()
        y = m.C[0] @ x
        v = v + dt * (h @ (o.N @ v + (o.G @ [u]) + (o.L @ y) + o.F))
        x = x + dt * m.rhs(x, u, d)
    err = v - o.E @ (m.C[0] @ x) - x
    assert np.allclose(err, expm(o.N[0] * 0.02) @ e0, atol=2e-3 * np.abs(e0).max())


def test_paper_table1_design_is_certified(paper):
    independent_check(paper)
    k1 = paper.pdc.K[:, 0, 0]
    assert (k1 < -70.16).all()  # what rules 1 and 3 need (see test_paper_gains)
    assert paper.nuio.fixed_eigs[0][0].real == pytest.approx(-1205.984, abs=1e-3)


def test_distinct_input_matrices_impose_27():
    m = build_ts_model(DVE5)
    B = m.B * np.array([1.0, 0.6, 1.0, 0.6])[:, None, None]
    model = TSModel("offset", m.A, B, m.C, m.D, m.f, m.x_eq, m.params)
    p = design_pdc(model, alpha=5.0, u_max=None)
    assert p.imposed_27 == ((1, 2), (1, 4), (2, 3), (3, 4))
    for i, j in [(0, 1), (1, 2)]:
        Q = (model.A[i] + model.A[j]) @ p.X - (B[i] @ p.K[j] + B[j] @ p.K[i]) @ p.X
        assert np.linalg.eigvalsh(Q + Q.T + 4 * 5.0 * p.X).max() < 0


def test_a_bad_solution_fails_the_independent_certificate(dve5):
    m, p = dve5.model, dve5.pdc
    assert verify_pdc(m, p.K, p.X, p.alpha, p.region, p.u_max).passed
    bad = verify_pdc(m, -p.K, p.X, p.alpha, p.region, p.u_max)
    assert not bad.passed and bad.failures()[0].name.startswith("(26) rule 1")
    assert not verify_pdc(m, 10 * p.K, p.X, p.alpha, p.region, p.u_max).passed  # voltage


def test_status_optimal_is_never_trusted(monkeypatch):
    """A solver that says 'optimal' but returns garbage must not get through."""

    def lying_solver(problem, what):
        for var in problem.variables():
            var.value = (
                np.eye(*var.shape)
                if var.shape and var.shape[0] == var.shape[-1]
                else np.zeros(var.shape)
            )
        return 0.0

    monkeypatch.setattr(pdc_design, "solve_sdp", lying_solver)
    with pytest.raises(DesignError, match=r"^PDC certificate failed: \(26\) rule 1"):
        design_pdc(build_ts_model(DVE5), u_max=None)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"alpha": 40.0}, r"peak-voltage bound: .* alpha=40 is 37.\d V > u_max = 8.81 V"),
        (
            {"alpha": 150.0, "u_max": None},
            r"\(26\)-\(27\) with decay rate alpha=150 .*: infeasible",
        ),
    ],
)
def test_infeasible_designs_fail_with_one_line(kwargs, match):
    with pytest.raises(DesignError, match=match) as info:
        design_pdc(build_ts_model(DVE5), **kwargs)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, ValueError)


def test_paper_table1_cannot_be_held_within_12_volts():
    with pytest.raises(DesignError, match=r"needs up to 110 V, more than the 12 V supply"):
        design_pdc(build_ts_model(PAPER, "paper"))


def test_rank_condition_failure_for_a_torque_disturbance():
    model = build_ts_model(DVE5, D=[0.0, 1.0 / DVE5.J])
    with pytest.raises(RankConditionError, match=r"rank\(C D\) = 0 < rank\(D\) = 1"):
        design_nuio(model)
    with pytest.raises(RankConditionError):
        design("dv-e5", D=[0.0, 1.0 / DVE5.J])


def test_fixed_eigenvalues_are_checked_before_solving():
    with pytest.raises(DesignError, match=r"N_1 has the eigenvalue 83.48 fixed .* unstable"):
        design_nuio(build_ts_model(DVE5, "paper"))  # av + mu - 1 > 0: no NUIO
    with pytest.raises(DesignError, match=r"-51.76 fixed .* decay rate beta=60"):
        design_nuio(build_ts_model(DVE5), beta=60.0)
    with pytest.raises(DesignError, match=r"-1206 fixed .* outside \|lambda\| < 200"):
        design_nuio(build_ts_model(PAPER, "paper"))


def test_without_unknown_input_no_eigenvalue_is_fixed():
    U, V = decoupling([[1.0, 0.0]], np.zeros((2, 1)))
    assert not U.any() and np.array_equal(V, [[1.0]])
    o = design_nuio(build_ts_model(DVE5, D=[0.0, 0.0]))
    assert o.fixed_eigs == ((),) * 4 and o.beta == pytest.approx(50.0)
    assert o.Y.any() and o.certificate.passed
    assert (o.eigs.real < -50.0).all() and (np.abs(o.eigs) < 200.0).all()


def test_discretisation_is_the_exact_hold(dve5):
    dis = discretize(dve5.nuio, DT)
    o = dve5.nuio
    assert np.allclose(dis.Phi[0], expm(o.N[0] * DT))
    assert np.abs(np.linalg.eigvals(dis.Phi[0])).max() < 1.0
    # constant u, y: the discrete fixed point equals the continuous one
    u, y = np.array([2.0]), np.array([0.3])
    v_c = -np.linalg.solve(o.N[1], o.G[1] @ u + o.L[1] @ y + o.F[1])
    v_d = np.linalg.solve(np.eye(2) - dis.Phi[1], dis.Gu[1] @ u + dis.Gy[1] @ y + dis.Gf[1])
    assert np.allclose(v_c, v_d)
    with pytest.raises(ParameterError):
        discretize(o, 0.0)


def test_bad_design_arguments_are_parameter_errors():
    m = build_ts_model(DVE5)
    for kwargs in (
        {"alpha": -1.0},
        {"alpha": float("nan")},
        {"region": (1.0,)},
        {"u_max": 0.0},
        {"radius": 5.0},
    ):
        with pytest.raises(ParameterError):
            design_pdc(m, **kwargs)
    with pytest.raises(ParameterError):
        design_nuio(m, beta=-2.0)


# --- gains file -----------------------------------------------------------------------------


def test_gains_file_round_trip_and_ros_params_format(dve5, tmp_path):
    from rclpy.parameter import parameter_dict_from_yaml_file, parameter_value_to_python

    path = save_gains(tmp_path / "gains.yaml", dve5)
    g = load_gains(path)
    ref = dve5.gains
    for name in ("K", "E", "N", "G", "L", "F", "A", "B", "C", "offsets", "x_eq"):
        assert np.array_equal(getattr(g, name), getattr(ref, name)), name
    assert (g.variant, g.params, g.alpha, g.u_max, g.radius) == (
        "offset",
        "dv-e5",
        10.0,
        ref.u_max,
        200.0,
    )
    ros = parameter_dict_from_yaml_file(str(path), use_wildcard=True)
    assert ros["pdc.K"].value.type == 8 and ros["pdc.K_shape"].value.type == 7  # double/int arrays
    g2 = gains_from_mapping({k: parameter_value_to_python(p.value) for k, p in ros.items()})
    assert np.array_equal(g2.N, ref.N) and g2.membership_functions().kind == "crisp"


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize(
    "old, new, match",
    [
        ("      K: [", "      Kx: [", "missing field pdc.K"),
        ("K_shape: [4, 1, 2]", "K_shape: [4, 2, 2]", r"pdc.K_shape is \[4, 2, 2\]"),
        ("E: [-1.0, -1.0]", "E: [-1.0]", "nuio.E has 1 values, expected 2"),
        ("variant: offset", "variant: folded", "model.variant must be one of"),
        ("format: 1", "format: 7", "model.format must be 1"),
        ("rules: 4", "rules: four", "model.rules must be an integer"),
        ("beta: ", "beta: .nan #", "nuio.beta must be a finite number"),
    ],
)
def test_bad_gains_files_are_named(dve5, tmp_path, old, new, match):
    path = save_gains(tmp_path / "g.yaml", dve5)
    _edit(path, old, new)
    with pytest.raises(ParameterError, match=match):
        load_gains(path)


def test_truncated_missing_and_foreign_gains_files(dve5, tmp_path):
    path = save_gains(tmp_path / "g.yaml", dve5)
    text = path.read_text()
    for cut in (len(text) // 3, len(text) // 2, len(text) - 40):
        path.write_text(text[:cut])
        with pytest.raises(ParameterError):
            load_gains(path)
    with pytest.raises(ParameterError, match="cannot read"):
        load_gains(tmp_path / "absent.yaml")
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ParameterError, match="not a ROS params file"):
        load_gains(path)
    path.write_text("node:\n  other: 1\n")
    with pytest.raises(ParameterError, match="ros__parameters"):
        load_gains(path)


# --- CLI ---------------------------------------------------------------------------------


def test_cli_writes_gains_and_prints_a_summary(tmp_path, capsys):
    out = tmp_path / "gains.yaml"
    assert main(["--params", "dv-e5", "--model", "offset", "--alpha", "8", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "PDC: alpha = 8" in text and "NUIO" in text and "solve time" in text
    assert load_gains(out).alpha == 8.0


def test_cli_json(capsys):
    assert main(["--json", "--alpha", "5"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ok"] and doc["pdc"]["certificate"]["passed"]
    assert doc["nuio"]["certificate"]["passed"]
    assert doc["pdc"]["alpha"] == 5.0 and len(doc["nuio"]["fixed_eigs"]) == 4


@pytest.mark.parametrize(
    "argv, code, match",
    [
        (["--alpha", "-3"], 2, "argument --alpha: expected a value >= 0"),
        (["--region", "1,2,3"], 2, "expected two comma-separated numbers"),
        (["--params", "no-such-set"], 2, "unknown parameter set 'no-such-set'"),
        (["--model", "folded"], 2, "invalid choice"),
        (["--width", "0,1", "--membership", "smooth"], 2, "width must be"),
        (["--alpha", "40", "--region", "1.5708,30"], 1, "peak-voltage bound"),  # full step
        (["--disturbance", "0,476.19"], 1, r"rank\(C D\) = 0 < rank\(D\) = 1"),
    ],
)
def test_cli_errors_are_one_line_not_tracebacks(argv, code, match, capsys):
    assert main(argv) == code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert re.search(match, err)
    assert err.strip().splitlines()[-1].startswith("etv-design: error:")


def test_cli_json_failure_and_help(capsys):
    assert main(["--json", "--alpha", "40", "--region", "1.5708,30"]) == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False
    assert main(["--help"]) == 0
    assert "ROS 2 params file" in capsys.readouterr().out


def test_loop_design_is_dv_e5s_at_the_body_time_scale():
    from etv_core.parameters import PhysicalParams
    from etv_design.synthesis import LOOP_DESIGN, loop_design

    assert loop_design("dv-e5") == LOOP_DESIGN
    assert loop_design("paper-table1") == LOOP_DESIGN  # b < 0: no time scale
    p, c = PhysicalParams(), 1.4  # dv-e5 with time compressed by c
    body = dataclasses.replace(p, J=p.J / c**2, B=p.B / c, Kv=p.Kv / c, L=p.L / c)
    scaled = loop_design(body)
    assert scaled["alpha"] == pytest.approx(c * LOOP_DESIGN["alpha"], rel=1e-12)
    assert scaled["beta"] == pytest.approx(c * LOOP_DESIGN["beta"], rel=1e-12)
    assert scaled["region"] == pytest.approx((0.01, c * 1.0), rel=1e-12)
    nominal, fast = design(p, **LOOP_DESIGN).pdc, design(body, **scaled).pdc
    assert fast.certificate.passed and fast.decay_rate >= scaled["alpha"] * (1 - 1e-6)
    # in scaled time the same design: K = K_nom diag(1, 1/c), the same peak voltage
    np.testing.assert_allclose(fast.K[:, 0, :] * [1.0, c], nominal.K[:, 0, :], rtol=1e-4)
    assert fast.peak_voltage == pytest.approx(nominal.peak_voltage, rel=1e-4)


def test_loop_design_keeps_the_observer_below_the_body_invariant_zero():
    from etv_core.parameters import PhysicalParams
    from etv_core.time_scale import time_scale
    from etv_design.synthesis import LOOP_DESIGN, loop_design

    # slower than dv-e5 (c = 0.72) and damped less still: its zero 1 - av is at 23.8 1/s,
    # below c x beta = 29.2 1/s
    body = PhysicalParams(J=0.0025, B=0.007, Kt=0.30, Kv=0.30, R=1.8, L=0.0012, m1=0.10, Fs=0.32)
    c = time_scale(body)
    av = -(body.Kt * body.Kv / body.R + body.B) / body.J  # plate side, gear folded in
    loop = loop_design(body)
    assert c * LOOP_DESIGN["beta"] > 1.0 - av
    assert loop["beta"] == pytest.approx(0.9 * (1.0 - av), rel=1e-9)
    d = design(body, **loop)
    assert d.nuio.certificate.passed and d.pdc.certificate.passed
    assert loop["alpha"] == pytest.approx(c * LOOP_DESIGN["alpha"], rel=1e-12)  # unchanged


def test_loop_synthesis_lowers_alpha_for_a_motor_too_weak_for_it():
    from etv_core.errors import PeakVoltageError
    from etv_core.parameters import PhysicalParams
    from etv_design.synthesis import loop_design, loop_synthesis

    p = PhysicalParams()
    weak = dataclasses.replace(p, Kt=0.45 * p.Kt, Kv=0.45 * p.Kv, R=1.4 * p.R)
    loop = loop_design(weak)
    with pytest.raises(PeakVoltageError):
        design(weak, **loop)  # the headroom left by spring and friction: about 2 V
    d = loop_synthesis(weak)
    assert d.pdc.certificate.passed and d.nuio.certificate.passed
    assert 0.5 * loop["alpha"] < d.pdc.alpha < loop["alpha"]
    assert d.pdc.peak_voltage <= d.pdc.u_max
    with pytest.raises(PeakVoltageError):  # to fit the alpha given, nothing is lowered
        loop_synthesis(weak, alpha=loop["alpha"])


def test_loop_design_widens_the_observer_disk_for_a_strongly_damped_body():
    from etv_core.parameters import PhysicalParams
    from etv_design.synthesis import DEFAULT_OBSERVER_RADIUS, loop_design

    p = PhysicalParams()  # a light plate on a strong motor: Kt Kv / (R J) 7.3 x dv-e5's
    body = dataclasses.replace(p, J=0.45 * p.J, Kt=1.4 * p.Kt, Kv=1.4 * p.Kv, R=0.6 * p.R)
    zero = 1.0 - body.reduced().av  # the observer's invariant zero, fixed for any gain
    assert zero > DEFAULT_OBSERVER_RADIUS
    loop = loop_design(body)
    assert loop["obs_radius"] == pytest.approx(1.25 * zero, rel=1e-6)
    d = design(body, **loop)
    assert d.nuio.certificate.passed and d.pdc.certificate.passed
    assert "obs_radius" not in loop_design(p)  # dv-e5's zero is at 51.8 1/s


def test_cli_defaults_are_the_loop_design_at_the_body_time_scale(tmp_path, capsys):
    from etv_core.parameters import PhysicalParams, as_dict

    p, c = PhysicalParams(), 1.25
    body = dataclasses.replace(p, J=p.J / c**2, B=p.B / c, Kv=p.Kv / c, L=p.L / c)
    path = tmp_path / "fast.yaml"
    values = "\n".join(f"    {k}: {v!r}" for k, v in as_dict(body).items())
    path.write_text(f"/**:\n  ros__parameters:\n    model: physical\n{values}\n")
    assert main(["--params", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pdc"]["alpha"] == pytest.approx(150.0 * c, rel=1e-12)
    assert out["pdc"]["region"] == pytest.approx([0.01, c], rel=1e-12)
    assert out["nuio"]["beta"] == pytest.approx(40.0 * c, rel=1e-12)
    assert main(["--params", str(path), "--alpha", "40", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pdc"]["alpha"] == 40.0
