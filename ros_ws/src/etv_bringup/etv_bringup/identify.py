"""Identification of a throttle body from its voltage and measured angle (pure numpy/scipy).

Method (``docs/IDENTIFY.md``): equation error on kernel-filtered signals. Every
signal is convolved with one smooth, compactly supported kernel ``g``; the
derivatives of the angle come from the kernel's derivatives (``g' * theta`` is
``g * omega`` exactly), so no signal is differentiated numerically and the model

    omega' = b G[u] - a ((1 - f) G[omega] + f omega) - k (theta - theta0)
             - lam sgn(theta - theta0) - mu sgn(omega),       G = 1 / (tau s + 1)

(``b = Kt/(R J)``, ``a = (Kt Kv/R + B)/J``, ``k = m1/J``, ``lam = D/J``, ``mu = Fs/J``,
``tau = L/R``, ``f`` the viscous share of ``a``) holds for the filtered signals in
every window where the plate moves. It is linear in ``b, a, k, lam, mu`` for given
``theta0`` and ``tau``, which are found by a bounded search (variable projection).
With the current measured, ``L i' + R i + Kv omega = u`` and
``J omega' = Kt i - B omega - ...`` give the physical parameters (``Kt = Kv``).
Uncertainties are block-jackknife standard deviations over contiguous parts of the
record; validation is on a held-back tail the fit never sees.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter

from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams

HALF_WIDTH = 0.02
"""[s] half-width of the filter kernel (about the mechanical time constant)."""
KERNEL_POWER = 4
"""``n`` of the kernel: g and its first n - 1 derivatives vanish at the window's ends."""
MOVING_SPEED = 0.1
"""[rad/s] a window is used only if the plate's speed (seen through a kernel of half-width
:data:`SPEED_HALF_WIDTH`) stays above this throughout, and some samples beyond."""
SPEED_HALF_WIDTH = 0.005
"""[s] half-width of the kernel that tells a moving plate from a resting one."""
TAU_MAX = 5e-3
"""[s] upper end of the search for the electrical time constant L/R."""
JACKKNIFE_BLOCKS = 8
UNDETERMINED = 0.1
"""Relative standard uncertainty above which a parameter is reported as undetermined."""
COEFFICIENTS = ("b", "a", "k", "lam", "mu", "theta0", "tau")
COEFFICIENT_TEXT = {
    "b": "Kt/(R J)        [rad/(V s^2)]",
    "a": "(Kt Kv/R + B)/J [1/s]",
    "k": "m1/J            [1/s^2]",
    "lam": "D/J             [rad/s^2]",
    "mu": "Fs/J            [rad/s^2]",
    "theta0": "theta0          [rad]",
    "tau": "L/R             [s]",
}
PHYSICAL = ("J", "B", "Kt", "R", "L", "m1", "D", "Fs", "theta0")


def coefficients(p: PhysicalParams) -> dict[str, float]:
    """The :data:`COEFFICIENTS` of a physical set (what the angle alone can tell)."""
    return {
        "b": p.Kt / (p.R * p.J),
        "a": (p.Kt * p.Kv / p.R + p.B) / p.J,
        "k": p.m1 / p.J,
        "lam": p.D / p.J,
        "mu": p.Fs / p.J,
        "theta0": p.theta0,
        "tau": p.L / p.R,
    }


class IdentificationError(ValueError):
    """The record cannot determine the model (too short, no excitation, ...)."""


@dataclass(frozen=True, eq=False)
class Record:
    """Uniformly sampled input and output: ``u[k]`` is held over ``[t[k], t[k+1])``."""

    dt: float
    u: np.ndarray  # applied voltage [V]
    y: np.ndarray  # measured angle [rad]
    current: np.ndarray | None = None  # measured current [A]


@dataclass(frozen=True)
class Estimate:
    value: float
    std: float  # block-jackknife standard deviation
    determined: bool = True

    @property
    def relative(self) -> float:
        return self.std / abs(self.value) if self.value else math.inf


