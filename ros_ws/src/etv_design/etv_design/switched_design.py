"""Switched-system baseline: two linear models from (9), a UIO and a state feedback per mode.

This is the comparison method of the paper (section 4, refs. [16], [17]): the
throttle as a switched linear system with one model for the plate above the
limp-home position and one below, switched on the measured angle.

**Models** (:func:`build_switched_model`). Transfer function (9) is the linear
part of (8): with the sgn terms and the constant ``m1 theta0`` neglected, and
plate-side SI constants (gear folded in, radians),
``H(s) = Kt / (L J s^3 + (R J + L B) s^2 + (R B + Kv Kt + Ks L) s + Ks R)``.
The two models differ by the *effective* spring gain ``Ks``, identified by least
squares from the spring characteristic (6) over each mode's range of the
reference interval ``[0, pi/2]``: ``T_sp(theta) ~ Ks (theta - theta0)`` gives
``Ks = m1 + 3 D / (2 Delta)`` with ``Delta`` the width of the range on that side
(the preload ``D`` seen from a narrow range is a stiff spring). As for the T-S
model, the electrical pole ``R/L`` (1000 rad/s) is neglected (the paper's (10)),
so both methods estimate the same two states on the same topics; the mode model
is ``x' = A_q x + B u + E d``, ``y = C x``, ``x = (theta - theta0, omega)``,
``A_q = [[0, 1], [-Ks_q / J, av]]``, and ``E`` the paper's unknown-input
direction ``1e3 [1; 1]``.

**UIO per mode** (:func:`design_uio`; Chen, Patton and Zhang 1996):
``z' = F_q z + T B u + K_q y``, ``x_hat = z + H y``, with ``H = E (C E)^+``
(needs ``rank(C E) = rank(E)``), ``T = I - H C``, ``F_q = T A_q - K1_q C``,
``K2_q = F_q H``, ``K_q = K1_q + K2_q``; the error obeys ``e' = F_q e`` whatever
``d``. ``K1_q`` comes from LMIs with one Lyapunov matrix ``P`` common to both
modes (``F_q^T P + P F_q + 2 beta P < 0`` and a pole disk, with ``W_q = P K1_q``),
so the estimation error decays under arbitrary switching.

**State feedback per mode** (:func:`design_feedback`): ``xi = (theta - y_d,
omega)``, ``u = sat(u_ff(y_d) - K_q xi + z)``; ``K_q`` from LMIs with a common
``X`` (decay ``alpha`` for both modes, so the switched closed loop of the models
is stable under arbitrary switching) minimising the peak ``|K_q xi|`` over an
invariant ellipsoid that holds a local state box: the LMIs, decay rate and box
of the T-S loop design, on the two linear modes. ``u_ff`` is the steady state of
the reference's mode model, ``-a21_q (y_d - theta0) / b``; ``z`` is the T-S
tracking law's conditional integrator (same gain, zone and anti-windup), so
the two methods differ only in the model they are built on. (An integrator
inside the LMIs, as a third state, is infeasible at this decay rate within the
ellipsoid cap: ``docs/BASELINES.md``.)

The cores (:class:`etv_observer.switched_uio.SwitchedUIO`,
:class:`etv_controller.switched.SwitchedController`) take ``dt``
explicitly, hold on ``dt == 0``, raise on a negative or non-finite ``dt`` and
reject (count) non-finite inputs. Design and gains: ``docs/BASELINES.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag

from etv_core.errors import DesignError, ParameterError, RankConditionError
from etv_core.parameters import PhysicalParams, ReducedParams, as_parameter_set
from etv_core.ts_model import DEFAULT_D
from etv_design.lmi import (
    DEFAULT_MARGIN,
    SOLVE_MARGIN_FACTOR,
    Certificate,
    EqualityCheck,
    certified_decay,
    fmt_eigs,
    fmt_matrix,
    lmi_check,
    solve_sdp,
)

MODES = ("below", "above")
"""Mode 0: plate below the limp-home angle theta0; mode 1: above (or at) it."""


REFERENCE_RANGE = (0.0, math.pi / 2)
"""The paper's state region for x1 (section 4); the spring fit covers it."""


DEFAULT_ALPHA = 150.0
"""Controller decay rate [1/s]: the T-S loop design's (``etv_design.synthesis.LOOP_DESIGN``)."""


