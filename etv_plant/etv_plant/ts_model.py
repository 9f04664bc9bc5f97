"""Takagi-Sugeno fuzzy model of the reduced throttle model (12), eqs. (13)-(19).

Premise variables ``z = (x1 - x10, x2)``; four rules, one per sign pair
(:data:`RULE_SIGNS`). Two variants:

* ``paper``: the paper's construction, with ``-lam sgn(x1 - x10)`` and
  ``-mu sgn(x2)`` folded into ``A_i`` as ``-lam s1 x1`` and ``-mu s2 x2``. Not
  an exact representation of (12) (see ``docs/DESIGN_LMI.md``).
* ``offset``: one common ``A`` on the deviation ``x - x_eq``,
  ``x_eq = (x10, 0)``, and the sgn terms kept as rule-wise affine offsets
  ``f_i = B phi_i``. With crisp memberships it reproduces (12) exactly, and the
  offsets are matched (in the range of ``B``), so a controller can cancel them.

Every rule reads ``x' = A_i (x - x_eq) + B_i u + f_i + D_i d``, ``y = C_i x``;
the paper variant has ``x_eq = 0`` and ``f_i = 0``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import DesignError, ParameterError
from .parameters import PhysicalParams, ReducedParams

VARIANTS = ("paper", "offset")
MEMBERSHIPS = ("crisp", "smooth")
RULE_SIGNS = ((-1, -1), (1, -1), (-1, 1), (1, 1))
"""``(sgn(x1 - x10), sgn(x2))`` of rules 1..4, as in (13)-(16)."""
DEFAULT_D = (1e3, 1e3)
"""The paper's unknown-input direction ``D_i = 1e3 [1; 1]``."""
C_ANGLE = ((1.0, 0.0),)
"""Only the plate angle is measured."""
DEFAULT_REGION = (math.pi / 2, 30.0)
"""State box ``|x1 - x_ref| <= pi/2 rad`` (a full-range step), ``|x2| <= 30 rad/s``
(about the dv-e5 no-load speed at 12 V, ``12 b / |av| = 28.7 rad/s``; the paper's
80 rad/s cannot be reached). The designs normalise states by it."""


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Membership:
    """Membership functions of the two premises.

    ``crisp``: ``M+(z) = 1`` for ``z > 0``, ``0`` for ``z < 0``, ``1/2`` at 0
    (the rules' signs). ``smooth``: ``M+(z) = (1 + tanh(z / w)) / 2`` with the
    sector widths ``width = (w1 [rad], w2 [rad/s])``. ``M-(z) = M+(-z)``.
    """

    kind: str = "crisp"
    width: tuple[float, float] = (0.01, 1.0)

    def __post_init__(self):
        if self.kind not in MEMBERSHIPS:
            raise ParameterError(
                f"membership must be one of {', '.join(MEMBERSHIPS)}, got {self.kind!r}")
        w = tuple(float(v) for v in np.ravel(self.width))
        if len(w) != 2 or not all(math.isfinite(v) and v > 0.0 for v in w):
            raise ParameterError(
                f"membership width must be two finite values > 0, got {self.width!r}")
        object.__setattr__(self, "width", w)

    def positive(self, z) -> np.ndarray:
        """``M+(z)`` per premise for ``z`` of shape ``(..., 2)``."""
        z = np.asarray(z, dtype=float)
        if z.shape[-1:] != (2,):
            raise ParameterError(f"premise z must have shape (..., 2), got {z.shape}")
        if np.isnan(z).any():
            raise ParameterError("premise z must not be NaN")
        if self.kind == "crisp":
            return 0.5 * (1.0 + np.sign(z))
        return 0.5 * (1.0 + np.tanh(z / np.asarray(self.width)))

    def weights(self, z) -> np.ndarray:
        """Normalised rule weights ``h_i(z)``, shape ``(..., 4)``, eq. (18).

        Each pair ``M+ + M-`` is 1, so the products already sum to one (19).
        """
        p = self.positive(z)
        m = 1.0 - p if self.kind == "crisp" else self.positive(-np.asarray(z, dtype=float))
        sets = {1: p, -1: m}
        return np.stack([sets[s1][..., 0] * sets[s2][..., 1] for s1, s2 in RULE_SIGNS],
                        axis=-1)