@dataclass(eq=False)
class Identification:
    """What the record determined, the fit's quality and the parameter set it implies."""

    mode: str  # "coefficients" or "current"
    estimates: dict[str, Estimate]
    params: PhysicalParams
    fit_residual: float  # RMS equation error / RMS filtered acceleration, fitted part
    validation_residual: float  # the same on the held-back part
    validation_rms: float  # [rad] simulated vs measured angle, held-back part, 0.1 s runs
    nominal_validation_rms: float  # [rad] the same for the nominal set
    rows: int  # windows used by the fit
    notes: list[str] = field(default_factory=list)

    @property
    def undetermined(self) -> list[str]:
        return [k for k, e in self.estimates.items() if not e.determined]


# -- kernel filtering ----------------------------------------------------------------


class Kernel:
    """``g(s) = c (1 - (s/W)^2)^n`` on ``[-W, W]`` with unit integral, and its derivatives."""

    def __init__(self, dt: float, half_width: float = HALF_WIDTH, power: int = KERNEL_POWER):
        self.dt = dt
        self.w = max(3, int(round(half_width / dt)))
        width, n = self.w * dt, power
        x = np.arange(-self.w, self.w + 1) / self.w
        xh = (np.arange(-self.w + 1, self.w + 1) - 0.5) / self.w
        scale = 1.0 / (np.sum((1 - x**2) ** n) * dt)

        def d0(x):
            return scale * (1 - x**2) ** n * dt

        def d1(x):
            return scale * -2 * n * x * (1 - x**2) ** (n - 1) / width * dt

        def d2(x):
            q = 1 - x**2
            return (
                scale
                * (-2 * n * q ** (n - 1) + 4 * n * (n - 1) * x**2 * q ** (n - 2))
                / width**2
                * dt
            )

        self.g, self.g1, self.g2 = d0(x), d1(x), d2(x)
        # at half-sample offsets, for held inputs: value and slope at each interval's middle
        self.gh, self.gh1 = d0(xh), d1(xh)

    def apply(self, x: np.ndarray, kernel: np.ndarray) -> np.ndarray:
        """``sum_j kernel[j] x[k - j]`` centred (valid where the window lies inside)."""
        return np.convolve(x, kernel)[self.w : self.w + x.size]

    def held(self, mean: np.ndarray, moment: np.ndarray | None = None) -> np.ndarray:
        """Filter of a signal given per interval ``[t_k, t_k+1)`` by its mean and its first
        moment about the interval's middle (``moment``, [unit s]; kernel linear in between)."""
        n, lo = mean.size, self.w - 1
        out = np.convolve(mean, self.gh)[lo : lo + n]
        if moment is not None:
            out -= np.convolve(moment, self.gh1)[lo : lo + n]
        return out

    def inside(self, ok: np.ndarray, w: int | None = None) -> np.ndarray:
        """Samples whose whole window (half-width ``w``, default the kernel's) is ``ok``
        and lies inside the record."""
        w = self.w if w is None else w
        bad = np.convolve((~ok).astype(float), np.ones(2 * w + 1), mode="same") > 0.5
        bad[: w + 1] = True
        bad[-w - 1 :] = True
        return ~bad


