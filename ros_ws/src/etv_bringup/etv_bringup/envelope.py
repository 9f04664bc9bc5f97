"""The throttle's operating envelope as a library of reference cases, and their figures.

API (pure cores, no ROS; ``benchmarks/bench_envelope.py`` and robustness sweeps use it):

* :func:`cases` -> ``list[Case]``: named reference profiles (``Case.profile``, a
  :class:`etv_reference.profiles.Profile`) with the plant's start angle and, for some,
  a perturbation. Groups: ``step`` (0.005 .. 0.6 rad and 0 <-> pi/2 at low, middle and
  high operating points, up then down), ``limp-home`` (into, out of, across theta0),
  ``staircase`` (seeded random levels), ``sine``, ``ramp``, ``pedal`` (filtered random),
  ``knock`` (torque pulse and unknown-input step during holds), ``pwm`` (the paper's).
* :func:`scenario` -> the :class:`etv_bringup.scenario.Scenario` of a case
  (paper-scenario noise: d(t), sensor noise and resolution), optionally with plant
  parameter ``changes`` the gains were not designed for and controller ``tuning``
  (controller node parameters).
* :func:`run_case` -> figures of one case and controller: per edge the settling
  time, its floor (:func:`etv_plant.min_time.min_move_time`) and ratio, the overshoot;
  the steady-state error over the holds; tracking RMS; max ``|u|``; recovery after a
  perturbation; whether every command and estimate stayed finite and whether the
  sensor-fault monitor latched. Bands and windows: :mod:`etv_bringup.metrics`.

Example (a robustness sweep)::

    for case in cases():
        r = run_case(case, "ts-pdc", changes={"Kt": 0.3, "Kv": 0.3}, floors=False)
        print(case.name, r["tracking_rms"], [e["settling_time"] for e in r["edges"]])
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from etv_bringup.metrics import (
    RECOVERY_BAND,
    edge_responses,
    find_edges,
    recovery,
    steady_window,
)
from etv_bringup.scenario import Scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_plant.min_time import min_move_time
from etv_reference.profiles import Profile

CONTROLLERS = ("ts-pdc", "switched-uio", "pid")
HOLD = 0.3
"""[s] hold after every edge of the step cases (the issue's 0.3 s holds)."""
NOISE = {
    "disturbance.d_std": 1.0e-5,
    "disturbance.d_direction": [1000.0, 1000.0],
    "sensor.noise_std": 2.0e-4,
    "sensor.resolution": 4.0e-4,
}
"""The paper scenario's unknown input and sensor, on every case."""
TRANSIENT = 0.1
"""[s] tracking RMS is taken from this time on (the loop first takes hold of the plate)."""
TICK = 1e-3
"""[s] the loop period: a step is a jump over one tick (as a trace recorded at 1 kHz)."""
LOW, HIGH = 0.15, 1.5
"""[rad] the step cases' operating range (above the lower stop's region, below the upper)."""


@dataclass(frozen=True, eq=False)
class Case:
    """One reference case; ``min_step`` is the edge threshold (None: tracking, no edges)."""

    name: str
    group: str
    profile: Profile
    duration: float
    min_step: float | None = None
    perturbation: dict = field(default_factory=dict)  # plant ``disturbance.*`` parameters

    @property
    def theta_init(self) -> float:
        return float(self.profile.angles[0])


def _steps(levels, hold: float = HOLD, first: float = HOLD) -> Profile:
    """Jumps between ``levels``, the first held ``first`` s, the others ``hold`` s."""
    times, angles = [0.0], [levels[0]]
    t = first
    for a, b in zip(levels[:-1], levels[1:]):
        times += [t - TICK, t]
        angles += [a, b]
        t += hold
    times.append(t)
    angles.append(levels[-1])
    return Profile(np.array(times), np.array(angles, dtype=float))


def _step_case(name, group, levels, hold=HOLD, **kw) -> Case:
    steps = np.abs(np.diff(levels))
    prof = _steps(levels, hold)
    return Case(name, group, prof, float(prof.times[-1]), 0.5 * float(steps.min()), **kw)


def _sampled(name, group, t, angles, **kw) -> Case:
    return Case(name, group, Profile(t, np.asarray(angles, dtype=float)), float(t[-1]), **kw)


def cases(seed: int = 0) -> list[Case]:
    """The case library (``seed`` draws the staircase and the pedal profile)."""
    out = []
    for size in (0.005, 0.01, 0.02, 0.05, 0.1, 0.3, 0.6):
        for where, centre in (("low", 0.3), ("mid", 0.8), ("high", 1.3)):
            lo = min(max(centre - size / 2, LOW), HIGH - size)
            out.append(_step_case(f"step {size:g} {where}", "step", [lo, lo + size, lo]))
    out.append(_step_case("step 0 <-> pi/2", "step", [0.0, math.pi / 2, 0.0], hold=0.4))
    for a, b in ((0.3, 0.02), (0.02, 0.3), (0.1, 0.05), (0.05, 0.15), (0.2, 0.1), (0.1, 0.2)):
        out.append(_step_case(f"limp-home {a:g} -> {b:g}", "limp-home", [a, b], hold=0.4))
    rng = np.random.default_rng(seed)
    levels = [0.3] + list(np.round(rng.uniform(0.03, 1.5, 10), 3))
    out.append(_step_case(f"staircase seed {seed}", "staircase", levels))
    for f in (0.5, 1.0, 2.0, 5.0):
        t = np.arange(0.0, max(1.0, 2.0 / f) + 5e-4, 1e-3)
        out.append(_sampled(f"sine {f:g} Hz", "sine", t, 0.75 - 0.3 * np.cos(2 * np.pi * f * t)))
    for rate, (a, b) in ((1.0, (0.2, 1.4)), (3.0, (1.4, 0.2))):
        span = abs(b - a) / rate
        t = np.array([0.0, 0.2, 0.2 + span, 0.6 + span])
        out.append(_sampled(f"ramp {a:g} -> {b:g} at {rate:g} rad/s", "ramp", t, [a, a, b, b]))
    out.append(_pedal(rng, seed))
    hold_knock = {"disturbance.step_time": 0.5, "disturbance.step_kind": "knock"}
    out.append(
        _sampled(
            "knock at 0.8 rad",
            "knock",
            np.array([0.0, 1.1]),
            [0.8, 0.8],
            perturbation={**hold_knock, "disturbance.step_amplitude": -0.05},
        )
    )
    t = np.arange(0.0, 1.2 + 5e-4, 1e-3)
    out.append(
        _sampled(
            "unknown-input step on a 1 Hz sine",
            "knock",
            t,
            0.75 - 0.3 * np.cos(2 * np.pi * t),
            perturbation={
                "disturbance.step_time": 0.6,
                "disturbance.step_kind": "unknown-input",
                "disturbance.step_amplitude": 1e-3,
            },
        )
    )
    t = np.array([0.0, 2.5 - TICK, 2.5, 5.0 - TICK, 5.0, 6.5])
    out.append(
        _sampled(
            "paper pwm with knock",
            "pwm",
            t,
            [math.pi / 2] * 2 + [0.0] * 2 + [math.pi / 2] * 2,
            min_step=0.1,
            perturbation={
                **hold_knock,
                "disturbance.step_time": 6.0,
                "disturbance.step_amplitude": -0.05,
            },
        )
    )
    return out


def _pedal(rng, seed: int) -> Case:
    """A driver's pedal: random targets every 0.25-0.6 s through a 2nd-order 3 Hz filter."""
    dt, n = 1e-3, 3000
    target = np.empty(n)
    i, level = 0, 0.3
    while i < n:
        k = int(rng.uniform(0.25, 0.6) / dt)
        target[i : i + k] = level
        i += k
        level = float(rng.uniform(0.03, 1.4))
    w, z = 2 * np.pi * 3.0, 1.0
    x, v = target[0], 0.0
    angles = np.empty(n)
    for k in range(n):  # semi-implicit Euler of x'' = w^2 (r - x) - 2 z w x'
        v += dt * (w * w * (target[k] - x) - 2 * z * w * v)
        x += dt * v
        angles[k] = x
    return _sampled(f"pedal seed {seed}", "pedal", np.arange(n) * dt, angles)


def scenario(
    case: Case, controller: str = "ts-pdc", changes: dict | None = None, tuning: dict | None = None
) -> Scenario:
    """The scenario of ``case`` for ``controller``; ``changes`` alter the plant's physical
    parameters (the gains stay designed for dv-e5), ``tuning`` sets controller parameters."""
    from etv_bringup.run import with_controller

    plant = {**NOISE, "theta_init": case.theta_init, **case.perturbation, **(changes or {})}
    base = Scenario(
        name=case.name,
        duration=case.duration,
        sections={
            "plant": plant,
            "reference": {"kind": "csv", "csv_path": f"<{case.name}>"},
            "observer": {},
            "controller": dict(tuning or {}),
        },
    )
    return with_controller(base, controller)


@functools.lru_cache(maxsize=4096)
def floor(params: PhysicalParams, before: float, after: float) -> float:
    """The bang-bang floor of one move [s] (cached)."""
    return min_move_time(params, before, after)


def run_case(
    case: Case,
    controller: str = "ts-pdc",
    gains=None,
    changes: dict | None = None,
    floors: bool = True,
    tuning: dict | None = None,
) -> dict:
    """Figures of ``case`` under ``controller`` (see the module docstring); ``gains``:
    the T-S loop gains (designed for dv-e5 when None)."""
    if gains is None:
        from etv_design.synthesis import loop_gains

        gains = loop_gains("dv-e5")
    sc = scenario(case, controller, changes, tuning)
    sig = simulate(sc, gains, profile=case.profile)
    params = dataclasses.replace(sc.physical(), **(changes or {}))
    return figures(case, controller, sc, sig, params, floor if floors else None)


def figures(case: Case, controller: str, sc: Scenario, sig: dict, params, floor_of=floor) -> dict:
    """The figures of :func:`run_case` from the signals ``sig`` of ``case``'s scenario ``sc``
    on the plant ``params``; ``floor_of(params, before, after)`` gives a move's floor
    (None: no floors)."""
    t = sig["t"]
    ref, theta, u = sig[contract.REFERENCE], sig[contract.TRUTH_ANGLE], sig[contract.VOLTAGE]
    est = np.stack([sig[contract.ESTIMATE_ANGLE], sig[contract.ESTIMATE_VELOCITY]])
    tp = sc.perturbation_time
    stops = () if tp is None else (tp,)
    edges = []
    if case.min_step is not None:
        for r in edge_responses(t, theta, ref, min_step=case.min_step, stops=stops):
            fl = floor_of(params, r.before, r.after) if floor_of else None
            ratio = None if fl is None or r.settling_time is None else r.settling_time / fl
            edges.append(dict(dataclasses.asdict(r), step=r.step, floor=fl, ratio=ratio))
    steady = []
    if case.min_step is not None:
        cuts = list(find_edges(ref, case.min_step)) + ([int(round(tp * sc.rate_hz))] if tp else [])
        bounds = sorted({0, t.size, *cuts})
        for a, b in zip(bounds[:-1], bounds[1:]):
            w = steady_window(a, b, 1.0 / sc.rate_hz)
            if w is not None and a > 0:  # the first segment holds the start: no edge
                steady.append(np.abs(ref[w] - theta[w]))
    e = ref - theta
    track = t >= TRANSIENT
    finite = bool(np.all(np.isfinite(u)) and np.all(np.isfinite(est)))
    bad = np.flatnonzero(~np.all(np.isfinite(est), axis=0))
    rec = None
    if tp is not None:
        rec = recovery(t, e, tp, RECOVERY_BAND)
    return {
        "case": case.name,
        "group": case.group,
        "controller": controller,
        "edges": edges,
        "steady_mean": float(np.mean(np.concatenate(steady))) if steady else None,
        "steady_max": float(max(np.max(s) for s in steady)) if steady else None,
        "tracking_rms": float(np.sqrt(np.mean(e[track] ** 2))),
        "max_abs_u": float(np.max(np.abs(u[np.isfinite(u)]))) if np.isfinite(u).any() else None,
        "recovery": rec,
        "finite": finite,
        "fault_time": float(t[bad[0]]) if bad.size else None,
    }


BIG_EDGE = 0.3
"""[rad] edges at least this large are judged by settling time / floor, smaller ones by
the time they take beyond the floor."""


def is_big(step: float) -> bool:
    """``|step| >= BIG_EDGE``, up to rounding (0.6 - 0.3 is 0.29999999999999993)."""
    return abs(step) >= BIG_EDGE - 1e-9


GOALS = {
    "ratio_large_max": 1.15,  # edges >= BIG_EDGE: settling time / bang-bang floor
    "small_excess_max": 0.020,  # [s] smaller edges: settling time - floor
    "overshoot_band_max": 1.0,  # overshoot / settling band (2 % of the step or 1 mrad)
    "unsettled": 0,  # edges that never settle
    "steady_mean": 5e-4,  # [rad] mean |e| over the holds
    "steady_max": 1e-3,  # [rad] max |e| over the holds
    "recovery_time": 0.100,  # [s] back into the recovery band after a knock
    "finite": True,  # every command and estimate finite
    "sensor_fault": False,  # the residual monitor never latched
}
"""Issue 10's goals (T-S loop, each body against its own floor): figure -> upper bound
(flags: the value required). ``benchmarks/bench_envelope.py`` and ``etv-sweep`` judge by them."""
SINE_GOALS = {"sine 1 Hz": 5e-3, "sine 5 Hz": 15e-3}
"""[rad] tracking RMS goals of the sine cases that have one."""


def goals(case: Case) -> dict:
    """The :data:`GOALS` that apply to ``case`` (a tracking-RMS goal for the sines of
    :data:`SINE_GOALS`, recovery for the knocks)."""
    names = ["finite", "sensor_fault"]
    if case.min_step is not None:
        names += ["ratio_large_max", "small_excess_max", "overshoot_band_max", "unsettled"]
        names += ["steady_mean", "steady_max"]
    if case.group == "knock" and "knock" in case.name:
        names.append("recovery_time")
    out = {n: GOALS[n] for n in names}
    if case.name in SINE_GOALS:
        out["tracking_rms"] = SINE_GOALS[case.name]
    return out


def goal_figures(r: dict) -> dict:
    """A :func:`run_case` result as one value per goal figure (None: the case has none),
    with the worst settling ratio, overshoot [%] and max ``|u|`` beside them."""
    edges = r["edges"]
    ratios = [(is_big(e["step"]), e["ratio"]) for e in edges if e["ratio"] is not None]
    excess = [
        e["settling_time"] - e["floor"]
        for e in edges
        if not is_big(e["step"]) and e["ratio"] is not None
    ]
    rec = r["recovery"]
    return {
        "settling_ratio_max": max((q for _, q in ratios), default=None),
        "ratio_large_max": max((q for big, q in ratios if big), default=None),
        "small_excess_max": max(excess, default=None),
        "unsettled": sum(e["settling_time"] is None for e in edges) if edges else None,
        "overshoot_band_max": max(
            (e["overshoot_pct"] / 100 * abs(e["step"]) / e["band"] for e in edges), default=None
        ),
        "overshoot_pct_max": max((e["overshoot_pct"] for e in edges), default=None),
        "steady_mean": r["steady_mean"],
        "steady_max": r["steady_max"],
        "tracking_rms": r["tracking_rms"],
        "max_abs_u": r["max_abs_u"],
        "recovery_time": None
        if rec is None
        else (math.inf if rec["recovery_time"] is None else rec["recovery_time"]),
        "finite": r["finite"],
        "sensor_fault": r["fault_time"] is not None,
    }
