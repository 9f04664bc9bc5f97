"""Parameter sets of the throttle body, as frozen dataclasses, and their loader.

Two kinds of set exist:

* :class:`PhysicalParams`: a throttle body in SI units referred to the plate
  shaft (gear included). The plant simulates these. ``dv-e5`` is the default.
* :class:`ReducedParams`: the coefficients of the paper's reduced model (12)
  (``a21 ... lambda``). ``paper-table1`` is the paper's Table 1, kept to
  reproduce its LMI design; it is not a usable plant (see ``docs/PLANT.md``).

Files are ROS 2 params files (``/**: ros__parameters: {...}``) so the plant node
can load them with ``--ros-args --params-file``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import MISSING, asdict, dataclass, fields
from pathlib import Path

from etv_core import yaml_load
from etv_core.errors import ParameterError

PARAMS_DIR = Path(__file__).parent / "params"


@dataclass(frozen=True)
class PhysicalParams:
    """Physical throttle body, plate side (gear ratio folded in)."""

    J: float = 0.0021  # plate-side inertia [kg m^2]
    B: float = 0.0088  # viscous damping [N m s/rad]
    Kt: float = 0.383  # torque constant, plate side [N m/A]
    Kv: float = 0.383  # back-EMF constant, plate side [V s/rad]
    R: float = 1.5  # armature resistance [ohm]
    L: float = 1.5e-3  # armature inductance [H]
    m1: float = 0.087  # limp-home spring gain [N m/rad]
    D: float = 0.396  # limp-home spring preload [N m]
    Fs: float = 0.284  # Coulomb friction [N m]
    theta0: float = 0.1  # limp-home angle [rad]
    theta_min: float = -0.05  # lower hard stop [rad]
    theta_max: float = 1.65  # upper hard stop [rad]
    v_supply: float = 12.0  # supply voltage, |u| <= v_supply [V]
    gear_ratio: float = 28.0  # motor/plate speed ratio N (only for motor-side figures)

    def __post_init__(self):
        _check_finite(self)
        for name in ("J", "Kt", "Kv", "R", "L", "v_supply", "gear_ratio"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("B", "m1", "D", "Fs"):
            if getattr(self, name) < 0.0:
                raise ParameterError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.theta_min < self.theta_max:
            raise ParameterError(
                f"theta_min ({self.theta_min}) must be < theta_max ({self.theta_max})"
            )
        if not self.theta_min <= self.theta0 <= self.theta_max:
            raise ParameterError(f"theta0 ({self.theta0}) must lie within [theta_min, theta_max]")

    def reduced(self) -> ReducedParams:
        """Coefficients of the reduced model (12) with L neglected.

        The paper's definitions with plate-side constants (K_g1 K_g2 folded in),
        and ``a21 = -m1/J``: the spring restores towards theta0. The paper's
        ``a21 = +m1 Kg1 Kg2 / J_tot`` has the wrong sign for a restoring spring.
        """
        return ReducedParams(
            a21=-self.m1 / self.J,
            a22=-self.B / self.J,
            a23=self.Kt / self.J,
            a32=-self.Kv,
            a33=-self.R,
            mu=self.Fs / self.J,
            lam=self.D / self.J,
            x10=self.theta0,
            v_supply=self.v_supply,
            theta_min=self.theta_min,
            theta_max=self.theta_max,
        )

    def motor_side(self) -> dict:
        """The paper's motor-side form (8) for the gear ratio N."""
        n = self.gear_ratio
        return {
            "J_tot": self.J / n**2,
            "B_tot": self.B / n**2,
            "Kt": self.Kt / n,
            "Kv": self.Kv / n,
            "m1": self.m1 / n,
            "D": self.D / n,
            "Fs": self.Fs / n,
            "Kg1Kg2": 1.0 / n,
            "R": self.R,
            "L": self.L,
        }


