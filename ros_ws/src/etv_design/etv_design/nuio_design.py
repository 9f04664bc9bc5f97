"""NUIO synthesis, Theorems 3 and 4: E from (39), N_i, G_i, L_i, K_i from (31)-(32),
and a common X2 from (33)/(34), with a decay rate and a pole disk.

The observer (29), extended with the model's affine offsets, is
``v' = sum h_i (N_i v + G_i u + L_i y + F_i)``, ``x_hat = v - E y``, with
``F_i = (I + E C)(f_i - A_i x_eq)``; its error obeys ``e' = sum h_i N_i e`` and
does not see ``d``. ``N_i = (I + E C) A_i - K_i C`` keeps the invariant zeros of
``(A_i, D_i, C_i)`` whatever ``K_i``: they are reported as ``fixed_eigs`` and
checked before any solve.

LMI (34) is solved in box-normalised coordinates (``X2~ = S X2 S``) for
``X2`` and ``Kbar_i = X2 K_i`` (and ``Ybar = X2 Y`` when ``E`` has a free part),
with ``(33) + 2 beta X2 < 0`` and ``[[-r X2, X2 N_i], [N_i^T X2, -r X2]] < 0``
(eigenvalues in ``|lambda| < r``, so the observer can be discretised), while
minimising the condition number of ``X2~``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag, expm

from etv_core.errors import DesignError, ParameterError, RankConditionError
from etv_core.ts_model import DEFAULT_REGION, TSModel
from etv_design.lmi import (
    DEFAULT_MARGIN,
    SOLVE_MARGIN_FACTOR,
    Certificate,
    EqualityCheck,
    certified_decay,
    lmi_check,
    solve_sdp,
)

DEFAULT_RADIUS = 200.0
"""Pole disk radius [rad/s]: ``1 / (5 dt)`` at the 1 kHz loop."""
BETA_FRACTION = 0.9
"""Default decay rate: this fraction of the slowest fixed eigenvalue's rate."""
RANK_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class NUIODesign:
    """Gains of the observer (29) and what proves them.

    Shapes: ``E (n,p)``, ``N (r,n,n)``, ``G (r,n,m)``, ``L (r,n,p)``, ``K (r,n,p)``,
    ``F (r,n)``, ``X2 (n,n)``, ``Y (n,p)``, ``eigs (r,n)`` (complex).
    ``fixed_eigs[i]``: eigenvalues of ``N_i`` no gain can move.
    ``decay_rate``: the rate of ``sqrt(e^T X2 e)`` certified by ``X2``.
    """

    E: np.ndarray
    N: np.ndarray
    G: np.ndarray
    L: np.ndarray
    K: np.ndarray
    F: np.ndarray
    X2: np.ndarray
    Y: np.ndarray
    beta: float
    radius: float | None
    eigs: np.ndarray
    fixed_eigs: tuple[tuple[complex, ...], ...]
    decay_rate: float
    certificate: Certificate
    solve_time: float


@dataclass(frozen=True, eq=False)
class DiscreteNUIO:
    """Exact (zero-order hold) discretisation of every observer rule at ``dt``.

    ``v[k+1] = sum h_i (Phi_i v[k] + Gu_i u[k] + Gy_i y[k] + Gf_i)``,
    ``x_hat[k] = v[k] - E y[k]``.
    """

    dt: float
    E: np.ndarray
    Phi: np.ndarray
    Gu: np.ndarray
    Gy: np.ndarray
    Gf: np.ndarray


def _common(stack: np.ndarray, name: str) -> np.ndarray:
    if not all(np.array_equal(stack[0], s) for s in stack):
        raise ParameterError(f"the NUIO of (38)-(39) needs a common {name} for all rules")
    return stack[0]