DEFAULT_REGION = (0.01, 1.0)
"""Local box ``|theta - y_d| <= 0.01 rad``, ``|omega| <= 1 rad/s``: the T-S loop design's.
The integral state's side is ``0.01 / alpha`` (an error of the box size decaying at alpha)."""


DEFAULT_BETA = 40.0
"""Observer decay rate [1/s]: the T-S loop design's NUIO beta."""


DEFAULT_RADIUS = 200.0
"""Observer pole disk [rad/s], ``1 / (5 dt)`` at 1 kHz, as for the NUIO."""


OBSERVER_SCALE = (math.pi / 2, 30.0)
"""State scaling of the observer LMIs (the NUIO's ``DEFAULT_REGION``)."""


ELLIPSOID_CAP = 100.0


RANK_RTOL = 1e-9


def _reduced(params) -> ReducedParams:
    return as_parameter_set(params).reduced()


def effective_spring_accel(a21: float, lam: float, width: float) -> float:
    """Least-squares slope of the spring acceleration ``a21 d - lam sgn(d)`` over ``d`` in
    ``[0, width]`` (or ``[-width, 0]``: the same by symmetry), through ``d = 0``:
    ``a21 - 3 lam / (2 width)``."""
    if not (math.isfinite(width) and width > 0.0):
        raise ParameterError(f"the mode's range must have a width > 0, got {width!r}")
    return a21 - 1.5 * lam / width


def spring_gain_fit(params: PhysicalParams, lo: float, hi: float) -> float:
    """Effective spring gain ``Ks`` [N m/rad] of one mode: least squares of
    ``T_sp = m1 (theta - theta0) + D sgn(theta - theta0) ~ Ks (theta - theta0)`` over
    ``[lo, hi]``, which must lie on one side of ``theta0``."""
    t0 = params.theta0
    if not (lo < hi and (hi <= t0 or lo >= t0)):
        raise ParameterError(f"[{lo}, {hi}] must be a non-empty range on one side of theta0 = {t0}")
    return params.m1 + 1.5 * params.D / (hi - lo)


@dataclass(frozen=True, eq=False)
class SwitchedModel:
    """Two linear models ``x' = A_q x + B u + E d``, ``y = C x``, ``x = (theta - theta0, omega)``.

    ``a21[q]``: the effective spring term of mode ``q`` (``-Ks_q / J`` for a physical set);
    ``widths[q]``: the width of the range its spring gain was fitted over.
    """

    A: np.ndarray  # (2, 2, 2)
    B: np.ndarray  # (2, 1)
    C: np.ndarray  # (1, 2)
    E: np.ndarray  # (2, 1)
    a21: tuple[float, ...]  # one per mode
    widths: tuple[float, float]
    av: float
    b: float
    theta0: float
    v_supply: float
    params: ReducedParams

    def mode(self, angle: float) -> int:
        """0 below theta0, 1 at or above it (the switching signal, on the measured angle)."""
        return 0 if angle < self.theta0 else 1

    def hold_voltage(self, angle: float) -> float:
        """The mode model's steady-state voltage at ``angle``: ``-a21_q (angle - theta0) / b``."""
        return -self.a21[self.mode(angle)] * (angle - self.theta0) / self.b


def build_switched_model(params="dv-e5", D=DEFAULT_D, ref_range=REFERENCE_RANGE) -> SwitchedModel:
    """The below/above limp-home models of a parameter set (see the module docstring)."""
    p = _reduced(params)
    lo, hi = (float(v) for v in ref_range)
    if not lo < p.x10 < hi:
        raise ParameterError(f"the reference range [{lo}, {hi}] must contain theta0 = {p.x10}")
    widths = (p.x10 - lo, hi - p.x10)
    a21 = tuple(effective_spring_accel(p.a21, p.lam, w) for w in widths)
    A = np.array([[[0.0, 1.0], [a, p.av]] for a in a21])
    E = np.asarray(D, dtype=float).reshape(2, -1)
    if E.shape != (2, 1) or not np.isfinite(E).all():
        raise ParameterError(f"D must be a finite vector of length 2, got {D!r}")
    return SwitchedModel(
        A=A,
        B=np.array([[0.0], [p.b]]),
        C=np.array([[1.0, 0.0]]),
        E=E,
        a21=a21,
        widths=widths,
        av=p.av,
        b=p.b,
        theta0=p.x10,
        v_supply=p.v_supply,
        params=p,
    )


