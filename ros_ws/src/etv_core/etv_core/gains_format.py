"""The gains file: what the controller and observer nodes load (:class:`Gains`).

:func:`save_gains` writes a ROS 2 params file (``/**: ros__parameters: {model:
{...}, pdc: {...}, nuio: {...}}``, matrices flattened row-major beside their
shapes) that both nodes load with ``--ros-args --params-file``; :func:`load_gains`
reads it back, :func:`gains_from_mapping` reads the same fields from a node's
parameters. The synthesis that produces them is :mod:`etv_design.synthesis`.
"""

from __future__ import annotations

import array
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from etv_core import yaml_load
from etv_core.errors import ParameterError
from etv_core.parameters import ReducedParams, as_parameter_set
from etv_core.ts_model import MEMBERSHIPS, VARIANTS, Membership, build_ts_model

FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class Gains:
    """Everything the controller and observer nodes need, as loaded from a gains file.

    Model (``x' = A_i (x - x_eq) + B_i u + f_i + D d``, ``y = C x``): ``A (r,n,n)``,
    ``B (r,n,m)``, ``C (p,n)``, ``offsets (r,n)`` (``f_i``), ``x_eq (n,)``.
    Controller ``u = -sum h_i K_i (x - x_ref)`` (+ offset feedforward): ``K (r,m,n)``.
    Observer ``v' = sum h_i (N_i v + G_i u + L_i y + F_i)``, ``x_hat = v - E y``:
    ``E (n,p)``, ``N (r,n,n)``, ``G (r,n,m)``, ``L (r,n,p)``, ``F (r,n)``.
    """

    variant: str
    params: str
    membership: str
    membership_width: tuple[float, float]
    x_eq: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    offsets: np.ndarray
    K: np.ndarray
    alpha: float
    peak_voltage: float
    pdc_max_lmi_eig: float
    E: np.ndarray
    N: np.ndarray
    G: np.ndarray
    L: np.ndarray
    F: np.ndarray
    beta: float
    nuio_max_lmi_eig: float
    u_max: float | None = None
    radius: float | None = None

    @property
    def rules(self) -> int:
        return self.A.shape[0]

    def membership_functions(self) -> Membership:
        return Membership(self.membership, self.membership_width)

    def reduced_params(self) -> ReducedParams:
        """The reduced coefficients of the parameter set the gains were designed for."""
        return as_parameter_set(self.params).reduced()


_MATRICES = {  # field -> (section, key, shape from (r, n, m, p))
    "x_eq": ("model", "x_eq", lambda r, n, m, p: (n,)),
    "A": ("model", "A", lambda r, n, m, p: (r, n, n)),
    "B": ("model", "B", lambda r, n, m, p: (r, n, m)),
    "C": ("model", "C", lambda r, n, m, p: (p, n)),
    "offsets": ("model", "offsets", lambda r, n, m, p: (r, n)),
    "K": ("pdc", "K", lambda r, n, m, p: (r, m, n)),
    "E": ("nuio", "E", lambda r, n, m, p: (n, p)),
    "N": ("nuio", "N", lambda r, n, m, p: (r, n, n)),
    "G": ("nuio", "G", lambda r, n, m, p: (r, n, m)),
    "L": ("nuio", "L", lambda r, n, m, p: (r, n, p)),
    "F": ("nuio", "F", lambda r, n, m, p: (r, n)),
}


_SCALARS = {
    "alpha": ("pdc", "alpha"),
    "peak_voltage": ("pdc", "peak_voltage"),
    "pdc_max_lmi_eig": ("pdc", "max_lmi_eig"),
    "beta": ("nuio", "beta"),
    "nuio_max_lmi_eig": ("nuio", "max_lmi_eig"),
}


_OPTIONAL = {"u_max": ("pdc", "u_max"), "radius": ("nuio", "radius")}
_MODEL_FIELDS = (
    "format",
    "variant",
    "params",
    "membership",
    "membership_width",
    "rules",
    "states",
    "inputs",
    "outputs",
)


def parameter_names() -> list[str]:
    """Every dotted parameter name a gains file sets (``model.format``, ``pdc.K``, ...)."""
    names = [f"model.{k}" for k in _MODEL_FIELDS]
    for sec, key, _ in _MATRICES.values():
        names += [f"{sec}.{key}", f"{sec}.{key}_shape"]
    names += [f"{sec}.{key}" for sec, key in (*_SCALARS.values(), *_OPTIONAL.values())]
    return names


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=float).ravel()]