def _lag_held(u: np.ndarray, tau: float, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Per interval, the mean of ``G[u]`` for a held ``u`` and its first moment about the
    interval's middle (exact; ``G[u]`` starts at ``u[0]``)."""
    if tau <= 0.0:
        return u.copy(), None
    e = math.exp(-dt / tau)
    v = lfilter([0.0, 1.0 - e], [1.0, -e], u, zi=[u[0]])[0]  # G[u] at each t_k
    return _relaxation(v, u, tau, dt)


def _relaxation(start: np.ndarray, target: np.ndarray, tau: float, dt: float):
    """Mean and first moment about the middle, per interval, of ``x`` relaxing from
    ``start`` towards ``target`` with time constant ``tau``."""
    e = math.exp(-dt / tau)
    mean = target + (start - target) * tau / dt * (1.0 - e)
    first = target * dt / 2.0 + (start - target) * tau * (tau - (tau + dt) * e) / dt
    return mean, first - mean * dt / 2.0


def _lag_linear(x: np.ndarray, tau: float, dt: float) -> np.ndarray:
    """Samples of ``G[x]`` for a piecewise-linear ``x`` (exact first-order hold)."""
    if tau <= 0.0:
        return x.copy()
    e = math.exp(-dt / tau)
    c = 1.0 - tau / dt * (1.0 - e)
    # y[k+1] = e y[k] + (1 - e - c) x[k] + c x[k+1]
    return lfilter([c, 1.0 - e - c], [1.0, -e], x, zi=[x[0] * (1.0 - c)])[0]


# -- the fits ------------------------------------------------------------------------


@dataclass(eq=False)
class _Signals:
    kernel: Kernel
    record: Record
    y0: np.ndarray  # g * theta
    y1: np.ndarray  # g * omega
    y2: np.ndarray  # g * omega'
    s_omega: np.ndarray  # g * sgn(omega)
    y_fast: np.ndarray  # the angle through the short kernel: where it crosses theta0
    moving: np.ndarray  # windows where the plate moves throughout
    fit_part: np.ndarray  # windows inside the fitted part
    check_part: np.ndarray  # windows inside the held-back part

    @property
    def fit_rows(self) -> np.ndarray:
        return self.moving & self.fit_part

    @property
    def check_rows(self) -> np.ndarray:
        return self.moving & self.check_part


def _signals(record: Record, holdout: float) -> _Signals:
    k = Kernel(record.dt)
    y = record.y
    y0, y1, y2 = k.apply(y, k.g), k.apply(y, k.g1), k.apply(y, k.g2)
    fast = Kernel(record.dt, SPEED_HALF_WIDTH)
    speed = fast.apply(y, fast.g1)
    # moving: the short-kernel speed above MOVING_SPEED over a short window (so a resting
    # sample whose short window reaches into the motion is not taken for moving)
    ok = fast.inside(np.abs(speed) > MOVING_SPEED)
    span = float(np.ptp(y))
    for end in (y.min(), y.max()):  # the plate resting on a stop is not motion either
        at = np.abs(y - end) < max(0.002, 0.002 * span)
        if at.sum() > k.w:
            ok &= ~at
    moving = k.inside(ok)
    s_omega = k.apply(np.sign(speed), k.g)
    y_fast = fast.apply(y, fast.g)
    split = int(round(y.size * (1.0 - holdout)))
    idx = np.arange(y.size)
    inside = k.inside(np.ones(y.size, bool))
    # the held-back part starts one window later, so no fitted window overlaps it
    fit_part = inside & (idx < split - k.w)
    check_part = inside & (idx > split + k.w)
    return _Signals(k, record, y0, y1, y2, s_omega, y_fast, moving, fit_part, check_part)


def _lstsq(cols: list[np.ndarray], target: np.ndarray):
    a = np.column_stack(cols)
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0.0] = 1.0
    theta, *_ = np.linalg.lstsq(a / scale, target, rcond=None)
    theta = theta / scale
    return theta, target - a @ theta


class _CoefficientModel:
    """``omega' = b G[u] - a (...) - k (theta - theta0) - lam S - mu sgn(omega)``."""

    names = ("b", "a", "k", "lam", "mu")

    def __init__(self, sig: _Signals, viscous_share: float, v_supply: float):
        self.sig = sig
        self.f = viscous_share
        self.u = np.clip(sig.record.u, -v_supply, v_supply)

    def columns(self, theta0: float, tau: float) -> list[np.ndarray]:
        s, k = self.sig, self.sig.kernel
        gu = k.held(*_lag_held(self.u, tau, k.dt))
        damping = (1.0 - self.f) * _lag_linear(s.y1, tau, k.dt) + self.f * s.y1
        return [gu, -damping, -(s.y0 - theta0), -_preload_sign(s, theta0), -s.s_omega]

    def target(self) -> np.ndarray:
        return self.sig.y2

    def solve(self, rows, theta0: float, tau: float):
        cols = self.columns(theta0, tau)
        return _lstsq([c[rows] for c in cols], self.target()[rows])


def _current(record) -> np.ndarray:
    """The record's current (only the --current fit reads it, after checking it is there)."""
    if record.current is None:
        raise IdentificationError("this fit needs the current; the record has none")
    return record.current


