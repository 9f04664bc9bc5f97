"""PDC state-feedback synthesis, Theorem 2: LMIs (26)-(27) with X > 0, M_i = K_i X.

The control law is ``u = -sum_i h_i K_i (x - x_ref)`` (plus, for the ``offset``
model, the feedforward that cancels the matched offsets ``f_i``). On top of the
paper's LMIs the design imposes

* a decay rate: ``(26) + 2 alpha X < 0`` and ``(27) + 4 alpha X < 0``, so
  ``V = x^T X^-1 x`` decays at least as ``exp(-2 alpha t)``;
* a state box ``|x_k| <= region_k`` inside the invariant ellipsoid
  ``x^T X^-1 x <= 1``, itself kept within :data:`ELLIPSOID_CAP`;
* optionally a pole disk ``|lambda| < radius`` (D-stability LMI);

and minimises the peak feedback voltage ``max_i sqrt(K_i X K_i^T)`` over that
ellipsoid, which must not exceed ``u_max``. (27) is imposed only for pairs with
``B_i != B_j``: with equal ``B_i`` it is the sum of (26)_i and (26)_j.

Everything is solved in box-normalised coordinates ``x = S xi``,
``S = diag(region)``, and re-checked with numpy (:func:`verify_pdc`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag

from etv_core.errors import DesignError, ParameterError, PeakVoltageError
from etv_core.ts_model import DEFAULT_REGION, TSModel
from etv_design.lmi import (
    DEFAULT_MARGIN,
    SOLVE_MARGIN_FACTOR,
    Certificate,
    certified_decay,
    lmi_check,
    solve_sdp,
)

DEFAULT_ALPHA = 10.0
"""Default decay rate [1/s]: the fastest round value that keeps dv-e5 within its 12 V
supply over :data:`DEFAULT_REGION` (see docs/DESIGN_LMI.md)."""
ELLIPSOID_CAP = 100.0
"""``X <= ELLIPSOID_CAP S^2``: the invariant ellipsoid stays within 10 boxes per axis.
Without a cap the minimum-peak ellipsoid degenerates into a slab and the SDP is
ill-posed (the optimum is not attained)."""


@dataclass(frozen=True, eq=False)
class PDCDesign:
    """Gains of (21) and what proves them.

    ``K (r,m,n)``: ``u = -sum h_i K_i x``. ``X (n,n)`` is ``X1^-1``.
    ``peak_voltage``: ``max_i sqrt(K_i X K_i^T)``, the largest ``|K_i x|`` on the
    invariant ellipsoid. ``decay_rate``: the rate certified by ``X``.
    ``closed_loop_eigs (r,n)``: eigenvalues of ``A_i - B_i K_i``.
    ``imposed_27``: the pairs ``(i, j)`` (1-based) for which (27) was a constraint.
    """

    K: np.ndarray
    X: np.ndarray
    alpha: float
    region: tuple[float, float]
    u_max: float | None
    radius: float | None
    peak_voltage: float
    decay_rate: float
    closed_loop_eigs: np.ndarray
    imposed_27: tuple[tuple[int, int], ...]
    certificate: Certificate
    solve_time: float


def hold_voltage(model: TSModel) -> float:
    """Largest ``|u|`` that holds the model at rest at any angle in ``[theta_min, theta_max]``."""
    p = model.params
    worst = 0.0
    for i in range(model.rules):
        B = model.B[i]
        for angle in (p.theta_min, p.theta_max):
            drift = model.A[i] @ (np.array([angle, 0.0]) - model.x_eq) + model.f[i]
            u, *_ = np.linalg.lstsq(B, -drift, rcond=None)
            worst = max(worst, float(np.abs(u).max()))
    return worst


def voltage_budget(model: TSModel) -> float:
    """What the supply leaves for feedback once the plate is held: ``v_supply - hold_voltage``."""
    return model.params.v_supply - hold_voltage(model)


def _groups(model: TSModel) -> list[int]:
    """For each rule, the index of the first rule with identical ``(A, B)`` (shared variables)."""
    first = []
    for i in range(model.rules):
        first.append(
            next(
                j
                for j in range(i + 1)
                if np.array_equal(model.A[i], model.A[j]) and np.array_equal(model.B[i], model.B[j])
            )
        )
    return first


def _box_vertices(n: int) -> list[np.ndarray]:
    """Vertices of the unit box up to sign (``v`` and ``-v`` give the same constraint)."""
    grid = np.array(np.meshgrid(*[[1.0, -1.0]] * n, indexing="ij")).reshape(n, -1).T
    return [v for v in grid if v[0] > 0]


def _check_inputs(alpha, region, u_max, radius, margin):
    if not (isinstance(alpha, (int, float)) and math.isfinite(alpha) and alpha >= 0.0):
        raise ParameterError(f"alpha must be a finite number >= 0, got {alpha!r}")
    r = tuple(float(v) for v in np.ravel(region))
    if len(r) != 2 or not all(math.isfinite(v) and v > 0.0 for v in r):
        raise ParameterError(f"region must be two finite values > 0, got {region!r}")
    if u_max not in (None, "auto") and not (
        isinstance(u_max, (int, float)) and math.isfinite(u_max) and u_max > 0.0
    ):
        raise ParameterError(f"u_max must be None, 'auto' or a value > 0, got {u_max!r}")
    if radius is not None and not (
        isinstance(radius, (int, float)) and math.isfinite(radius) and radius > alpha
    ):
        raise ParameterError(f"radius must be None or finite and > alpha, got {radius!r}")
    if not (math.isfinite(margin) and margin > 0.0):
        raise ParameterError(f"margin must be > 0, got {margin!r}")
    return r


def verify_pdc(
    model: TSModel,
    K,
    X,
    alpha: float,
    region=DEFAULT_REGION,
    u_max: float | None = None,
    radius: float | None = None,
    margin: float = DEFAULT_MARGIN,
) -> Certificate:
    """Re-evaluate every inequality of the design with numpy, independently of the solver."""
    K, X = np.asarray(K, dtype=float), np.asarray(X, dtype=float)
    n = X.shape[0]
    Si = np.diag(1.0 / np.asarray(region, dtype=float))
    checks = [lmi_check("X > 0", -X, Si, margin)]
    Q = [model.A[i] @ X - model.B[i] @ K[i] @ X for i in range(model.rules)]
    for i in range(model.rules):
        checks.append(
            lmi_check(
                f"(26) rule {i + 1} with decay alpha={alpha:g}",
                Q[i] + Q[i].T + 2 * alpha * X,
                Si,
                margin,
            )
        )
    for i in range(model.rules):
        for j in range(i + 1, model.rules):
            Qij = (model.A[i] + model.A[j]) @ X - (model.B[i] @ K[j] + model.B[j] @ K[i]) @ X
            checks.append(
                lmi_check(
                    f"(27) rules {i + 1},{j + 1} with decay alpha={alpha:g}",
                    Qij + Qij.T + 4 * alpha * X,
                    Si,
                    margin,
                )
            )
    if radius is not None:
        for i in range(model.rules):
            checks.append(
                lmi_check(
                    f"pole disk |lambda| < {radius:g}, rule {i + 1}",
                    np.block([[-radius * X, Q[i]], [Q[i].T, -radius * X]]),
                    block_diag(Si, Si),
                    margin,
                )
            )
    for v in _box_vertices(n):
        x = v * np.asarray(region, dtype=float)
        checks.append(
            lmi_check(
                f"state box vertex {np.round(x, 4).tolist()} in ellipsoid",
                -np.block([[np.ones((1, 1)), x[None, :]], [x[:, None], X]]),
                block_diag(1.0, Si),
                margin,
            )
        )
    if u_max is not None:
        m = K.shape[1]
        for i in range(model.rules):
            Mi = K[i] @ X
            checks.append(
                lmi_check(
                    f"peak voltage |K_{i + 1} x| <= u_max={u_max:g} V on ellipsoid",
                    -np.block([[X, Mi.T], [Mi, u_max**2 * np.eye(m)]]),
                    block_diag(Si, np.eye(m) / u_max),
                    margin,
                )
            )
    return Certificate(tuple(checks))


def design_pdc(
    model: TSModel,
    alpha: float = DEFAULT_ALPHA,
    region=DEFAULT_REGION,
    u_max: float | str | None = "auto",
    radius: float | None = None,
    margin: float = DEFAULT_MARGIN,
) -> PDCDesign:
    """Solve Theorem 2 with a decay rate and a peak-voltage bound.

    ``u_max``: ``'auto'`` is :func:`voltage_budget` (supply minus hold voltage),
    ``None`` no bound (the peak is still minimised and reported). Raises
    :class:`DesignError` when the LMIs are infeasible, the voltage bound cannot
    be met, or a recomputed certificate fails.
    """
    import cvxpy as cp

    region = _check_inputs(alpha, region, u_max, radius, margin)
    if u_max == "auto":
        budget = voltage_budget(model)
        if budget <= 0.0:
            raise DesignError(
                f"peak-voltage bound: holding the plate in [{model.params.theta_min:g}, "
                f"{model.params.theta_max:g}] rad needs up to {hold_voltage(model):.3g} V, more "
                f"than the {model.params.v_supply:g} V supply, so no feedback budget is left "
                f"(drop the bound with u_max=None, --u-max none)"
            )
        u_max = budget
    n, m = model.A.shape[1], model.B.shape[2]
    S = np.diag(region)
    Si = np.diag(1.0 / np.asarray(region))
    eps = SOLVE_MARGIN_FACTOR * margin
    group = _groups(model)
    Xs = cp.Variable((n, n), symmetric=True)
    Ms = {g: cp.Variable((m, n)) for g in sorted(set(group))}
    gamma = cp.Variable(nonneg=True)
    At = [Si @ model.A[i] @ S for i in range(model.rules)]
    Bt = [Si @ model.B[i] for i in range(model.rules)]

    def he(Z):
        return Z + Z.T

    cons = [Xs >> eps * np.eye(n), Xs << ELLIPSOID_CAP * np.eye(n)]
    for g in Ms:
        cons.append(he(At[g] @ Xs - Bt[g] @ Ms[g]) + 2 * alpha * Xs << -eps * np.eye(n))
        cons.append(cp.bmat([[Xs, Ms[g].T], [Ms[g], gamma * np.eye(m)]]) >> 0)
        if radius is not None:
            Z = At[g] @ Xs - Bt[g] @ Ms[g]
            cons.append(cp.bmat([[-radius * Xs, Z], [Z.T, -radius * Xs]]) << -eps * np.eye(2 * n))
    imposed = []
    for i in range(model.rules):
        for j in range(i + 1, model.rules):
            if not np.array_equal(model.B[i], model.B[j]):
                imposed.append((i + 1, j + 1))
                Mi, Mj = Ms[group[i]], Ms[group[j]]
                cons.append(
                    he((At[i] + At[j]) @ Xs - Bt[i] @ Mj - Bt[j] @ Mi) + 4 * alpha * Xs
                    << -eps * np.eye(n)
                )
    for v in _box_vertices(n):
        cons.append(
            cp.bmat([[np.ones((1, 1)), v[None, :]], [v[:, None], Xs]]) >> eps * np.eye(n + 1)
        )
    what = (
        f"PDC LMIs (26)-(27) with decay rate alpha={alpha:g}"
        + (f", pole disk radius {radius:g}" if radius is not None else "")
        + f" and the state box {np.round(region, 4).tolist()} in an invariant ellipsoid"
        f" within {math.sqrt(ELLIPSOID_CAP):g} boxes"
    )
    elapsed = solve_sdp(cp.Problem(cp.Minimize(gamma), cons), what)
    X = S @ Xs.value @ S
    X = 0.5 * (X + X.T)
    K = np.array([Ms[group[i]].value @ S @ np.linalg.inv(X) for i in range(model.rules)])
    peak = float(max(math.sqrt(max(np.linalg.eigvalsh(k @ X @ k.T).max(), 0.0)) for k in K))
    if isinstance(u_max, (int, float)) and peak > u_max:
        raise PeakVoltageError(
            f"peak-voltage bound: the smallest peak |K x| on an invariant ellipsoid holding "
            f"the state box |x| <= {[round(v, 4) for v in region]} at decay rate "
            f"alpha={alpha:g} is {peak:.3g} V > u_max = {u_max:.3g} V "
            f"(lower alpha, shrink the region or raise u_max)"
        )
    bound = None if u_max is None else float(u_max)  # "auto" was resolved above
    cert = verify_pdc(model, K, X, alpha, region, bound, radius, margin)
    if not cert.passed:
        raise DesignError(cert.failure_message("PDC"))
    A_cl = [model.A[i] - model.B[i] @ K[i] for i in range(model.rules)]
    pairs = [
        0.5 * (model.A[i] + model.A[j] - model.B[i] @ K[j] - model.B[j] @ K[i])
        for i in range(model.rules)
        for j in range(i + 1, model.rules)
    ]
    return PDCDesign(
        K=K,
        X=X,
        alpha=float(alpha),
        region=region,
        u_max=None if u_max is None else float(u_max),
        radius=radius,
        peak_voltage=peak,
        decay_rate=certified_decay(A_cl + pairs, np.linalg.inv(X)),
        closed_loop_eigs=np.array([np.linalg.eigvals(a) for a in A_cl]),
        imposed_27=tuple(imposed),
        certificate=cert,
        solve_time=elapsed,
    )
