"""The loop's gains in one call: T-S model, PDC (Theorem 2) and NUIO (Theorems 3-4).

:func:`design` runs the whole synthesis in well under a second, so a node can
call it when no gains file is given; :func:`loop_gains` is the design the node
suite runs (:func:`loop_design`: :data:`LOOP_DESIGN` at the body's time scale). The file
format is :mod:`etv_core.gains_format`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from etv_core import contract
from etv_core.errors import ParameterError, PeakVoltageError
from etv_core.gains_format import Gains
from etv_core.parameters import PhysicalParams, ReducedParams, as_parameter_set
from etv_core.time_scale import time_scale
from etv_core.ts_model import DEFAULT_D, DEFAULT_REGION, Membership, TSModel, build_ts_model
from etv_design.lmi import DEFAULT_MARGIN, fmt_eigs, fmt_matrix
from etv_design.nuio_design import NUIODesign, default_beta, design_nuio, fixed_eigs
from etv_design.pdc_design import DEFAULT_ALPHA, PDCDesign, design_pdc

DEFAULT_OBSERVER_RADIUS = contract.LOOP_RATE_HZ / 5.0
"""Observer pole disk ``1 / (5 dt)`` at the loop rate, so it discretises well."""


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
        return Gains(
            variant=m.variant,
            params=self.params_name,
            membership=m.membership.kind,
            membership_width=m.membership.width,
            x_eq=m.x_eq,
            A=m.A,
            B=m.B,
            C=m.C[0],
            offsets=m.f,
            K=p.K,
            alpha=p.alpha,
            peak_voltage=p.peak_voltage,
            pdc_max_lmi_eig=p.certificate.worst.max_eig_normalised,
            E=o.E,
            N=o.N,
            G=o.G,
            L=o.L,
            F=o.F,
            beta=o.beta,
            nuio_max_lmi_eig=o.certificate.worst.max_eig_normalised,
            u_max=p.u_max,
            radius=o.radius,
        )

    def summary(self) -> str:
        """A short human summary: gains, decay rates, worst LMI eigenvalues, solve time."""
        p, o = self.pdc, self.nuio
        distinct = {tuple(np.round(k.ravel(), 12)) for k in p.K}
        lines = [
            f"T-S model '{self.model.variant}' of {self.params_name}, "
            f"{self.model.rules} rules, membership {self.model.membership.kind}",
            f"PDC: alpha = {p.alpha:g} 1/s (certified {p.decay_rate:.4g}), peak |K x| = "
            f"{p.peak_voltage:.3g} V over the box {[round(v, 4) for v in p.region]}"
            + (f" (bound {p.u_max:.3g} V)" if p.u_max is not None else " (no bound)"),
            "  K_i = "
            + (
                "; ".join(fmt_matrix(k) for k in p.K)
                if len(distinct) > 1
                else f"{fmt_matrix(p.K[0])} (all rules)"
            ),
            "  eig(A_i - B K_i) = " + " | ".join(fmt_eigs(e) for e in p.closed_loop_eigs),
            "  (27) "
            + (
                f"imposed for {list(p.imposed_27)}"
                if p.imposed_27
                else "redundant (equal B_i): implied by (26)"
            ),
            f"  max LMI eigenvalue {p.certificate.worst.max_eig_normalised:.3g} "
            f"(normalised; {p.certificate.worst.name})",
            f"NUIO: beta = {o.beta:.4g} 1/s (certified {o.decay_rate:.4g})"
            + (f", poles in |lambda| < {o.radius:g}" if o.radius is not None else ""),
            f"  E = {fmt_matrix(o.E.ravel())}, K_1 = {fmt_matrix(o.K[0].ravel())}, "
            f"L_1 = {fmt_matrix(o.L[0].ravel())}",
            "  eig(N_i) = "
            + " | ".join(fmt_eigs(e) for e in o.eigs)
            + "; fixed by structure: "
            + " | ".join(fmt_eigs(f) or "-" for f in o.fixed_eigs),
            f"  max LMI eigenvalue {o.certificate.worst.max_eig_normalised:.3g} "
            f"(normalised; {o.certificate.worst.name})",
            f"solve time {self.solve_time * 1e3:.0f} ms (PDC {p.solve_time * 1e3:.0f}, "
            f"NUIO {o.solve_time * 1e3:.0f})",
        ]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready description, certificates included."""
        p, o = self.pdc, self.nuio
        return {
            "params": self.params_name,
            "variant": self.model.variant,
            "membership": self.model.membership.kind,
            "pdc": {
                "K": p.K.tolist(),
                "X": p.X.tolist(),
                "alpha": p.alpha,
                "decay_rate": p.decay_rate,
                "region": list(p.region),
                "u_max": p.u_max,
                "radius": p.radius,
                "peak_voltage": p.peak_voltage,
                "closed_loop_eigs": _complex_lists(p.closed_loop_eigs),
                "imposed_27": [list(ij) for ij in p.imposed_27],
                "solve_time": p.solve_time,
                "certificate": _cert_dict(p.certificate),
            },
            "nuio": {
                "E": o.E.tolist(),
                "N": o.N.tolist(),
                "G": o.G.tolist(),
                "L": o.L.tolist(),
                "K": o.K.tolist(),
                "F": o.F.tolist(),
                "X2": o.X2.tolist(),
                "beta": o.beta,
                "decay_rate": o.decay_rate,
                "radius": o.radius,
                "eigs": _complex_lists(o.eigs),
                "fixed_eigs": _complex_lists(o.fixed_eigs),
                "solve_time": o.solve_time,
                "certificate": _cert_dict(o.certificate),
            },
            "solve_time": self.solve_time,
        }