def transfer_function_9(params: PhysicalParams, Ks: float, inductance: bool = True):
    """``(num, den)`` of (9) in plate-side SI units (rad/V), highest power first.

    ``inductance=False`` is the limit ``L -> 0`` (the reduced model (10)-(12)).
    The paper's (9) is motor-side and in degrees (``180/pi``, ``gamma``); with the gear
    folded in and radians it reads as here.
    """
    J, B, Kt, Kv, R, L = params.J, params.B, params.Kt, params.Kv, params.R, params.L
    if not inductance:
        L = 0.0
    den = np.array([L * J, R * J + L * B, R * B + Kv * Kt + Ks * L, Ks * R])
    if den[0] == 0.0:
        den = den[1:]
    return np.array([Kt]), den


def model_transfer_function(model: SwitchedModel, q: int):
    """``(num, den)`` of ``C (sI - A_q)^-1 B``: ``b / (s^2 - av s - a21_q)``."""
    return np.array([model.b]), np.array([1.0, -model.av, -model.a21[q]])


@dataclass(frozen=True, eq=False)
class UIODesign:
    """Full-order UIO of each mode and what proves it.

    ``H (n,p)``, ``T (n,n)``, ``G = T B (n,m)``; per mode ``F, K1, K2, K (2,n,n|p)``;
    ``P`` the common Lyapunov matrix; ``eigs[q]`` of ``F_q``; ``fixed_eigs`` those of
    ``T A_q`` no ``K1`` can move.
    """

    H: np.ndarray
    T: np.ndarray
    G: np.ndarray
    F: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    K: np.ndarray
    P: np.ndarray
    beta: float
    radius: float | None
    eigs: np.ndarray
    fixed_eigs: tuple
    decay_rate: float
    certificate: Certificate
    solve_time: float


def uio_decoupling(C, E) -> tuple[np.ndarray, np.ndarray]:
    """``H = E (C E)^+`` and ``T = I - H C``; :class:`RankConditionError` unless
    ``rank(C E) = rank(E)``."""
    C, E = np.asarray(C, dtype=float), np.asarray(E, dtype=float)
    scale = max(np.abs(E).max(initial=0.0), 1e-300)
    rE = int(np.linalg.matrix_rank(E, tol=RANK_RTOL * scale))
    CE = C @ E
    rCE = int(np.linalg.matrix_rank(CE, tol=RANK_RTOL * scale))
    if rCE != rE:
        raise RankConditionError(
            f"UIO: rank(C E) = {rCE} != rank(E) = {rE} for C = {C.tolist()}, E = "
            f"{np.round(E, 6).tolist()}: the unknown input cannot be decoupled (Chen, Patton "
            f"and Zhang 1996, theorem 1); no unknown input observer exists"
        )
    H = E @ np.linalg.pinv(CE)
    return H, np.eye(E.shape[0]) - H @ C


def _fixed_modes(P, C, tol: float = 1e-8) -> tuple[complex, ...]:
    n = P.shape[0]
    scale = max(1.0, np.abs(P).max(), np.abs(C).max())
    return tuple(
        complex(lam)
        for lam in np.linalg.eigvals(P)
        if np.linalg.svd(np.vstack([lam * np.eye(n) - P, C]), compute_uv=False)[-1] <= tol * scale
    )