@dataclass(frozen=True, eq=False)
class TSModel:
    """Four local models of (13)-(16) and the memberships of (17)-(19).

    Shapes: ``A (4,n,n)``, ``B (4,n,m)``, ``C (4,p,n)``, ``D (4,n,q)``,
    ``f (4,n)``, ``x_eq (n,)``.
    """

    variant: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    f: np.ndarray
    x_eq: np.ndarray
    params: ReducedParams
    membership: Membership = field(default_factory=Membership)

    def __post_init__(self):
        for name in ("A", "B", "C", "D", "f", "x_eq"):
            a = _frozen(getattr(self, name))
            if not np.isfinite(a).all():
                raise ParameterError(f"T-S model {name} must be finite")
            object.__setattr__(self, name, a)
        r, n = self.A.shape[0], self.A.shape[1]
        shapes = {"A": (r, n, n), "B": (r, n, None), "C": (r, None, n),
                  "D": (r, n, None), "f": (r, n), "x_eq": (n,)}
        for name, want in shapes.items():
            got = getattr(self, name).shape
            if len(got) != len(want) or any(w is not None and g != w for g, w in zip(got, want)):
                raise ParameterError(f"T-S model {name} has shape {got}, expected {want}")

    @property
    def rules(self) -> int:
        return self.A.shape[0]

    def premise(self, x) -> np.ndarray:
        """``z = (x1 - x10, x2)`` for states of shape ``(..., 2)``."""
        x = np.asarray(x, dtype=float)
        return np.stack([x[..., 0] - self.params.x10, x[..., 1]], axis=-1)

    def weights(self, x) -> np.ndarray:
        """``h_i(z(x))``, shape ``(..., 4)``."""
        return self.membership.weights(self.premise(x))

    def rhs(self, x, u, d=0.0) -> np.ndarray:
        """Blended right-hand side (17) at one state ``x (n,)``."""
        x = np.asarray(x, dtype=float)
        u = np.atleast_1d(np.asarray(u, dtype=float))
        d = np.broadcast_to(np.asarray(d, dtype=float), (self.D.shape[2],))
        local = (self.A @ (x - self.x_eq) + self.B @ u + self.f + self.D @ d)
        return self.weights(x) @ local


def build_ts_model(params: PhysicalParams | ReducedParams, variant: str = "offset",
                   D=DEFAULT_D, membership: Membership | None = None) -> TSModel:
    """The T-S model of a parameter set; ``D`` is the unknown-input direction (n,) or (n,q)."""
    if variant not in VARIANTS:
        raise ParameterError(f"model variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    p = params.reduced()
    d = np.asarray(D, dtype=float)
    d = d.reshape(2, 1) if d.shape == (2,) else d
    if d.ndim != 2 or d.shape[0] != 2 or d.shape[1] < 1 or not np.isfinite(d).all():
        raise ParameterError(f"D must be a finite vector of length 2 or a (2, q) matrix, got {D!r}")
    A, f = [], []
    for s1, s2 in RULE_SIGNS:
        if variant == "paper":
            A.append([[0.0, 1.0], [p.a21 - p.lam * s1, p.av - p.mu * s2]])
            f.append([0.0, 0.0])
        else:
            A.append([[0.0, 1.0], [p.a21, p.av]])
            f.append([0.0, -p.lam * s1 - p.mu * s2])
    x_eq = [0.0, 0.0] if variant == "paper" else [p.x10, 0.0]
    return TSModel(variant=variant, A=np.array(A), B=np.tile([[0.0], [p.b]], (4, 1, 1)),
                   C=np.tile(C_ANGLE, (4, 1, 1)), D=np.tile(d, (4, 1, 1)), f=np.array(f),
                   x_eq=np.array(x_eq), params=p, membership=membership or Membership())


def reduced_rhs(params: PhysicalParams | ReducedParams, x, u, d=0.0, D=DEFAULT_D) -> np.ndarray:
    """The exact reduced model (12) with its sgn terms, plus ``D d``."""
    p = params.reduced()
    x1, x2 = float(x[0]), float(x[1])
    dd = np.asarray(D, dtype=float).reshape(2, -1) @ np.atleast_1d(np.asarray(d, dtype=float))
    acc = (p.a21 * (x1 - p.x10) - p.lam * np.sign(x1 - p.x10) + p.av * x2
           - p.mu * np.sign(x2) + p.b * float(u))
    return np.array([x2, acc]) + dd


# --- LMI certificates shared by the PDC and NUIO designs --------------------------------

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
    return LmiCheck(name, float(np.linalg.eigvalsh(M).max()),
                    float(np.linalg.eigvalsh(T.T @ M @ T).max()), margin)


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
            return (f"{what} certificate failed: {bad.name} has residual "
                    f"{bad.residual:.3g} > {bad.tol:g}")
        return (f"{what} certificate failed: {bad.name} has largest eigenvalue "
                f"{bad.max_eig_normalised:.3g} (normalised), not <= -{bad.margin:g}")


def certified_decay(A_list, P) -> float:
    """Decay rate of ``sqrt(x^T P x)`` proven for ``x' = A_k x``, every ``k``:
    ``min_k -lambda_max(P^-1/2 (A_k^T P + P A_k) P^-1/2) / 2``."""
    w, Q = np.linalg.eigh(np.asarray(P, dtype=float))
    Pmh = Q @ np.diag(w ** -0.5) @ Q.T
    return float(min(-np.linalg.eigvalsh(Pmh @ (a.T @ P + P @ a) @ Pmh).max() / 2
                     for a in A_list))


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
    return np.array2string(np.asarray(a), precision=5, suppress_small=True,
                           separator=", ").replace("\n", "")


def fmt_eigs(zs) -> str:
    """Eigenvalues as ``-1.5, -2+3j`` (for design summaries)."""
    return ", ".join(f"{z.real:.4g}" + (f"{z.imag:+.3g}j" if abs(z.imag) > 1e-9 else "")
                     for z in zs)