def decoupling(C, D) -> tuple[np.ndarray, np.ndarray]:
    """``U, V`` of (39): every solution of ``E C D = -D`` is ``E = U + Y V``.

    Raises :class:`RankConditionError` when ``rank(C D) < rank(D)``.
    """
    C, D = np.asarray(C, dtype=float), np.asarray(D, dtype=float)
    n, p = D.shape[0], C.shape[0]
    u, s, _ = np.linalg.svd(D, full_matrices=False)
    r = int((s > RANK_RTOL * max(s.max(initial=0.0), 1.0)).sum())
    if r == 0:
        return np.zeros((n, p)), np.eye(p)
    DT1 = u[:, :r] * s[:r]  # D T_D = (D_T1 0), full column rank
    CD = C @ DT1
    rank_cd = int(np.linalg.matrix_rank(CD, tol=RANK_RTOL * np.abs(DT1).max()))
    if rank_cd < r:
        raise RankConditionError(
            f"NUIO: rank(C D) = {rank_cd} < rank(D) = {r} for C = {C.tolist()} and "
            f"D = {np.round(D, 6).tolist()}: the unknown input does not reach the measured "
            f"output, so E C D = -D (32) has no solution (appendix B assumption); no unknown "
            f"input observer exists (measure more outputs or use another D)"
        )
    CDp = np.linalg.solve(CD.T @ CD, CD.T)  # (C D_T1)^+
    return -DT1 @ CDp, np.eye(p) - CD @ CDp


def fixed_modes(P, Cobs, tol: float = 1e-8) -> tuple[complex, ...]:
    """Eigenvalues of ``P - K Cobs`` that no ``K`` can move (PBH test)."""
    P, Cobs = np.asarray(P, dtype=float), np.asarray(Cobs, dtype=float)
    n = P.shape[0]
    scale = max(1.0, np.abs(P).max(), np.abs(Cobs).max())
    out = []
    for lam in np.linalg.eigvals(P):
        pbh = np.vstack([lam * np.eye(n) - P, Cobs])
        if np.linalg.svd(pbh, compute_uv=False)[-1] <= tol * scale:
            out.append(complex(lam))
    return tuple(out)


def _check_inputs(beta, radius, region, margin):
    if beta is not None and not (
        isinstance(beta, (int, float)) and math.isfinite(beta) and beta >= 0.0
    ):
        raise ParameterError(f"beta must be None or a finite number >= 0, got {beta!r}")
    if radius is not None and not (
        isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0.0
    ):
        raise ParameterError(f"radius must be None or a finite value > 0, got {radius!r}")
    r = tuple(float(v) for v in np.ravel(region))
    if len(r) != 2 or not all(math.isfinite(v) and v > 0.0 for v in r):
        raise ParameterError(f"region must be two finite values > 0, got {region!r}")
    if not (math.isfinite(margin) and margin > 0.0):
        raise ParameterError(f"margin must be > 0, got {margin!r}")
    return r


def _where(i: int, z: complex) -> str:
    return (
        f"N_{i + 1} has the eigenvalue {z.real:.4g}"
        + (f"{z.imag:+.4g}j" if abs(z.imag) > 0 else "")
        + f" fixed by the structure (invariant zero of (A_{i + 1}, D, C))"
    )


def _projected(model: TSModel):
    """``(U, V, has_y, P_i, W_i)``: the decoupling of ``d`` and, per rule, ``(I + U C) A_i``
    and ``V C A_i``."""
    C, D = _common(model.C, "C"), _common(model.D, "D")
    n = C.shape[1]
    U, V = decoupling(C, D)
    has_y = bool(np.abs(V).max() > RANK_RTOL)
    P = [(np.eye(n) + U @ C) @ A for A in model.A]
    W = [V @ C @ A for A in model.A]
    return U, V, has_y, P, W


def fixed_eigs(model: TSModel) -> tuple[tuple[complex, ...], ...]:
    """Per rule, the eigenvalues of ``N_i`` that no observer gain moves (the invariant
    zeros of ``(A_i, D, C)``): a decay rate ``beta`` must stay below their rates."""
    _, _, has_y, P, W = _projected(model)
    return _fixed(_common(model.C, "C"), has_y, P, W)


