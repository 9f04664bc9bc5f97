"""The paper's published gains K_TS,1..4, X1 (35) and X2 (36), evaluated on its own model.

Everything here uses the ``paper`` T-S variant of the ``paper-table1`` set (the
model the numbers were published for) and the paper's sign convention
``u = -sum h_i K_TS,i x`` of (20)-(21); the opposite sign is reported too, so
the findings do not hang on the convention. Findings: ``docs/DESIGN_LMI.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, ReducedParams, as_parameter_set
from etv_core.ts_model import TSModel, build_ts_model
from etv_design.lmi import DEFAULT_MARGIN, LmiCheck, lmi_check

PAPER_K = np.array(
    [[[0.7505, 0.5061]], [[0.7505, -0.5716]], [[-1.6091, 0.5061]], [[-0.5050, -0.2716]]]
)
"""K_TS,1..4 as published (section 4), shape (4, 1, 2)."""
PAPER_X1 = np.array([[32.7434, -8.9104], [-8.9104, 32.7434]])
"""X1 of (35), the Lyapunov matrix of Theorem 2."""
PAPER_X2 = np.array([[0.8820, 0.0], [0.0, 0.0002]])
"""X2 of (36), the Lyapunov matrix of Theorems 3-4."""


@dataclass(frozen=True, eq=False)
class PaperEvaluation:
    """The paper's numbers on its own model.

    ``closed_loop_eigs[i]``: eigenvalues of ``A_i - B_i K_i`` (``_plus``: ``A_i + B_i K_i``).
    ``k1_limit[i]``: ``A_i[1,0] / b``; ``A_i - B K_i`` is Hurwitz only if
    ``b k1 > A_i[1,0]``. ``lmi24``: ``Q_ii^T X1 + X1 Q_ii`` (24); ``lmi25``: (25)
    for ``i < j``; ``lmi26_x1``: (26) reading (35) as the LMI variable ``X``.
    ``lmi33_best[i]``: the smallest ``lambda_max(N_i^T X2 + X2 N_i)`` any observer
    gain ``K_i`` can give with the paper's ``X2`` and the forced ``E``, reached by
    ``observer_K[i]`` (``N_i`` eigenvalues in ``observer_eigs``).
    """

    model: TSModel
    closed_loop_eigs: np.ndarray
    closed_loop_eigs_plus: np.ndarray
    k1_limit: np.ndarray
    x1_eigs: np.ndarray
    lmi24: tuple[LmiCheck, ...]
    lmi25: tuple[LmiCheck, ...]
    lmi26_x1: tuple[LmiCheck, ...]
    x2_eigs: np.ndarray
    E: np.ndarray
    lmi33_best: np.ndarray
    observer_K: np.ndarray
    observer_eigs: np.ndarray

    @property
    def stabilising(self) -> tuple[bool, ...]:
        """Does ``K_i`` make ``A_i - B_i K_i`` Hurwitz?"""
        return tuple(bool(e.real.max() < 0) for e in self.closed_loop_eigs)

    @property
    def stabilising_plus(self) -> tuple[bool, ...]:
        return tuple(bool(e.real.max() < 0) for e in self.closed_loop_eigs_plus)


def _best_observer_gain(P: np.ndarray, X2: np.ndarray) -> np.ndarray:
    """``K`` minimising ``lambda_max(N^T X2 + X2 N)``, ``N = P - K [1 0]``.

    With ``Kbar = X2 K`` the matrix is ``H - [[2 kb1, kb2], [kb2, 0]]``,
    ``H = P^T X2 + X2 P``; its (2,2) entry ``H22`` is out of reach of ``K``, so
    ``lambda_max >= H22``, and ``kb2 = H12``, ``kb1 = (H11 - H22) / 2`` give
    ``diag(H22, H22)``: the bound is reached.
    """
    H = P.T @ X2 + X2 @ P
    kbar = np.array([[(H[0, 0] - H[1, 1]) / 2], [H[0, 1]]])
    return np.linalg.solve(X2, kbar)


def evaluate_paper_numbers(
    params: PhysicalParams | ReducedParams | None = None, margin: float = DEFAULT_MARGIN
) -> PaperEvaluation:
    """Closed-loop eigenvalues and LMI eigenvalues of the published numbers."""
    model = build_ts_model(params or as_parameter_set("paper-table1"), "paper")
    C = model.C[0]
    if not np.array_equal(C, [[1.0, 0.0]]):
        raise ParameterError("the paper's numbers are for C = [1 0]")
    A, B, K = model.A, model.B, PAPER_K
    r = model.rules
    Q = [A[i] - B[i] @ K[i] for i in range(r)]
    I2 = np.eye(2)
    lmi24 = tuple(
        lmi_check(f"(24) rule {i + 1}", Q[i].T @ PAPER_X1 + PAPER_X1 @ Q[i], I2, margin)
        for i in range(r)
    )
    lmi25 = []
    for i in range(r):
        for j in range(i + 1, r):
            Qij = 0.5 * (A[i] - B[i] @ K[j] + A[j] - B[j] @ K[i])
            lmi25.append(
                lmi_check(
                    f"(25) rules {i + 1},{j + 1}", Qij.T @ PAPER_X1 + PAPER_X1 @ Qij, I2, margin
                )
            )
    lmi26 = tuple(
        lmi_check(
            f"(26) rule {i + 1} with X = X1 (35)", Q[i] @ PAPER_X1 + PAPER_X1 @ Q[i].T, I2, margin
        )
        for i in range(r)
    )
    D = model.D[0]
    U = -D @ np.linalg.pinv(C @ D)  # (39): E C D = -D has this one solution for p = q = 1
    P = [(I2 + U @ C) @ A[i] for i in range(r)]
    Kobs = np.array([_best_observer_gain(P[i], PAPER_X2) for i in range(r)])
    N = [P[i] - Kobs[i] @ C for i in range(r)]
    best = np.array([np.linalg.eigvalsh(Ni.T @ PAPER_X2 + PAPER_X2 @ Ni).max() for Ni in N])
    return PaperEvaluation(
        model=model,
        closed_loop_eigs=np.array([np.linalg.eigvals(q) for q in Q]),
        closed_loop_eigs_plus=np.array([np.linalg.eigvals(A[i] + B[i] @ K[i]) for i in range(r)]),
        k1_limit=np.array([A[i][1, 0] / B[i][1, 0] for i in range(r)]),
        x1_eigs=np.linalg.eigvalsh(PAPER_X1),
        lmi24=lmi24,
        lmi25=tuple(lmi25),
        lmi26_x1=lmi26,
        x2_eigs=np.linalg.eigvalsh(PAPER_X2),
        E=U,
        lmi33_best=best,
        observer_K=Kobs,
        observer_eigs=np.array([np.linalg.eigvals(Ni) for Ni in N]),
    )


def report(ev: PaperEvaluation) -> str:
    """Human-readable summary of :func:`evaluate_paper_numbers`."""
    lines = ["The paper's gains on its own model (paper-table1, paper variant), u = -K x:"]
    for i in range(ev.model.rules):
        eig = ", ".join(
            f"{z.real:.4g}" + (f"{z.imag:+.4g}j" if abs(z.imag) > 1e-12 else "")
            for z in ev.closed_loop_eigs[i]
        )
        lines.append(
            f"  rule {i + 1}: K = {PAPER_K[i, 0].tolist()}, eig(A - B K) = [{eig}], "
            f"{'stable' if ev.stabilising[i] else 'UNSTABLE'} "
            f"(needs b k1 > {ev.model.A[i][1, 0]:.5g}, i.e. k1 "
            f"{'<' if ev.model.B[i][1, 0] < 0 else '>'} {ev.k1_limit[i]:.4g}); "
            f"with u = +K x: {'stable' if ev.stabilising_plus[i] else 'UNSTABLE'}"
        )
    lines.append(f"  X1 (35) eigenvalues {np.round(ev.x1_eigs, 4).tolist()}")
    for c in ev.lmi24 + ev.lmi25 + ev.lmi26_x1:
        lines.append(f"  {c.name}: max eig {c.max_eig:.5g} ({'holds' if c.passed else 'VIOLATED'})")
    lines.append(
        f"  X2 (36) eigenvalues {ev.x2_eigs.tolist()}; E forced to {ev.E.ravel().tolist()}"
    )
    for i in range(ev.model.rules):
        lines.append(
            f"  (33) rule {i + 1}: best max eig over all observer gains "
            f"{ev.lmi33_best[i]:.5g} with K = {np.round(ev.observer_K[i].ravel(), 5).tolist()}, "
            f"eig(N) = {np.round(ev.observer_eigs[i].real, 4).tolist()}"
        )
    return "\n".join(lines)