def _complex_lists(rows) -> list:
    return [[[float(z.real), float(z.imag)] for z in row] for row in rows]


def _cert_dict(c) -> dict:
    return {
        "passed": c.passed,
        "checks": [
            {
                "name": k.name,
                "max_eig": k.max_eig,
                "max_eig_normalised": k.max_eig_normalised,
                "margin": k.margin,
                "passed": k.passed,
            }
            for k in c.checks
        ],
        "equalities": [
            {"name": e.name, "residual": e.residual, "tol": e.tol, "passed": e.passed}
            for e in c.equalities
        ],
    }


def design(
    params: PhysicalParams | ReducedParams | str = "dv-e5",
    variant: str = "offset",
    alpha: float = DEFAULT_ALPHA,
    beta: float | None = None,
    region=DEFAULT_REGION,
    u_max: float | str | None = "auto",
    radius: float | None = None,
    obs_radius: float | None = DEFAULT_OBSERVER_RADIUS,
    D=DEFAULT_D,
    membership: Membership | None = None,
    margin: float = DEFAULT_MARGIN,
    params_name: str | None = None,
) -> Design:
    """Build the T-S model and solve both designs; see :func:`design_pdc`, :func:`design_nuio`.

    ``params`` is a parameter set or its name/path. ``radius`` bounds the controller
    poles, ``obs_radius`` the observer poles. Raises ``ParameterError`` on bad
    arguments, ``DesignError`` (``RankConditionError``) when a design fails.
    """
    if isinstance(params, (str, Path)):
        params_name = params_name or str(params)
    params = as_parameter_set(params)
    model = build_ts_model(params, variant, D=D, membership=membership)
    pdc = design_pdc(model, alpha=alpha, region=region, u_max=u_max, radius=radius, margin=margin)
    nuio = design_nuio(model, beta=beta, radius=obs_radius, region=region, margin=margin)
    return Design(params_name=params_name or "custom", model=model, pdc=pdc, nuio=nuio)


LOOP_REGION = (0.01, 1.0)
LOOP_DESIGN: dict = {"variant": "offset", "alpha": 150.0, "region": LOOP_REGION, "beta": 40.0}
"""The design the node suite runs on dv-e5. The global design (``design()``'s
defaults, alpha = 10 over a full pi/2 step without saturation) is certified but
slow; the loop instead certifies a fast local design (decay 150 1/s on
``|x1 - x_ref| <= 0.01 rad, |x2| <= 1 rad/s``) and lets the 12 V supply saturate
outside it, which is what makes near-minimum-time moves possible
(``docs/CONTROL.md``). Other bodies get it at their own time scale: :func:`loop_design`."""