def _fixed(C, has_y: bool, P, W) -> tuple[tuple[complex, ...], ...]:
    return tuple(fixed_modes(p, np.vstack([C, w]) if has_y else C) for p, w in zip(P, W))


def default_beta(fixed, radius: float | None = DEFAULT_RADIUS) -> float:
    """The decay rate ``beta=None`` takes for the fixed eigenvalues ``fixed``
    (:func:`fixed_eigs`): :data:`BETA_FRACTION` of the slowest one's rate (a quarter of
    ``radius`` when none is fixed)."""
    rates = [-z.real for f in fixed for z in f]
    if rates:
        return BETA_FRACTION * min(rates)
    return 0.25 * radius if radius is not None else 0.0


def verify_nuio(
    model: TSModel,
    E,
    N,
    K,
    X2,
    beta: float,
    radius: float | None = None,
    region=DEFAULT_REGION,
    margin: float = DEFAULT_MARGIN,
) -> Certificate:
    """Re-evaluate (32), (33) with decay and the pole disk with numpy."""
    E, N, K, X2 = (np.asarray(a, dtype=float) for a in (E, N, K, X2))
    n = X2.shape[0]
    S = np.diag(np.asarray(region, dtype=float))
    C, D = model.C[0], model.D[0]
    IEC = np.eye(n) + E @ C
    dnorm = max(np.abs(D).max(), 1e-300)
    eqs = [EqualityCheck("(32) E C D = -D", float(np.abs(E @ C @ D + D).max() / dnorm))]
    for i in range(model.rules):
        Ni = IEC @ model.A[i] - K[i] @ C
        eqs.append(
            EqualityCheck(
                f"(32) N_{i + 1} = (I + E C) A_{i + 1} - K_{i + 1} C",
                float(np.abs(N[i] - Ni).max() / max(np.abs(Ni).max(), 1.0)),
            )
        )
    checks = [lmi_check("X2 > 0", -X2, S, margin)]
    for i in range(model.rules):
        Z = X2 @ N[i]
        checks.append(
            lmi_check(
                f"(33) rule {i + 1} with decay beta={beta:g}", Z + Z.T + 2 * beta * X2, S, margin
            )
        )
        if radius is not None:
            checks.append(
                lmi_check(
                    f"observer pole disk |lambda| < {radius:g}, rule {i + 1}",
                    np.block([[-radius * X2, Z], [Z.T, -radius * X2]]),
                    block_diag(S, S),
                    margin,
                )
            )
    return Certificate(tuple(checks), tuple(eqs))


