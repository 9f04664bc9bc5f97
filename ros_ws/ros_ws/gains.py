"""The controller and observer gains: design them, write and read the gains file.

:func:`design` runs the whole synthesis (T-S model, PDC, NUIO) in well under a
second, so a node can call it when no gains file is given. :func:`save_gains`
writes a ROS 2 params file (``/**: ros__parameters: {model: {...}, pdc: {...},
nuio: {...}}``, matrices flattened row-major beside their shapes) that both nodes
load with ``--ros-args --params-file``; :func:`load_gains` reads it back into
:class:`Gains`, the one type the nodes consume.
"""
from __future__ import annotations

import array
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from etv_controller.pdc_design import DEFAULT_ALPHA, PDCDesign, design_pdc
from etv_observer.nuio_design import NUIODesign, design_nuio
from etv_plant.errors import ParameterError
from etv_plant.parameters import PhysicalParams, ReducedParams, load_parameter_set
from etv_plant.ts_model import (fmt_eigs, fmt_matrix, DEFAULT_D, DEFAULT_MARGIN, DEFAULT_REGION, MEMBERSHIPS, VARIANTS,
                                Membership, TSModel, build_ts_model)

from . import contract

FORMAT_VERSION = 1
DEFAULT_OBSERVER_RADIUS = contract.LOOP_RATE_HZ / 5.0
"""Observer pole disk ``1 / (5 dt)`` at the loop rate, so it discretises well."""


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
        return load_parameter_set(self.params).reduced()