SCALED = ("alpha", "beta")
"""The rates of :data:`LOOP_DESIGN` that :func:`loop_design` multiplies by the time scale
(and the box's velocity bound; the angle bound and the variant stay)."""


def loop_design(params: PhysicalParams | ReducedParams | str = "dv-e5") -> dict:
    """:data:`LOOP_DESIGN` at the body's time scale ``c`` (``etv_core.time_scale``):
    ``alpha``, ``beta`` and the box's velocity bound times ``c``. For a body that is dv-e5
    with time compressed by ``c`` the PDC design is then exactly dv-e5's in scaled time
    (``K = K_nom diag(1, 1/c)``, the same peak voltage); dv-e5 itself gets ``c = 1``. A
    body without a time scale (``b <= 0`` or ``av >= 0``: paper-table1) gets the numbers
    as they are. The observer's ``beta`` never exceeds what the body's structure allows
    (:func:`etv_design.nuio_design.default_beta`: 0.9 of its slowest invariant zero's rate,
    ``1 - av`` for ``D = [1, 1]``; 51.8 1/s on dv-e5): a body damped less than its speed
    suggests (av = -22.8 1/s at c = 0.72) gets that, not a design error; and a body damped
    so strongly that its invariant zero lies outside the observer's pole disk (200 1/s;
    ``Kt Kv / (R J)`` 5-8 x dv-e5's, e.g. a light plate on a strong motor) gets the disk
    widened to hold it
    (``obs_radius``, :data:`DISK_MARGIN`)."""
    body = as_parameter_set(params)
    try:
        c = time_scale(body)
    except ParameterError:
        return dict(LOOP_DESIGN)
    out = {k: (v * c if k in SCALED else v) for k, v in LOOP_DESIGN.items()}
    out["region"] = (LOOP_REGION[0], LOOP_REGION[1] * c)
    model = build_ts_model(body, LOOP_DESIGN["variant"])
    fixed = fixed_eigs(model)
    out["beta"] = min(out["beta"], default_beta(fixed))
    fastest = max((abs(z) for f in fixed for z in f), default=0.0)
    if fastest >= DEFAULT_OBSERVER_RADIUS:  # a strongly damped body's zero, out of the disk
        out["obs_radius"] = DISK_MARGIN * fastest
    return out


DISK_MARGIN = 1.25
"""A fixed observer eigenvalue outside the pole disk widens the disk to this times its
modulus (the observer is discretised exactly per rule: a pole at 400 1/s is exp(-0.4) a
tick at 1 kHz)."""
ALPHA_STEPS = 6
"""Halvings and then bisection steps :func:`loop_synthesis` takes over alpha."""


def loop_synthesis(params: PhysicalParams | ReducedParams | str = "dv-e5", **overrides) -> Design:
    """:func:`design` of :func:`loop_design` (``overrides`` replace its entries). A motor
    too weak for the loop's decay rate on the certified box (the peak voltage over the
    headroom the spring and friction leave, :class:`PeakVoltageError`; Kt 0.4-0.7 x dv-e5's)
    gets the largest alpha that fits, within 1/2^ALPHA_STEPS of the loop's (halved, then
    bisected), unless ``alpha`` was given."""
    loop = {**loop_design(params), **overrides}
    try:
        return design(params, **loop)
    except PeakVoltageError:
        if "alpha" in overrides:
            raise
    hi = float(loop["alpha"])
    for i in range(ALPHA_STEPS):  # halve until it fits
        lo = 0.5 * hi
        try:
            best = design(params, **{**loop, "alpha": lo})
            break
        except PeakVoltageError:
            if i == ALPHA_STEPS - 1:
                raise  # not even at 1/2^ALPHA_STEPS of the loop's alpha
            hi = lo
    for _ in range(ALPHA_STEPS):  # bisect between what fits and what does not
        mid = 0.5 * (lo + hi)
        try:
            best, lo = design(params, **{**loop, "alpha": mid}), mid
        except PeakVoltageError:
            hi = mid
    return best


def loop_gains(params: str = "dv-e5", **overrides) -> Gains:
    """Gains of :func:`loop_synthesis` for ``params``."""
    return loop_synthesis(params, **overrides).gains