def verify_uio(
    model: SwitchedModel,
    H,
    T,
    F,
    K1,
    K2,
    P,
    beta: float,
    radius: float | None = None,
    margin: float = DEFAULT_MARGIN,
) -> Certificate:
    """Re-check the UIO conditions and the common-Lyapunov LMIs with numpy."""
    H, T, F, K1, K2, P = (np.asarray(a, dtype=float) for a in (H, T, F, K1, K2, P))
    C, E = model.C, model.E
    n = P.shape[0]
    S = np.diag(OBSERVER_SCALE)
    enorm = max(np.abs(E).max(), 1e-300)
    eqs = [
        EqualityCheck("H C E = E (T E = 0)", float(np.abs(H @ C @ E - E).max() / enorm)),
        EqualityCheck("T = I - H C", float(np.abs(T - (np.eye(n) - H @ C)).max())),
    ]
    checks = [lmi_check("P > 0", -P, S, margin)]
    for q in range(2):
        Fq = T @ model.A[q] - K1[q] @ C
        scale = max(np.abs(Fq).max(), 1.0)
        eqs.append(
            EqualityCheck(f"F_{MODES[q]} = T A - K1 C", float(np.abs(F[q] - Fq).max() / scale))
        )
        eqs.append(
            EqualityCheck(f"K2_{MODES[q]} = F H", float(np.abs(K2[q] - F[q] @ H).max() / scale))
        )
        Z = P @ F[q]
        checks.append(
            lmi_check(
                f"F_{MODES[q]}^T P + P F_{MODES[q]} + 2 beta P < 0 (beta={beta:g})",
                Z + Z.T + 2 * beta * P,
                S,
                margin,
            )
        )
        if radius is not None:
            checks.append(
                lmi_check(
                    f"observer pole disk |lambda| < {radius:g}, mode {MODES[q]}",
                    np.block([[-radius * P, Z], [Z.T, -radius * P]]),
                    block_diag(S, S),
                    margin,
                )
            )
    return Certificate(tuple(checks), tuple(eqs))


def design_uio(
    model: SwitchedModel,
    beta: float = DEFAULT_BETA,
    radius: float | None = DEFAULT_RADIUS,
    margin: float = DEFAULT_MARGIN,
) -> UIODesign:
    """Per-mode UIO gains with a common Lyapunov matrix (see the module docstring).

    Raises :class:`RankConditionError` if ``rank(C E) != rank(E)`` and
    :class:`DesignError` if a fixed mode is slower than ``beta`` or outside the
    disk, the LMIs are infeasible, or the recomputed certificate fails.
    """
    import cvxpy as cp

    if not (isinstance(beta, (int, float)) and math.isfinite(beta) and beta >= 0.0):
        raise ParameterError(f"beta must be a finite number >= 0, got {beta!r}")
    if radius is not None and not (math.isfinite(radius) and radius > beta):
        raise ParameterError(f"radius must be None or finite and > beta, got {radius!r}")
    C, B = model.C, model.B
    n, p = C.shape[1], C.shape[0]
    H, T = uio_decoupling(C, model.E)
    TA = [T @ model.A[q] for q in range(2)]
    fixed = tuple(_fixed_modes(TA[q], C) for q in range(2))
    for q, f in enumerate(fixed):
        for z in f:
            if z.real >= -beta or (radius is not None and abs(z) >= radius):
                raise DesignError(
                    f"UIO: F_{MODES[q]} has the eigenvalue {z.real:.4g} fixed by the "
                    f"decoupling (unobservable in (T A, C)), not inside the region "
                    f"(decay beta={beta:g}"
                    + (f", |lambda| < {radius:g}" if radius else "")
                    + "); no gain K1 can move it"
                )
    S = np.diag(OBSERVER_SCALE)
    Si = np.diag(1.0 / np.asarray(OBSERVER_SCALE))
    eps = SOLVE_MARGIN_FACTOR * margin
    Pt = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    W = [cp.Variable((n, p)) for _ in range(2)]
    cons = [Pt >> np.eye(n), Pt << t * np.eye(n)]
    for q in range(2):
        Z = Pt @ (Si @ TA[q] @ S) - W[q] @ (C @ S)
        cons.append(Z + Z.T + 2 * beta * Pt << -eps * np.eye(n))
        if radius is not None:
            cons.append(cp.bmat([[-radius * Pt, Z], [Z.T, -radius * Pt]]) << -eps * np.eye(2 * n))
    what = (
        f"switched UIO LMIs (common P, decay beta={beta:g}"
        + (f", pole disk {radius:g}" if radius is not None else "")
        + ")"
    )
    elapsed = solve_sdp(cp.Problem(cp.Minimize(t), cons), what)
    P = Si @ Pt.value @ Si
    P = 0.5 * (P + P.T)
    K1 = np.array([np.linalg.solve(S @ P, W[q].value) for q in range(2)])
    F = np.array([TA[q] - K1[q] @ C for q in range(2)])
    K2 = np.array([F[q] @ H for q in range(2)])
    cert = verify_uio(model, H, T, F, K1, K2, P, beta, radius, margin)
    if not cert.passed:
        raise DesignError(cert.failure_message("switched UIO"))
    return UIODesign(
        H=H,
        T=T,
        G=T @ B,
        F=F,
        K1=K1,
        K2=K2,
        K=K1 + K2,
        P=P,
        beta=float(beta),
        radius=radius,
        eigs=np.array([np.linalg.eigvals(f) for f in F]),
        fixed_eigs=fixed,
        decay_rate=certified_decay(F, P),
        certificate=cert,
        solve_time=elapsed,
    )