@dataclass(frozen=True)
class ReducedParams:
    """Coefficients of the paper's reduced model (12).

    ``x2' = a21 (x1 - x10) - lam sgn(x1 - x10) + av x2 - mu sgn(x2) + b u``
    with ``av = a22 - a23 a32 / a33`` and ``b = -a23 / a33``.
    """

    a21: float
    a22: float
    a23: float
    a32: float
    a33: float
    mu: float
    lam: float
    x10: float = 0.1
    v_supply: float = 12.0
    theta_min: float = 0.0
    theta_max: float = math.pi / 2

    def __post_init__(self):
        _check_finite(self)
        if self.a33 == 0.0:
            raise ParameterError("a33 must be non-zero (it is -R)")
        if self.mu < 0.0 or self.lam < 0.0:
            raise ParameterError("mu and lam must be >= 0")
        if self.v_supply <= 0.0:
            raise ParameterError(f"v_supply must be > 0, got {self.v_supply!r}")
        if not self.theta_min < self.theta_max:
            raise ParameterError(
                f"theta_min ({self.theta_min}) must be < theta_max ({self.theta_max})"
            )

    @property
    def av(self) -> float:
        """Velocity coefficient of (12): a22 - a23 a32 / a33."""
        return self.a22 - self.a23 * self.a32 / self.a33

    @property
    def b(self) -> float:
        """Input gain of (12): -a23 / a33."""
        return -self.a23 / self.a33

    def reduced(self) -> ReducedParams:
        return self


def _check_finite(obj) -> None:
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f"{f.name} must be a number, got {v!r}")
        if not math.isfinite(v):
            raise ParameterError(f"{f.name} must be finite, got {v!r}")


def available_sets() -> list[str]:
    """Names of the parameter sets shipped with the package."""
    return sorted(p.stem for p in PARAMS_DIR.glob("*.yaml"))


def _params_mapping(doc, source: str) -> dict:
    """The ``ros__parameters`` mapping of a params file (any node key)."""
    if not isinstance(doc, dict) or not doc:
        raise ParameterError(f"{source}: not a ROS params file (expected a mapping)")
    for value in doc.values():
        if isinstance(value, dict) and isinstance(value.get("ros__parameters"), dict):
            return value["ros__parameters"]
    raise ParameterError(f"{source}: no 'ros__parameters' section")


def load_parameter_set(name_or_path: str) -> PhysicalParams | ReducedParams:
    """Load a shipped set by name (``dv-e5``, ``paper-table1``) or a params file by path."""
    path = yaml_load.shipped(name_or_path, PARAMS_DIR, "parameter set", available_sets)
    doc = yaml_load.load_file(path)
    return params_from_mapping(_params_mapping(doc, str(path)), str(path))


def params_from_mapping(values: dict, source: str = "parameters") -> PhysicalParams | ReducedParams:
    """Build the dataclass a mapping describes; unknown keys of other nodes are ignored."""
    kind = values.get("model", "physical")
    cls = {"physical": PhysicalParams, "reduced": ReducedParams}.get(kind)
    if cls is None:
        raise ParameterError(f"{source}: model must be 'physical' or 'reduced', got {kind!r}")
    names = {f.name for f in fields(cls)}
    kwargs = {k: v for k, v in values.items() if k in names}
    missing = sorted(n for n in names if n not in kwargs and _is_required(cls, n))
    if missing:
        raise ParameterError(f"{source}: missing field(s) {', '.join(missing)}")
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None


def _is_required(cls, name: str) -> bool:
    f = next(f for f in fields(cls) if f.name == name)
    return f.default is MISSING


def as_dict(params) -> dict:
    """Plain mapping of a parameter set (for params files and reports)."""
    return asdict(params)


def as_parameter_set(params) -> PhysicalParams | ReducedParams:
    """The one way a set is obtained from what a caller holds: a set is returned as is, a
    name or path (``str`` or ``Path``) is loaded once and cached. ``ParameterError``
    for anything else."""
    if isinstance(params, (PhysicalParams, ReducedParams)):
        return params
    if isinstance(params, (str, Path)):
        return _load_cached(str(params))
    raise ParameterError(f"params must be a parameter set or its name, got {params!r}")


@functools.lru_cache(maxsize=32)
def _load_cached(name_or_path: str) -> PhysicalParams | ReducedParams:
    return load_parameter_set(name_or_path)
