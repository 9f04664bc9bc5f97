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
from dataclasses import dataclass, field

import numpy as np

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, ReducedParams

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


def sgn(v: float) -> float:
    """The model's sign function on a float (0 at 0), for the scalar cores."""
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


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
                f"membership must be one of {', '.join(MEMBERSHIPS)}, got {self.kind!r}"
            )
        w = tuple(float(v) for v in np.ravel(self.width))
        if len(w) != 2 or not all(math.isfinite(v) and v > 0.0 for v in w):
            raise ParameterError(
                f"membership width must be two finite values > 0, got {self.width!r}"
            )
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
        return np.stack([sets[s1][..., 0] * sets[s2][..., 1] for s1, s2 in RULE_SIGNS], axis=-1)

    def weights2(self, z1: float, z2: float) -> tuple[float, float, float, float]:
        """:meth:`weights` of one premise pair, in plain floats (the 1 kHz cores: no
        numpy on two numbers). Crisp weights are the same bits as :meth:`weights`."""
        if z1 != z1 or z2 != z2:
            raise ParameterError("premise z must not be NaN")
        if self.kind == "crisp":
            p1 = 1.0 if z1 > 0.0 else (0.0 if z1 < 0.0 else 0.5)
            p2 = 1.0 if z2 > 0.0 else (0.0 if z2 < 0.0 else 0.5)
            m1, m2 = 1.0 - p1, 1.0 - p2
        else:
            t1, t2 = math.tanh(z1 / self.width[0]), math.tanh(z2 / self.width[1])
            p1, p2 = 0.5 * (1.0 + t1), 0.5 * (1.0 + t2)
            m1, m2 = 0.5 * (1.0 - t1), 0.5 * (1.0 - t2)
        return (m1 * m2, p1 * m2, m1 * p2, p1 * p2)  # RULE_SIGNS order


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
        shapes = {
            "A": (r, n, n),
            "B": (r, n, None),
            "C": (r, None, n),
            "D": (r, n, None),
            "f": (r, n),
            "x_eq": (n,),
        }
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
        local = self.A @ (x - self.x_eq) + self.B @ u + self.f + self.D @ d
        return self.weights(x) @ local


def build_ts_model(
    params: PhysicalParams | ReducedParams,
    variant: str = "offset",
    D=DEFAULT_D,
    membership: Membership | None = None,
) -> TSModel:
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
    return TSModel(
        variant=variant,
        A=np.array(A),
        B=np.tile([[0.0], [p.b]], (4, 1, 1)),
        C=np.tile(C_ANGLE, (4, 1, 1)),
        D=np.tile(d, (4, 1, 1)),
        f=np.array(f),
        x_eq=np.array(x_eq),
        params=p,
        membership=membership or Membership(),
    )


def reduced_rhs(params: PhysicalParams | ReducedParams, x, u, d=0.0, D=DEFAULT_D) -> np.ndarray:
    """The exact reduced model (12) with its sgn terms, plus ``D d``."""
    p = params.reduced()
    x1, x2 = float(x[0]), float(x[1])
    dd = np.asarray(D, dtype=float).reshape(2, -1) @ np.atleast_1d(np.asarray(d, dtype=float))
    acc = (
        p.a21 * (x1 - p.x10)
        - p.lam * np.sign(x1 - p.x10)
        + p.av * x2
        - p.mu * np.sign(x2)
        + p.b * float(u)
    )
    return np.array([x2, acc]) + dd
