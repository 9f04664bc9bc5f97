"""LMI plumbing shared by every design: certificate checks, the SDP solve, formatting.

Every synthesis (PDC, NUIO, switched baseline) solves with Clarabel through
:func:`solve_sdp` and re-checks its result with numpy (:func:`lmi_check`,
:class:`Certificate`), in box-normalised coordinates with :data:`DEFAULT_MARGIN`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from etv_core.errors import DesignError

DEFAULT_MARGIN = 1e-6
"""Certificate margin: every LMI matrix, in box-normalised coordinates, must have
its largest eigenvalue <= -margin."""


SOLVE_MARGIN_FACTOR = 1000.0
"""The solver is asked for ``SOLVE_MARGIN_FACTOR * margin``, so that its tolerances
cannot make a returned point fail the check."""


@dataclass(frozen=True)
class LmiCheck:
    """One inequality ``M < 0``, re-evaluated with numpy after the solve.

    ``max_eig`` is the largest eigenvalue of ``M`` in SI units; ``max_eig_normalised``
    that of ``T^T M T`` (the same inequality in box-normalised coordinates, same
    inertia); the check passes when the latter is ``<= -margin``.
    """

    name: str
    max_eig: float
    max_eig_normalised: float
    margin: float

    @property
    def passed(self) -> bool:
        return bool(self.max_eig_normalised <= -self.margin)


def lmi_check(name: str, M, T, margin: float) -> LmiCheck:
    """Check ``M < 0`` (symmetrised) with the congruence ``T`` used for the margin."""
    M = np.asarray(M, dtype=float)
    M = 0.5 * (M + M.T)
    T = np.asarray(T, dtype=float)
    if not np.isfinite(M).all():
        return LmiCheck(name, math.inf, math.inf, margin)
    return LmiCheck(
        name,
        float(np.linalg.eigvalsh(M).max()),
        float(np.linalg.eigvalsh(T.T @ M @ T).max()),
        margin,
    )


@dataclass(frozen=True)
class EqualityCheck:
    """A structural equality (e.g. ``E C D = -D``): relative residual and its tolerance."""

    name: str
    residual: float
    tol: float = 1e-9

    @property
    def passed(self) -> bool:
        return bool(self.residual <= self.tol)


@dataclass(frozen=True)
class Certificate:
    """Every inequality of a design with its recomputed largest eigenvalue,
    and the equalities the design relies on."""

    checks: tuple[LmiCheck, ...]
    equalities: tuple[EqualityCheck, ...] = ()

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks) and all(e.passed for e in self.equalities)

    @property
    def worst(self) -> LmiCheck:
        """The check closest to (or furthest beyond) violation."""
        return max(self.checks, key=lambda c: c.max_eig_normalised)

    def failures(self) -> list[LmiCheck | EqualityCheck]:
        return [c for c in self.equalities + self.checks if not c.passed]

    def failure_message(self, what: str) -> str:
        """One line naming the first violated relation (for :class:`DesignError`)."""
        bad = self.failures()[0]
        if isinstance(bad, EqualityCheck):
            return (
                f"{what} certificate failed: {bad.name} has residual "
                f"{bad.residual:.3g} > {bad.tol:g}"
            )
        return (
            f"{what} certificate failed: {bad.name} has largest eigenvalue "
            f"{bad.max_eig_normalised:.3g} (normalised), not <= -{bad.margin:g}"
        )


def certified_decay(A_list, P) -> float:
    """Decay rate of ``sqrt(x^T P x)`` proven for ``x' = A_k x``, every ``k``:
    ``min_k -lambda_max(P^-1/2 (A_k^T P + P A_k) P^-1/2) / 2``."""
    w, Q = np.linalg.eigh(np.asarray(P, dtype=float))
    Pmh = Q @ np.diag(w**-0.5) @ Q.T
    return float(min(-np.linalg.eigvalsh(Pmh @ (a.T @ P + P @ a) @ Pmh).max() / 2 for a in A_list))


CLARABEL_SETTINGS = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}


def solve_sdp(problem, what: str) -> float:
    """Solve a cvxpy problem with Clarabel; return the wall time [s].

    Raises :class:`DesignError` when Clarabel reports anything but an optimal
    point. The status is never trusted alone: callers re-check every LMI.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    try:
        problem.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
    except cp.error.SolverError as exc:
        raise DesignError(f"{what}: solver failed ({exc})") from None
    elapsed = time.perf_counter() - t0
    if problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        raise DesignError(f"{what}: infeasible (Clarabel status: {problem.status})")
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise DesignError(f"{what}: no solution (Clarabel status: {problem.status})")
    return elapsed


def fmt_matrix(a) -> str:
    """A matrix on one line, 5 significant digits (for design summaries)."""
    return np.array2string(np.asarray(a), precision=5, suppress_small=True, separator=", ").replace(
        "\n", ""
    )


def fmt_eigs(zs) -> str:
    """Eigenvalues as ``-1.5, -2+3j`` (for design summaries)."""
    return ", ".join(
        f"{z.real:.4g}" + (f"{z.imag:+.3g}j" if abs(z.imag) > 1e-9 else "") for z in zs
    )