def design_nuio(
    model: TSModel,
    beta: float | None = None,
    radius: float | None = DEFAULT_RADIUS,
    region=DEFAULT_REGION,
    margin: float = DEFAULT_MARGIN,
) -> NUIODesign:
    """Solve Theorems 3-4 for ``model`` (common ``C`` and ``D``).

    ``beta=None`` takes :data:`BETA_FRACTION` of the slowest fixed eigenvalue's
    rate. Raises :class:`RankConditionError` if ``rank(C D) < rank(D)``, and
    :class:`DesignError` if a fixed eigenvalue violates the decay rate or the
    disk, the LMIs are infeasible, or a recomputed certificate fails.
    """
    import cvxpy as cp

    region = _check_inputs(beta, radius, region, margin)
    C = _common(model.C, "C")
    n, p = C.shape[1], C.shape[0]
    U, V, has_y, P, W = _projected(model)
    fixed = _fixed(C, has_y, P, W)
    for i, f in enumerate(fixed):
        for z in f:
            if z.real >= 0.0:
                raise DesignError(
                    f"NUIO (33): {_where(i, z)} is unstable, so no X2 > 0 "
                    f"satisfies (33) whatever the observer gain"
                )
    if beta is None:
        beta = default_beta(fixed, radius)
    for i, f in enumerate(fixed):
        for z in f:
            where = _where(i, z)
            if z.real >= -beta:
                raise DesignError(
                    f"NUIO (33): {where}, not faster than the decay rate "
                    f"beta={beta:g}; no observer gain can move it"
                )
            if radius is not None and abs(z) >= radius:
                raise DesignError(
                    f"NUIO pole disk: {where}, outside |lambda| < {radius:g}; "
                    f"use a larger radius (or none)"
                )
    S = np.diag(region)
    Si = np.diag(1.0 / np.asarray(region))
    eps = SOLVE_MARGIN_FACTOR * margin
    group = [
        next(j for j in range(i + 1) if np.array_equal(model.A[i], model.A[j]))
        for i in range(model.rules)
    ]
    Xt = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    Kb = {g: cp.Variable((n, p)) for g in sorted(set(group))}
    Yb = cp.Variable((n, p)) if has_y else None
    cons = [Xt >> np.eye(n), Xt << t * np.eye(n)]
    for g in Kb:
        Z = Xt @ (Si @ P[g] @ S) - Kb[g] @ (C @ S)
        if has_y:
            Z = Z + Yb @ (W[g] @ S)
        cons.append(Z + Z.T + 2 * beta * Xt << -eps * np.eye(n))
        if radius is not None:
            cons.append(cp.bmat([[-radius * Xt, Z], [Z.T, -radius * Xt]]) << -eps * np.eye(2 * n))
    what = f"NUIO LMIs (34) with decay rate beta={beta:g}" + (
        f" and pole disk radius {radius:g}" if radius is not None else ""
    )
    elapsed = solve_sdp(cp.Problem(cp.Minimize(t), cons), what)
    X2 = Si @ Xt.value @ Si
    X2 = 0.5 * (X2 + X2.T)
    SX2 = S @ X2
    Y = np.linalg.solve(SX2, Yb.value) if Yb is not None else np.zeros((n, p))
    E = U + Y @ V
    IEC = np.eye(n) + E @ C
    K = np.array([np.linalg.solve(SX2, Kb[group[i]].value) for i in range(model.rules)])
    N = np.array([IEC @ model.A[i] - K[i] @ C for i in range(model.rules)])
    cert = verify_nuio(model, E, N, K, X2, beta, radius, region, margin)
    if not cert.passed:
        raise DesignError(cert.failure_message("NUIO"))
    return NUIODesign(
        E=E,
        N=N,
        G=np.array([IEC @ model.B[i] for i in range(model.rules)]),
        L=np.array([K[i] - N[i] @ E for i in range(model.rules)]),
        K=K,
        F=np.array([IEC @ (model.f[i] - model.A[i] @ model.x_eq) for i in range(model.rules)]),
        X2=X2,
        Y=Y,
        beta=float(beta),
        radius=radius,
        eigs=np.array([np.linalg.eigvals(Ni) for Ni in N]),
        fixed_eigs=fixed,
        decay_rate=certified_decay(N, X2),
        certificate=cert,
        solve_time=elapsed,
    )


def discretize(nuio: NUIODesign, dt: float) -> DiscreteNUIO:
    """Exact per-rule discretisation with ``u``, ``y`` held over ``dt`` (matrix exponential)."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0):
        raise ParameterError(f"dt must be a finite value > 0, got {dt!r}")
    r, n, m = nuio.G.shape
    p = nuio.L.shape[2]
    Phi, Gu, Gy, Gf = [], [], [], []
    for i in range(r):
        inputs = np.hstack([nuio.G[i], nuio.L[i], nuio.F[i][:, None]])
        aug = np.zeros((n + m + p + 1, n + m + p + 1))
        aug[:n, :n], aug[:n, n:] = nuio.N[i], inputs
        ex = expm(aug * dt)
        Phi.append(ex[:n, :n])
        Gu.append(ex[:n, n : n + m])
        Gy.append(ex[:n, n + m : n + m + p])
        Gf.append(ex[:n, -1])
    return DiscreteNUIO(
        dt=float(dt), E=nuio.E, Phi=np.array(Phi), Gu=np.array(Gu), Gy=np.array(Gy), Gf=np.array(Gf)
    )