class _MechanicalModel(_CoefficientModel):
    """With the current measured: ``omega' = (Kt/J) i - (B/J) omega - ...`` (no lag).

    ``tau_e`` (L/R of the electrical fit) shapes the current between its samples."""

    names = ("kt_j", "b_j", "k", "lam", "mu")
    tau_e = 0.0

    def columns(self, theta0: float, tau: float) -> list[np.ndarray]:
        s, k = self.sig, self.sig.kernel
        gi = k.held(*_current_held(_current(s.record), self.tau_e, k.dt))
        return [gi, -s.y1, -(s.y0 - theta0), -_preload_sign(s, theta0), -s.s_omega]


def _preload_sign(sig: _Signals, theta0: float) -> np.ndarray:
    """``g * sgn(theta - theta0)``, the crossing placed within its period (the angle through
    the short kernel, linear in between): the residual is then continuous in theta0, where
    the sampled sign left it flat over the gap between samples on either side (up to
    7.5 mrad, theta0 8 % off on 2 bodies of 40)."""
    a = sig.y_fast - theta0
    b: np.ndarray = np.append(a[1:], a[-1])
    cross = (a > 0) != (b > 0)
    at = np.where(cross, a / np.where(cross, a - b, 1.0), 0.0)  # crossing, fraction of period
    mean = np.where(cross, np.where(a > 0, 2.0 * at - 1.0, 1.0 - 2.0 * at), np.sign(a))
    return sig.kernel.held(mean)