@dataclass(frozen=True, eq=False)
class FeedbackDesign:
    """``u = u_ff - K_q xi (+ z)``, ``xi = (theta - y_d, omega)``; ``K (2,1,2)``, ``X`` common."""

    K: np.ndarray
    X: np.ndarray
    alpha: float
    region: tuple[float, float]
    peak_voltage: float
    decay_rate: float
    closed_loop_eigs: np.ndarray
    certificate: Certificate
    solve_time: float


def _vertices(n: int) -> list[np.ndarray]:
    grid = np.array(np.meshgrid(*[[1.0, -1.0]] * n, indexing="ij")).reshape(n, -1).T
    return [v for v in grid if v[0] > 0]


def verify_feedback(
    model: SwitchedModel, K, X, alpha: float, region, margin: float = DEFAULT_MARGIN
) -> Certificate:
    """Re-check the common-Lyapunov decay LMIs and the box-in-ellipsoid with numpy."""
    K, X = np.asarray(K, dtype=float), np.asarray(X, dtype=float)
    Si = np.diag(1.0 / np.asarray(region, dtype=float))
    checks = [lmi_check("X > 0", -X, Si, margin)]
    for q in range(2):
        Q = (model.A[q] - model.B @ K[q]) @ X
        checks.append(
            lmi_check(
                f"(A_{MODES[q]} - B K_{MODES[q]}) X + X (.)^T + 2 alpha X < 0 (alpha={alpha:g})",
                Q + Q.T + 2 * alpha * X,
                Si,
                margin,
            )
        )
    for v in _vertices(2):
        x = v * np.asarray(region, dtype=float)
        checks.append(
            lmi_check(
                f"state box vertex {np.round(x, 6).tolist()} in ellipsoid",
                -np.block([[np.ones((1, 1)), x[None, :]], [x[:, None], X]]),
                block_diag(1.0, Si),
                margin,
            )
        )
    return Certificate(tuple(checks))


def design_feedback(
    model: SwitchedModel,
    alpha: float = DEFAULT_ALPHA,
    region=DEFAULT_REGION,
    margin: float = DEFAULT_MARGIN,
) -> FeedbackDesign:
    """Per-mode gains ``K_q`` with one ``X`` for both modes (decay ``alpha``), minimising the
    peak ``|K_q xi|`` over an invariant ellipsoid holding the box ``region`` (the LMIs of
    the T-S loop design, :func:`etv_design.pdc_design.design_pdc`, on the two modes)."""
    import cvxpy as cp

    if not (isinstance(alpha, (int, float)) and math.isfinite(alpha) and alpha > 0.0):
        raise ParameterError(f"alpha must be a finite number > 0, got {alpha!r}")
    box = tuple(float(v) for v in np.ravel(region))
    if len(box) != 2 or not all(math.isfinite(v) and v > 0.0 for v in box):
        raise ParameterError(f"region must be two finite values > 0, got {region!r}")
    S = np.diag(box)
    Si = np.diag(1.0 / np.asarray(box))
    eps = SOLVE_MARGIN_FACTOR * margin
    Xs = cp.Variable((2, 2), symmetric=True)
    M = [cp.Variable((1, 2)) for _ in range(2)]
    gamma = cp.Variable(nonneg=True)
    cons = [Xs >> eps * np.eye(2), Xs << ELLIPSOID_CAP * np.eye(2)]
    for q in range(2):
        Z = (Si @ model.A[q] @ S) @ Xs - (Si @ model.B) @ M[q]
        cons.append(Z + Z.T + 2 * alpha * Xs << -eps * np.eye(2))
        cons.append(cp.bmat([[Xs, M[q].T], [M[q], gamma * np.eye(1)]]) >> 0)
    for v in _vertices(2):
        cons.append(cp.bmat([[np.ones((1, 1)), v[None, :]], [v[:, None], Xs]]) >> eps * np.eye(3))
    what = (
        f"switched state-feedback LMIs (common X, decay alpha={alpha:g}, box "
        f"{np.round(box, 6).tolist()})"
    )
    elapsed = solve_sdp(cp.Problem(cp.Minimize(gamma), cons), what)
    X = S @ Xs.value @ S
    X = 0.5 * (X + X.T)
    K = np.array([M[q].value @ S @ np.linalg.inv(X) for q in range(2)])
    cert = verify_feedback(model, K, X, alpha, box, margin)
    if not cert.passed:
        raise DesignError(cert.failure_message("switched state feedback"))
    A_cl = [model.A[q] - model.B @ K[q] for q in range(2)]
    peak = float(max(math.sqrt(max(float((k @ X @ k.T).max()), 0.0)) for k in K))
    return FeedbackDesign(
        K=K,
        X=X,
        alpha=float(alpha),
        region=box,
        peak_voltage=peak,
        decay_rate=certified_decay(A_cl, np.linalg.inv(X)),
        closed_loop_eigs=np.array([np.linalg.eigvals(a) for a in A_cl]),
        certificate=cert,
        solve_time=elapsed,
    )