@dataclass(frozen=True, eq=False)
class Design:
    """A complete synthesis: the model, both designs and where the parameters came from."""

    params_name: str
    model: TSModel
    pdc: PDCDesign
    nuio: NUIODesign

    @property
    def solve_time(self) -> float:
        return self.pdc.solve_time + self.nuio.solve_time

    @property
    def gains(self) -> Gains:
        m, p, o = self.model, self.pdc, self.nuio
        return Gains(variant=m.variant, params=self.params_name, membership=m.membership.kind,
                     membership_width=m.membership.width, x_eq=m.x_eq, A=m.A, B=m.B, C=m.C[0],
                     offsets=m.f, K=p.K, alpha=p.alpha, peak_voltage=p.peak_voltage,
                     pdc_max_lmi_eig=p.certificate.worst.max_eig_normalised, E=o.E, N=o.N,
                     G=o.G, L=o.L, F=o.F, beta=o.beta,
                     nuio_max_lmi_eig=o.certificate.worst.max_eig_normalised,
                     u_max=p.u_max, radius=o.radius)

    def summary(self) -> str:
        """A short human summary: gains, decay rates, worst LMI eigenvalues, solve time."""
        p, o = self.pdc, self.nuio
        distinct = {tuple(np.round(k.ravel(), 12)) for k in p.K}
        lines = [f"T-S model '{self.model.variant}' of {self.params_name}, "
                 f"{self.model.rules} rules, membership {self.model.membership.kind}",
                 f"PDC: alpha = {p.alpha:g} 1/s (certified {p.decay_rate:.4g}), peak |K x| = "
                 f"{p.peak_voltage:.3g} V over the box {[round(v, 4) for v in p.region]}"
                 + (f" (bound {p.u_max:.3g} V)" if p.u_max is not None else " (no bound)"),
                 "  K_i = " + ("; ".join(fmt_matrix(k) for k in p.K) if len(distinct) > 1
                               else f"{fmt_matrix(p.K[0])} (all rules)"),
                 "  eig(A_i - B K_i) = " + " | ".join(fmt_eigs(e) for e in p.closed_loop_eigs),
                 "  (27) " + (f"imposed for {list(p.imposed_27)}" if p.imposed_27
                              else "redundant (equal B_i): implied by (26)"),
                 f"  max LMI eigenvalue {p.certificate.worst.max_eig_normalised:.3g} "
                 f"(normalised; {p.certificate.worst.name})",
                 f"NUIO: beta = {o.beta:.4g} 1/s (certified {o.decay_rate:.4g})"
                 + (f", poles in |lambda| < {o.radius:g}" if o.radius is not None else ""),
                 f"  E = {fmt_matrix(o.E.ravel())}, K_1 = {fmt_matrix(o.K[0].ravel())}, "
                 f"L_1 = {fmt_matrix(o.L[0].ravel())}",
                 "  eig(N_i) = " + " | ".join(fmt_eigs(e) for e in o.eigs)
                 + "; fixed by structure: " + " | ".join(fmt_eigs(f) or "-" for f in o.fixed_eigs),
                 f"  max LMI eigenvalue {o.certificate.worst.max_eig_normalised:.3g} "
                 f"(normalised; {o.certificate.worst.name})",
                 f"solve time {self.solve_time * 1e3:.0f} ms (PDC {p.solve_time * 1e3:.0f}, "
                 f"NUIO {o.solve_time * 1e3:.0f})"]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready description, certificates included."""
        p, o = self.pdc, self.nuio
        return {"params": self.params_name, "variant": self.model.variant,
                "membership": self.model.membership.kind,
                "pdc": {"K": p.K.tolist(), "X": p.X.tolist(), "alpha": p.alpha,
                        "decay_rate": p.decay_rate, "region": list(p.region), "u_max": p.u_max,
                        "radius": p.radius, "peak_voltage": p.peak_voltage,
                        "closed_loop_eigs": _complex_lists(p.closed_loop_eigs),
                        "imposed_27": [list(ij) for ij in p.imposed_27],
                        "solve_time": p.solve_time, "certificate": _cert_dict(p.certificate)},
                "nuio": {"E": o.E.tolist(), "N": o.N.tolist(), "G": o.G.tolist(),
                         "L": o.L.tolist(), "K": o.K.tolist(), "F": o.F.tolist(),
                         "X2": o.X2.tolist(), "beta": o.beta, "decay_rate": o.decay_rate,
                         "radius": o.radius, "eigs": _complex_lists(o.eigs),
                         "fixed_eigs": _complex_lists(o.fixed_eigs), "solve_time": o.solve_time,
                         "certificate": _cert_dict(o.certificate)},
                "solve_time": self.solve_time}


def _complex_lists(rows) -> list:
    return [[[float(z.real), float(z.imag)] for z in row] for row in rows]


def _cert_dict(c) -> dict:
    return {"passed": c.passed,
            "checks": [{"name": k.name, "max_eig": k.max_eig,
                        "max_eig_normalised": k.max_eig_normalised, "margin": k.margin,
                        "passed": k.passed} for k in c.checks],
            "equalities": [{"name": e.name, "residual": e.residual, "tol": e.tol,
                            "passed": e.passed} for e in c.equalities]}


def design(params: PhysicalParams | ReducedParams | str = "dv-e5", variant: str = "offset",
           alpha: float = DEFAULT_ALPHA, beta: float | None = None, region=DEFAULT_REGION,
           u_max: float | str | None = "auto", radius: float | None = None,
           obs_radius: float | None = DEFAULT_OBSERVER_RADIUS, D=DEFAULT_D,
           membership: Membership | None = None, margin: float = DEFAULT_MARGIN,
           params_name: str | None = None) -> Design:
    """Build the T-S model and solve both designs; see :func:`design_pdc`, :func:`design_nuio`.

    ``params`` is a parameter set or its name/path. ``radius`` bounds the controller
    poles, ``obs_radius`` the observer poles. Raises ``ParameterError`` on bad
    arguments, ``DesignError`` (``RankConditionError``) when a design fails.
    """
    if isinstance(params, (str, Path)):
        params_name = params_name or str(params)
        params = load_parameter_set(str(params))
    model = build_ts_model(params, variant, D=D, membership=membership)
    pdc = design_pdc(model, alpha=alpha, region=region, u_max=u_max, radius=radius, margin=margin)
    nuio = design_nuio(model, beta=beta, radius=obs_radius, region=region, margin=margin)
    return Design(params_name=params_name or "custom", model=model, pdc=pdc, nuio=nuio)


# --- gains file ---------------------------------------------------------------------------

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
_SCALARS = {"alpha": ("pdc", "alpha"), "peak_voltage": ("pdc", "peak_voltage"),
            "pdc_max_lmi_eig": ("pdc", "max_lmi_eig"), "beta": ("nuio", "beta"),
            "nuio_max_lmi_eig": ("nuio", "max_lmi_eig")}
_OPTIONAL = {"u_max": ("pdc", "u_max"), "radius": ("nuio", "radius")}


def _floats(a) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=float).ravel()]


def save_gains(path, design_or_gains: Design | Gains) -> Path:
    """Write the gains as a ROS 2 params file; returns the path."""
    g = design_or_gains.gains if isinstance(design_or_gains, Design) else design_or_gains
    r, n, m = g.B.shape
    p = g.C.shape[0]
    sections = {"model": {"format": FORMAT_VERSION, "variant": g.variant, "params": g.params,
                          "membership": g.membership,
                          "membership_width": _floats(g.membership_width),
                          "rules": r, "states": n, "inputs": m, "outputs": p},
                "pdc": {}, "nuio": {}}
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
    header = ("# ETV controller and observer gains, written by etv-design.\n"
              "# Load with: --ros-args --params-file THIS_FILE. Matrices are row-major with\n"
              "# their *_shape beside them; see ros_ws/gains.py and docs/DESIGN_LMI.md.\n")
    text = header + yaml.safe_dump({"/**": {"ros__parameters": sections}}, sort_keys=False,
                                   default_flow_style=None, width=100)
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
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ParameterError(f"{source}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"{source}: invalid YAML (truncated file?): "
                             f"{str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{source}: not a ROS params file (expected a mapping)")
    params = next((v["ros__parameters"] for v in doc.values()
                   if isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict)), None)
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
    dims = tuple(_count(values, f"model.{k}", source)
                 for k in ("rules", "states", "inputs", "outputs"))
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
        if (not isinstance(data, (list, tuple, array.array))
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in data)):
            raise ParameterError(f"{source}: {full} must be a list of numbers")
        a = np.array(data, dtype=float)
        if a.size != math.prod(want):
            raise ParameterError(f"{source}: {full} has {a.size} values, expected "
                                 f"{math.prod(want)} for shape {list(want)}")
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
            raise ParameterError(f"{source}: {key} must be one of {', '.join(allowed)}, "
                                 f"got {values.get(key)!r}")
    width = values.get("model.membership_width")
    if not isinstance(width, (list, tuple, array.array)) or len(width) != 2:
        raise ParameterError(f"{source}: model.membership_width must be a list of two widths")
    try:
        membership = Membership(values["model.membership"], tuple(width))
    except (ParameterError, TypeError) as exc:
        raise ParameterError(f"{source}: model.membership_width: {exc}") from None
    return Gains(variant=values["model.variant"], params=str(values.get("model.params", "")),
                 membership=membership.kind, membership_width=membership.width, **kw)



LOOP_DESIGN = {"variant": "offset", "alpha": 150.0, "region": (0.01, 1.0), "beta": 40.0}
"""The design the node suite runs by default. The global design (``design()``'s
defaults, alpha = 10 over a full pi/2 step without saturation) is certified but
slow; the loop instead certifies a fast local design (decay 150 1/s on
``|x1 - x_ref| <= 0.01 rad, |x2| <= 1 rad/s``) and lets the 12 V supply saturate
outside it, which is what makes near-minimum-time moves possible
(``docs/CONTROL.md``)."""


def loop_gains(params: str = "dv-e5", **overrides) -> Gains:
    """Gains of :data:`LOOP_DESIGN` (``overrides`` replace its entries) for ``params``."""
    return design(params, **{**LOOP_DESIGN, **overrides}).gains