def _current_held(i: np.ndarray, tau: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per interval, mean and first moment about the middle of a current that moves from
    sample ``i[k]`` to ``i[k+1]`` as a first-order lag (time constant ``tau``) does under a
    held voltage. Summing the samples instead (a current with a kink at every sample)
    biased B by +2 % on average, up to +5 %."""
    step: np.ndarray = np.append(np.diff(i), 0.0)
    if tau <= 0.0:  # linear in between
        return i + step / 2.0, step * dt / 12.0
    e = math.exp(-dt / tau)
    mean = (1.0 - tau / dt * (1.0 - e)) / (1.0 - e)
    moment = (tau * dt * e + tau * (1.0 - e) * (dt / 2.0 - tau)) / ((1.0 - e) * dt)
    return i + step * mean, step * moment


def _search(model, rows, lo: float, hi: float, tau: float | None):
    """``(theta0, tau)`` minimising the residual: a grid then bounded refinement."""

    def rss(theta0, t):
        return float(np.sum(model.solve(rows, theta0, t)[1] ** 2))

    grid = np.linspace(lo, hi, 121)
    t_fix = 0.0 if tau is None else tau
    theta0 = float(grid[int(np.argmin([rss(g, t_fix) for g in grid]))])
    step = grid[1] - grid[0]
    for _ in range(2):
        if tau is not None:
            tau = float(
                minimize_scalar(
                    lambda t, th=theta0: rss(th, t), bounds=(0.0, TAU_MAX), method="bounded"
                ).x
            )
        t_fix = 0.0 if tau is None else tau
        fine = np.linspace(theta0 - step, theta0 + step, 41)
        theta0 = float(fine[int(np.argmin([rss(g, t_fix) for g in fine]))])
        step = fine[1] - fine[0]
    return theta0, tau


def _fit(model, rows, lo, hi, tau0):
    theta0, tau = _search(model, rows, lo, hi, tau0)
    theta, resid = model.solve(rows, theta0, 0.0 if tau is None else tau)
    values = dict(zip(model.names, theta))
    values["theta0"] = theta0
    if tau is not None:
        values["tau"] = tau
    return values, resid


def _jackknife(fit_on, part: np.ndarray, full: dict) -> dict[str, float]:
    """Block-jackknife standard deviation of every value of ``full``: ``fit_on(mask)``
    refits with one of :data:`JACKKNIFE_BLOCKS` contiguous blocks of ``part`` left out."""
    idx = np.flatnonzero(part)
    samples = []
    for block in np.array_split(idx, JACKKNIFE_BLOCKS):
        keep = part.copy()
        keep[block] = False
        samples.append(fit_on(keep))
    n = len(samples)
    out = {}
    for name in full:
        v = np.array([s[name] for s in samples])
        out[name] = float(math.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))
    return out


def _check_record(record: Record, v_supply: float) -> None:
    n = record.y.size
    if n * record.dt < 1.0 or n < 200:
        raise IdentificationError(
            f"record too short: {n * record.dt:.2f} s ({n} samples); at least 1 s is needed "
            "(the excitation scenario records 9.5 s)"
        )
    for name, x in (("voltage", record.u), ("angle", record.y), ("current", record.current)):
        if x is not None and not np.all(np.isfinite(x)):
            raise IdentificationError(f"the {name} holds non-finite samples")
    span = float(np.ptp(record.y))
    if span < 0.02:
        raise IdentificationError(
            f"no excitation: the angle moved {span:.4f} rad in all (at least 0.02 rad needed; "
            "was the body powered?)"
        )
    saturated = np.mean(np.abs(record.u) >= 0.99 * v_supply)
    if saturated > 0.9:
        raise IdentificationError(
            f"the voltage is saturated at the {v_supply:g} V supply in {100 * saturated:.0f} % "
            "of the record: it carries no information on the plant"
        )
    swing = float(np.ptp(np.clip(record.u, -v_supply, v_supply)))
    if swing < 0.1:
        raise IdentificationError(
            f"no excitation: the voltage stayed within {swing:.3g} V of {record.u[0]:.3g} V "
            "throughout (at least 0.1 V of variation needed; is this the voltage topic?)"
        )


def identify(
    record: Record,
    use_current: bool = False,
    nominal: PhysicalParams | None = None,
    holdout: float = 0.25,
) -> Identification:
    """Identify the body of ``record``; ``nominal`` supplies the conventions and stops."""
    nominal = nominal or PhysicalParams()
    v_supply = nominal.v_supply
    if use_current and record.current is None:
        raise IdentificationError("--current asked for, but the record holds no current")
    _check_record(record, v_supply)
    sig = _signals(record, holdout)
    if sig.fit_rows.sum() < 500:
        raise IdentificationError(
            f"too little motion: {int(sig.fit_rows.sum())} usable windows of "
            f"{2 * HALF_WIDTH * 1e3:.0f} ms with the plate moving (at least 500 needed)"
        )
    lo, hi = float(np.min(sig.y0[sig.moving])), float(np.max(sig.y0[sig.moving]))
    notes: list[str] = []
    viscous_share = nominal.B / (nominal.B + nominal.Kt * nominal.Kv / nominal.R)
    model: _MechanicalModel | _CoefficientModel
    if use_current:
        model = _MechanicalModel(sig, 0.0, v_supply)
        tau0 = None
    else:
        model = _CoefficientModel(sig, viscous_share, v_supply)
        tau0 = nominal.L / nominal.R

    def fit_on(mask):
        electrical = _electrical(sig, v_supply, mask) if use_current else {}
        if use_current:
            model.tau_e = electrical["L"] / electrical["R"]
        values, resid = _fit(model, sig.moving & mask, lo, hi, tau0)
        values.update(electrical)
        return values, resid

    values, resid = fit_on(sig.fit_part)
    stds = _jackknife(lambda m: fit_on(m)[0], sig.fit_part, values)
    fit_residual = _relative_rms(resid, sig.y2[sig.fit_rows])
    check = sig.check_rows
    if check.sum() > 0:
        validation_residual = _relative_rms(_apply(model, values, check), sig.y2[check])
    else:
        validation_residual = math.nan
        notes.append("the held-back part holds no motion: no validation")
    if use_current:
        estimates, params = _physical_result(values, stds, nominal, notes)
    else:
        estimates, params = _coefficient_result(values, stds, nominal, viscous_share, notes)
    if not _both_sides(sig, values["theta0"]):
        for name in ("lam", "D", "theta0"):
            if name in estimates:
                estimates[name] = dataclasses.replace(estimates[name], determined=False)
        notes.append("the plate did not move on both sides of its limp-home angle")
    start = int(np.flatnonzero(sig.check_part)[0]) if sig.check_part.any() else record.y.size
    return Identification(
        "current" if use_current else "coefficients",
        estimates,
        params,
        fit_residual,
        validation_residual,
        _horizon_rms(record, sig, params, start),
        _horizon_rms(record, sig, _nominal_like(nominal, params), start),
        int(sig.fit_rows.sum()),
        notes,
    )


def _relative_rms(resid: np.ndarray, target: np.ndarray) -> float:
    return float(np.sqrt(np.mean(resid**2) / np.mean(target**2)))


def _apply(model, values, rows) -> np.ndarray:
    """Equation error of ``values`` on ``rows``."""
    cols = model.columns(values["theta0"], values.get("tau", 0.0))
    theta = np.array([values[n] for n in model.names])
    return model.target()[rows] - np.column_stack([c[rows] for c in cols]) @ theta


def _electrical(sig: _Signals, v_supply: float, mask: np.ndarray) -> dict:
    """``L i' + R i + Kv omega = u`` in its exact discrete form for a held ``u``,
    ``i[k+1] = e i[k] + (1 - e) (u[k] - Kv omega[k]) / R`` with ``e = exp(-R dt / L)``,
    filtered by the kernel, on every window of ``mask`` (it holds at rest too). ``omega[k]``
    is the speed over the interval weighted as the lag weighs it, ``exp(-(t_k+1 - t) R/L)``
    (the speed linear in between; refitted once with the ``L/R`` found): with the interval's
    plain mean, L came out up to 8 % high on bodies with ``L/R`` under half the period."""
    k, rec = sig.kernel, sig.record
    u = k.apply(np.clip(rec.u, -v_supply, v_supply), k.g)[mask]
    i = k.apply(_current(rec), k.g)
    i_next = np.append(i[1:], i[-1])[mask]
    slope: np.ndarray = np.append(np.diff(sig.y1), 0.0)
    late = 0.5  # where in the interval the weighted speed sits, as a fraction of it
    for _ in range(2):
        omega = (sig.y1 + late * slope)[mask]
        (e, beta, gamma), _ = _lstsq([i[mask], u, -omega], i_next)
        if not 0.0 < e < 1.0 or beta <= 0.0:
            raise IdentificationError(
                f"the current does not follow the voltage as a motor's does (e = {e:.4g})"
            )
        tau = -k.dt / math.log(e)
        late = 1.0 - tau / k.dt + e / (1.0 - e)
    r = (1.0 - e) / beta
    return {"R": r, "L": tau * r, "Kv": gamma / beta}


def _both_sides(sig: _Signals, theta0: float, least: int = 50) -> bool:
    """Whether the plate moves on both sides of ``theta0`` in the fitted part (the preload
    flips sign there; a plate held by the limp-home detent crosses it at rest)."""
    side = sig.y0[sig.fit_rows] - theta0
    return bool(np.sum(side > 0) >= least and np.sum(side < 0) >= least)


def _mark(values, stds, names) -> dict[str, Estimate]:
    out = {}
    for n in names:
        v, s = float(values[n]), float(stds.get(n, 0.0))
        rel = s / abs(v) if v else math.inf
        out[n] = Estimate(v, s, bool(rel <= UNDETERMINED) if n != "theta0" else s < 0.01)
    return out


def _coefficient_result(values, stds, nominal, viscous_share, notes):
    est = _mark(values, stds, COEFFICIENTS)
    tau = est["tau"]
    measured = 0.0 < tau.value < 0.99 * TAU_MAX
    if not tau.determined:
        notes.append(
            f"L/R is poorly determined by the angle: {tau.value * 1e3:.3f} +- "
            f"{tau.std * 1e3:.3f} ms" + ("" if measured else "; the set keeps the nominal L/R")
        )
    notes.append(
        f"convention: J = {nominal.J:g} kg m^2 and R = {nominal.R:g} ohm (nominal), viscous "
        f"share of the damping {100 * viscous_share:.1f} % (nominal); the angle cannot tell "
        "these apart"
    )
    J, R = nominal.J, nominal.R
    b, a = values["b"], values["a"]
    kt = b * R * J
    bb = viscous_share * a * J
    kv = (1.0 - viscous_share) * a * J * R / kt if kt > 0 else nominal.Kv
    tau_v = tau.value if measured else nominal.L / nominal.R
    params = _make_params(
        nominal,
        J=J,
        B=bb,
        Kt=kt,
        Kv=kv,
        R=R,
        L=tau_v * R,
        m1=values["k"] * J,
        D=values["lam"] * J,
        Fs=values["mu"] * J,
        theta0=values["theta0"],
    )
    return est, params


def _physical_result(values, stds, nominal, notes):
    kt = values["Kv"]
    phys = {
        "J": kt / values["kt_j"],
        "R": values["R"],
        "L": values["L"],
        "Kt": kt,
        "theta0": values["theta0"],
    }
    for name, ratio in (("B", "b_j"), ("m1", "k"), ("D", "lam"), ("Fs", "mu")):
        phys[name] = values[ratio] * phys["J"]
    # first-order propagation of the jackknife spread (ratios of independent-ish estimates)
    rel_j = math.hypot(_rel(stds, values, "Kv"), _rel(stds, values, "kt_j"))
    pstd = {
        "J": rel_j * abs(phys["J"]),
        "R": stds["R"],
        "L": stds["L"],
        "Kt": stds["Kv"],
        "theta0": stds["theta0"],
    }
    for name, ratio in (("B", "b_j"), ("m1", "k"), ("D", "lam"), ("Fs", "mu")):
        pstd[name] = math.hypot(rel_j, _rel(stds, values, ratio)) * abs(phys[name])
    notes.append("Kt = Kv assumed (SI units, one motor constant)")
    est = _mark(phys, pstd, PHYSICAL)
    params = _make_params(nominal, Kv=kt, **phys)
    return est, params


def _rel(stds, values, name):
    return stds[name] / abs(values[name]) if values[name] else math.inf


def _make_params(nominal: PhysicalParams, **values) -> PhysicalParams:
    clean = {}
    for name, v in values.items():
        v = float(v)
        if name in ("J", "Kt", "Kv", "R", "L") and not v > 0.0:
            raise IdentificationError(f"the fit gave {name} = {v:.4g} <= 0: the model does not fit")
        clean[name] = max(v, 0.0) if name in ("B", "m1", "D", "Fs") else v
    try:
        merged = {**dataclasses.asdict(nominal), **clean}
        return PhysicalParams(**_stops_around(merged, clean["theta0"]))
    except ParameterError as exc:
        raise IdentificationError(f"the fit gave an impossible body: {exc}") from None


def _nominal_like(nominal: PhysicalParams, params: PhysicalParams) -> PhysicalParams:
    """The nominal set with the stops of ``params`` (the comparison in the validation)."""
    return dataclasses.replace(nominal, theta_min=params.theta_min, theta_max=params.theta_max)


def _stops_around(values: dict, theta0: float) -> dict:
    """``values`` of a set with its stops widened, if need be, to hold ``theta0``."""
    return {
        **values,
        "theta_min": min(values["theta_min"], theta0 - 0.01),
        "theta_max": max(values["theta_max"], theta0 + 0.01),
    }


def _horizon_rms(
    record: Record, sig: _Signals, params: PhysicalParams, start: int, horizon: float = 0.1
) -> float:
    """RMS of (simulated - measured) angle over ``horizon``-long runs of the model driven by
    the recorded voltage, each from the filtered state at its start, from ``start`` on."""
    from etv_plant.plant import ThrottlePlant

    n = max(2, int(round(horizon / record.dt)))
    errors = []
    for k0 in range(start, record.y.size - n, n):
        theta = float(np.clip(sig.y0[k0], params.theta_min, params.theta_max))
        plant = ThrottlePlant(params, theta_init=theta, max_substep=1e-4)
        omega = float(sig.y1[k0])
        if abs(omega) > MOVING_SPEED:
            plant.omega, plant.stuck = omega, False
        if record.current is not None:
            plant.current = float(record.current[k0])
        else:
            plant.current = (float(record.u[k0 - 1]) - params.Kv * plant.omega) / params.R
        for k in range(k0 + 1, k0 + n + 1):
            plant.step(record.dt, float(record.u[k - 1]))
            errors.append(plant.theta - record.y[k])
    return float(np.sqrt(np.mean(np.square(errors)))) if errors else math.nan