def save_gains(path, design_or_gains) -> Path:
    """Write the gains (a :class:`Gains`, or a design holding one as ``.gains``) as a
    ROS 2 params file; returns the path."""
    g = getattr(design_or_gains, "gains", design_or_gains)
    r, n, m = g.B.shape
    p = g.C.shape[0]
    sections = {
        "model": {
            "format": FORMAT_VERSION,
            "variant": g.variant,
            "params": g.params,
            "membership": g.membership,
            "membership_width": _floats(g.membership_width),
            "rules": r,
            "states": n,
            "inputs": m,
            "outputs": p,
        },
        "pdc": {},
        "nuio": {},
    }
    for name, (sec, key, _) in _MATRICES.items():
        a = np.asarray(getattr(g, name))
        sections[sec][key] = _floats(a)
        sections[sec][key + "_shape"] = [int(s) for s in a.shape]
    for name, (sec, key) in _SCALARS.items():
        sections[sec][key] = float(getattr(g, name))
    for name, (sec, key) in _OPTIONAL.items():
        if getattr(g, name) is not None:
            sections[sec][key] = float(getattr(g, name))
    path = Path(path)
    header = (
        "# ETV controller and observer gains, written by etv-design.\n"
        "# Load with: --ros-args --params-file THIS_FILE. Matrices are row-major with\n"
        "# their *_shape beside them; see etv_core/gains_format.py and docs/DESIGN_LMI.md.\n"
    )
    text = header + yaml.safe_dump(
        {"/**": {"ros__parameters": sections}}, sort_keys=False, default_flow_style=None, width=100
    )
    try:
        path.write_text(text)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot write ({exc.strerror})") from None
    return path


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _number(values: dict, key: str, source: str, optional: bool = False):
    if key not in values:
        if optional:
            return None
        raise ParameterError(f"{source}: missing field {key}")
    v = values[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(f"{source}: {key} must be a finite number, got {v!r}")
    return float(v)


def _count(values: dict, key: str, source: str) -> int:
    v = values.get(key)
    if v is None:
        raise ParameterError(f"{source}: missing field {key}")
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ParameterError(f"{source}: {key} must be an integer >= 1, got {v!r}")
    return v


def load_gains(path) -> Gains:
    """Read a gains file written by :func:`save_gains`; ``ParameterError`` names what is wrong."""
    path = Path(path)
    source = str(path)
    doc = yaml_load.load_file(path)
    if not isinstance(doc, dict):
        raise ParameterError(f"{source}: not a ROS params file (expected a mapping)")
    params = next(
        (
            v["ros__parameters"]
            for v in doc.values()
            if isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict)
        ),
        None,
    )
    if params is None:
        raise ParameterError(f"{source}: no 'ros__parameters' section")
    return gains_from_mapping(params, source)


def gains_from_mapping(params: dict, source: str = "parameters") -> Gains:
    """:class:`Gains` from the ``ros__parameters`` mapping, nested or with dotted names
    (as a node sees them after ``--params-file``; arrays may be ``array.array``)."""
    values = _flatten(params)
    fmt = values.get("model.format")
    if fmt != FORMAT_VERSION:
        raise ParameterError(f"{source}: model.format must be {FORMAT_VERSION}, got {fmt!r}")
    dims = tuple(
        _count(values, f"model.{k}", source) for k in ("rules", "states", "inputs", "outputs")
    )
    kw = {}
    for name, (sec, key, shape_of) in _MATRICES.items():
        full = f"{sec}.{key}"
        want = shape_of(*dims)
        if full not in values:
            raise ParameterError(f"{source}: missing field {full}")
        shape = values.get(full + "_shape")
        if shape is not None and list(shape) != list(want):
            raise ParameterError(f"{source}: {full}_shape is {shape}, expected {list(want)}")
        data = values[full]
        if not isinstance(data, (list, tuple, array.array)) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in data
        ):
            raise ParameterError(f"{source}: {full} must be a list of numbers")
        a = np.array(data, dtype=float)
        if a.size != math.prod(want):
            raise ParameterError(
                f"{source}: {full} has {a.size} values, expected "
                f"{math.prod(want)} for shape {list(want)}"
            )
        if not np.isfinite(a).all():
            raise ParameterError(f"{source}: {full} must be finite")
        a = a.reshape(want)
        a.setflags(write=False)
        kw[name] = a
    for name, (sec, key) in _SCALARS.items():
        kw[name] = _number(values, f"{sec}.{key}", source)
    for name, (sec, key) in _OPTIONAL.items():
        kw[name] = _number(values, f"{sec}.{key}", source, optional=True)
    for key, allowed in (("model.variant", VARIANTS), ("model.membership", MEMBERSHIPS)):
        if values.get(key) not in allowed:
            raise ParameterError(
                f"{source}: {key} must be one of {', '.join(allowed)}, got {values.get(key)!r}"
            )
    width = values.get("model.membership_width")
    if not isinstance(width, (list, tuple, array.array)) or len(width) != 2:
        raise ParameterError(f"{source}: model.membership_width must be a list of two widths")
    try:
        membership = Membership(values["model.membership"], tuple(width))
    except (ParameterError, TypeError) as exc:
        raise ParameterError(f"{source}: model.membership_width: {exc}") from None
    gains = Gains(
        variant=values["model.variant"],
        params=str(values.get("model.params", "")),
        membership=membership.kind,
        membership_width=membership.width,
        **kw,
    )
    check_closed_loop(gains, source)
    return gains


def check_closed_loop(gains: Gains, source: str = "gains") -> None:
    """Refuse gains whose local closed loops ``A_i - B_i K_i`` are not all stable, with
    ``A_i, B_i`` rebuilt from the gains' own parameter set (not read from the file)."""
    if not gains.params:
        return
    try:
        model = build_ts_model(as_parameter_set(gains.params), gains.variant)
    except ParameterError as exc:
        raise ParameterError(f"{source}: model.params {gains.params!r}: {exc}") from None
    if model.A.shape[0] != gains.K.shape[0] or model.B.shape[2] != gains.K.shape[1]:
        raise ParameterError(f"{source}: pdc.K does not fit the {gains.params} model")
    for i, (a, b, k) in enumerate(zip(model.A, model.B, gains.K)):
        eig = np.linalg.eigvals(a - b @ k)
        worst = eig[np.argmax(eig.real)]
        if not worst.real < 0.0:
            raise ParameterError(
                f"{source}: unstable against {gains.params}: the closed loop A_{i + 1} - "
                f"B_{i + 1} K_{i + 1} has the eigenvalue {worst.real:.6g}"
                f"{worst.imag:+.6g}j (real part >= 0); refused"
            )