@dataclass(frozen=True, eq=False)
class SwitchedDesign:
    """Both modes' models, UIO and state feedback."""

    params_name: str
    model: SwitchedModel
    uio: UIODesign
    feedback: FeedbackDesign

    def summary(self) -> str:
        m, o, f = self.model, self.uio, self.feedback
        lines = [
            f"switched-system baseline for {self.params_name}: modes below/above "
            f"theta0 = {m.theta0:g} rad"
        ]
        for q in range(2):
            lines.append(
                f"  {MODES[q]:5}: a21 = {m.a21[q]:.5g} 1/s^2 (fit over "
                f"{m.widths[q]:.4g} rad), eig(A) = {fmt_eigs(np.linalg.eigvals(m.A[q]))}"
            )
        lines.append(
            f"UIO: H = {fmt_matrix(o.H.ravel())}, beta = {o.beta:g} (certified "
            f"{o.decay_rate:.4g}), fixed {fmt_eigs([z for f in o.fixed_eigs for z in f])}"
        )
        for q in range(2):
            lines.append(
                f"  {MODES[q]:5}: K1 = {fmt_matrix(o.K1[q].ravel())}, K = "
                f"{fmt_matrix(o.K[q].ravel())}, eig(F) = {fmt_eigs(o.eigs[q])}"
            )
        box = [round(float(v), 6) for v in f.region]
        lines.append(
            f"feedback: alpha = {f.alpha:g} (certified {f.decay_rate:.4g}), peak "
            f"|K xi| = {f.peak_voltage:.3g} V on the box {box}"
        )
        for q in range(2):
            lines.append(
                f"  {MODES[q]:5}: K = {fmt_matrix(f.K[q].ravel())}, eig = "
                f"{fmt_eigs(f.closed_loop_eigs[q])}"
            )
        return "\n".join(lines)


_CACHE: dict = {}


def design_switched(
    params="dv-e5",
    alpha: float = DEFAULT_ALPHA,
    region=DEFAULT_REGION,
    beta: float = DEFAULT_BETA,
    radius: float | None = DEFAULT_RADIUS,
    D=DEFAULT_D,
) -> SwitchedDesign:
    """Models, UIO and state feedback for ``params`` (a set or its name); cached per
    argument set, since the observer and controller of one process design the same."""
    key = (
        params if isinstance(params, str) else id(params),
        float(alpha),
        tuple(np.ravel(region)),
        float(beta),
        radius,
        tuple(np.ravel(D)),
    )
    if key not in _CACHE:
        model = build_switched_model(params, D=D)
        name = params if isinstance(params, str) else "custom"
        _CACHE[key] = SwitchedDesign(
            name, model, design_uio(model, beta, radius), design_feedback(model, alpha, region)
        )
    return _CACHE[key]
