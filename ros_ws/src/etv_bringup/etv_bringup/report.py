"""``etv-report``: the paper reproduction report, generated from recorded bags.

Runs the paper's scenario once per control strategy (lockstep, every node in one
process), records each run to ``<bags-dir>/report-<strategy>/``, reads the bags
back, and writes ``docs/REPRODUCTION.md`` with PNG figures beside it
(``docs/figures/``): the paper's claims (section 4) next to what each strategy
measures, a verdict per claim, the head-to-head comparison, the physical
minimum-time floor, and the paper's published gains checked on its own model.

    etv-report                              # 10 s paper scenario, 3 runs, ~30 s
    etv-report --duration 1 --out /tmp/r/REPRODUCTION.md --bags-dir /tmp/r/bags

Verdict rule (stated in the report): a performance figure claimed for the
proposed method is *reproduced* when we measure it or better; a figure claimed for
the switched baseline is reproduced when our baseline is within a factor 1.5 of
it; a ratio between the two is reproduced when the measured ratio is at least
1/1.5 of the claimed one. Claims a run cannot decide are *not testable*.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from etv_core import contract
from etv_core.cli_exit import quiet_on_closed_pipe
from etv_core.text import plain

STRATEGIES = ("ts-pdc", "switched-uio", "pid")
LABELS = {
    "ts-pdc": "T-S PDC + NUIO (proposed)",
    "switched-uio": "switched UIO (baseline)",
    "pid": "PID + feedforward (industry)",
}
SHORT = {"ts-pdc": "T-S PDC + NUIO", "switched-uio": "switched UIO", "pid": "PID"}
TOLERANCE = 1.5
"""Factor within which a number claimed for a baseline, or a claimed ratio, counts as reproduced."""
REPRODUCED, NOT_REPRODUCED, NOT_TESTABLE = "reproduced", "not reproduced", "not testable"


class ReportError(RuntimeError):
    """The report cannot be generated (a run failed or a bag directory is not ours)."""


# --- measurements -------------------------------------------------------------------


@dataclass
class Measured:
    """Everything the report quotes about one strategy's bag."""

    strategy: str
    bag: Path
    metrics: dict
    duration: float
    edges: list = field(default_factory=list)  # dicts: time, before, after, settling...
    steady_abs_error: float | None = None  # mean |e| over the steady windows
    steady_max_error: float | None = None
    steady_std_error: float | None = None
    steady_voltage_std: float | None = None  # voltage ripple at rest
    mean_abs_velocity: float = math.nan
    max_abs_velocity: float = math.nan
    travel: float = math.nan  # total plate travel [rad]
    voltage_min: float = math.nan
    voltage_max: float = math.nan
    observer_rms: dict = field(default_factory=dict)  # angle/velocity, whole run
    observer_steady_rms: dict = field(default_factory=dict)
    perturbation: dict | None = None
    post_perturbation_abs_error: float | None = None
    iae: float = math.nan

    @property
    def settled_edges(self) -> list:
        return [e for e in self.edges if e["settling_time"] is not None]

    @property
    def max_settling(self) -> float | None:
        if not self.edges or len(self.settled_edges) != len(self.edges):
            return None
        return max(e["settling_time"] for e in self.edges)


def _segments(n: int, cuts) -> list[tuple[int, int]]:
    bounds = sorted({0, n, *[int(c) for c in cuts if 0 < c < n]})
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b - a >= 2]


def measure(strategy: str, bag_dir: Path) -> Measured:
    """Read one bag and compute the report's figures (on the recorded true angle)."""
    from etv_bag.bag_reader import read_bag
    from etv_bringup.metrics import (
        aligned_signals,
        bag_metrics,
        edge_responses,
        find_edges,
        steady_window,
        step_response,
    )

    bag = read_bag(bag_dir)
    m = bag_metrics(bag)
    t, sig = aligned_signals(bag)
    y = sig[m["angle_topic"]]
    ref = sig[contract.REFERENCE]
    u = sig[contract.VOLTAGE]
    n = t.size
    dt = float(t[1] - t[0]) if n > 1 else 1e-3
    out = Measured(strategy, Path(bag_dir), m, float(n * dt))
    e = ref - y
    edge_idx = list(find_edges(ref))
    if m["perturbation"] and m["perturbation"]["source"] != "recorded":
        # only the scenario's own perturbation counts (none within this run): segment the
        # edges without the stop bag_metrics took from a step it detected in d(t)
        m = dict(
            m,
            perturbation=None,
            edges=[dict(asdict(r), step=r.step) for r in edge_responses(t, y, ref)],
        )
    tp = m["perturbation"]["time"] if m["perturbation"] else None
    ip = int(round(tp / dt)) if tp is not None else None
    cuts = edge_idx + ([ip] if ip is not None else [])
    # the initial move from x0 to the first reference value is an edge of its own
    first_end = min([c for c in cuts if c > 0] + [n])
    span = float(np.ptp(ref)) or abs(float(ref[0] - y[0]))
    edges = []
    if abs(ref[0] - y[0]) > 0.05 * max(span, 1e-9):
        r0 = step_response(t[:first_end], y[:first_end], 0.0, float(y[0]), float(ref[0]))
        edges.append(
            {
                "time": 0.0,
                "before": float(y[0]),
                "after": float(ref[0]),
                "settling_time": r0.settling_time,
                "overshoot_pct": r0.overshoot_pct,
                "steady_state_error": r0.steady_state_error,
                "initial": True,
            }
        )
    edges += [dict(ed, initial=False) for ed in m["edges"]]
    out.edges = edges
    windows = [
        (w.start, w.stop)
        for w in (steady_window(a, b, dt) for a, b in _segments(n, cuts))
        if w is not None
    ]
    if windows:
        idx = np.concatenate([np.arange(a, b) for a, b in windows])
        out.steady_abs_error = float(np.mean(np.abs(e[idx])))
        out.steady_max_error = float(np.max(np.abs(e[idx])))
        out.steady_std_error = float(np.mean([np.std(e[a:b]) for a, b in windows]))
        out.steady_voltage_std = float(np.mean([np.std(u[a:b]) for a, b in windows]))
        for key, est, truth in (
            ("angle", contract.ESTIMATE_ANGLE, contract.TRUTH_ANGLE),
            ("velocity", contract.ESTIMATE_VELOCITY, contract.TRUTH_VELOCITY),
        ):
            if est in sig and truth in sig:
                err = sig[est][idx] - sig[truth][idx]
                out.observer_steady_rms[key] = float(np.sqrt(np.mean(err * err)))
        if ip is not None:
            post = [(a, b) for a, b in windows if a >= ip]
            if post:
                a, b = post[0]
                out.post_perturbation_abs_error = float(np.mean(np.abs(e[a:b])))
    if contract.TRUTH_VELOCITY in sig:
        w = sig[contract.TRUTH_VELOCITY]
        out.mean_abs_velocity = float(np.mean(np.abs(w)))
        out.max_abs_velocity = float(np.max(np.abs(w)))
        out.travel = float(np.sum(np.abs(w)) * dt)
    out.voltage_min, out.voltage_max = float(np.min(u)), float(np.max(u))
    out.observer_rms = {k: v["rms"] for k, v in (m["observer"] or {}).items()}
    out.perturbation = m["perturbation"]
    out.iae = m["tracking"]["iae"] if m["tracking"] else math.nan
    return out


def edge_floors(params_name: str, edges_by_strategy: dict) -> dict:
    """Bang-bang minimum move time per distinct (before, after) reference edge."""
    from etv_bringup.summary import edge_floor

    floors = {}
    for edges in edges_by_strategy.values():
        for ed in edges:
            key = _edge_key(ed)
            if key not in floors:
                floors[key] = edge_floor(params_name, ed["before"], ed["after"])
    return floors


def _edge_key(ed) -> tuple:
    # initial moves start from each run's own first angle; key them by the nominal x0
    return (
        round(ed["before"], 3) if ed.get("initial") else round(ed["before"], 6),
        round(ed["after"], 6),
        bool(ed.get("initial")),
    )


# --- physical facts quoted by the verdicts -----------------------------------------


def physical_facts(params_name: str) -> dict:
    """Voltages the paper's claims run into, for the plant set and for the paper's Table 1."""
    from etv_core.parameters import PhysicalParams, as_parameter_set

    p = as_parameter_set(params_name)
    facts = {}
    if isinstance(p, PhysicalParams):
        top = math.pi / 2
        spring = p.m1 * (top - p.theta0) + p.D
        facts["raise_to_top_v"] = p.R / p.Kt * (spring + p.Fs)  # move up at pi/2 (quasi-static)
        facts["hold_top_v"] = p.R / p.Kt * max(spring - p.Fs, 0.0)
        facts["spring_top_v"] = p.R / p.Kt * spring
        facts["gear_ratio"] = p.gear_ratio
    r = p.reduced()
    facts["friction_step_v"] = r.mu / abs(r.b)
    paper = as_parameter_set("paper-table1").reduced()
    facts["paper_leave_limp_home_v"] = paper.lam / abs(paper.b)
    return facts


# --- claims and verdicts -----------------------------------------------------------


@dataclass
class Claim:
    what: str
    paper: str
    values: dict  # strategy -> formatted measurement
    verdict: str
    reason: str


def _f(v, unit: str = "", digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if v == 0:
        return f"0 {unit}".strip()
    mag = abs(v)
    s = f"{v:.{digits}g}" if 1e-3 <= mag < 1e4 else f"{v:.{max(digits - 1, 1)}e}"
    return f"{s} {unit}".strip()


def _settle_str(m: Measured) -> str:
    if not m.edges:
        return "no edge"
    if m.max_settling is None:
        unsettled = len(m.edges) - len(m.settled_edges)
        return f"{unsettled} of {len(m.edges)} edges unsettled"
    return f"max {_f(m.max_settling, 's')}"


def claims(ms: dict[str, Measured], floors: dict, facts: dict, ev) -> list[Claim]:
    ts, sw = ms["ts-pdc"], ms["switched-uio"]
    out = []
    vals = {k: _settle_str(m) for k, m in ms.items()}
    fl = [f for f in floors.values() if f]
    floor_txt = f"{min(fl):.3f}-{max(fl):.3f} s" if fl else "-"

    # 1. T-S settling 0.25 s
    if ts.max_settling is None:
        v, why = (
            NOT_TESTABLE if not ts.edges else NOT_REPRODUCED,
            ("no reference edge in this run" if not ts.edges else "an edge did not settle"),
        )
    elif ts.max_settling <= 0.25:
        v, why = (
            REPRODUCED,
            (
                f"every edge settles (2 % band) within {ts.max_settling:.3f} s "
                f"<= 0.25 s; the supply-limited floor is {floor_txt}"
            ),
        )
    else:
        v, why = NOT_REPRODUCED, f"slowest edge {ts.max_settling:.3f} s > 0.25 s"
    out.append(Claim("Settling time, T-S fuzzy control (2 % band)", "0.25 s", vals, v, why))

    # 2. switched 2.5 s with fluctuations
    if sw.max_settling is None:
        v, why = (
            NOT_TESTABLE,
            (
                "no reference edge in this run"
                if not sw.edges
                else "an edge did not settle before the next edge or the run's end"
            ),
        )
    elif sw.max_settling >= 2.5 / TOLERANCE:
        v, why = REPRODUCED, f"slowest edge {sw.max_settling:.3f} s"
    else:
        v, why = (
            NOT_REPRODUCED,
            (
                f"our switched-UIO baseline settles within {sw.max_settling:.3f} s, "
                f"{2.5 / sw.max_settling:.0f}x faster than claimed: with the same decay rate, the "
                f"same 12 V supply and the same integrator as the T-S loop, every strategy "
                f"saturates on a pi/2 step and arrives near the bang-bang floor ({floor_txt}); "
                f"2.5 s is a property of the paper's (unpublished) switched design, not of "
                f"switching between two linear models"
            ),
        )
    out.append(
        Claim(
            "Settling time, switched-system UIO control",
            "2.5 s (with noise fluctuations)",
            vals,
            v,
            why,
        )
    )

    # 3. ratio
    if ts.max_settling and sw.max_settling:
        ratio = sw.max_settling / ts.max_settling
        v = REPRODUCED if ratio >= 10 / TOLERANCE else NOT_REPRODUCED
        why = f"measured switched / T-S = {ratio:.2f} (claimed 10)" + (
            "" if v == REPRODUCED else "; the T-S loop is not meaningfully faster"
        )
    else:
        v, why = NOT_TESTABLE, "needs settled edges in both runs"
        ratio = None
    out.append(
        Claim(
            "T-S settles faster than switched",
            "10x (0.25 vs 2.5 s)",
            {k: "" for k in ms} | {"ts-pdc": _f(ratio, "x") if ratio else "-"},
            v,
            why,
        )
    )

    # 4. velocity
    vals = {
        k: f"mean {_f(m.mean_abs_velocity, 'rad/s')}, peak {_f(m.max_abs_velocity, 'rad/s')}"
        for k, m in ms.items()
    }
    expect = ts.travel / ts.duration if ts.duration else math.nan
    lo, hi = 1.0295 / TOLERANCE, 1.0295 * TOLERANCE
    if lo <= ts.mean_abs_velocity <= hi:
        v, why = REPRODUCED, f"mean |velocity| {ts.mean_abs_velocity:.3f} rad/s"
    else:
        each = ", ".join(f"{SHORT[k]} {m.mean_abs_velocity:.3f}" for k, m in ms.items())
        v, why = (
            NOT_REPRODUCED,
            (
                f"mean |plate velocity| {ts.mean_abs_velocity:.3f} rad/s. It is fixed by the "
                f"reference, not by the controller: total travel / duration = "
                f"{ts.travel:.2f} rad / {ts.duration:g} s = {expect:.3f} rad/s for every strategy "
                f"that tracks the PWM ({each}); "
                f"1.0295 rad/s would need {1.0295 / expect:.2f}x the travel. On the motor side "
                f"(gear ratio {facts.get('gear_ratio', float('nan')):g}) it would be "
                f"{ts.mean_abs_velocity * facts.get('gear_ratio', float('nan')):.1f} rad/s. "
                f"The paper "
                f"does not say which velocity or window it averages"
            ),
        )
    out.append(Claim("Rotor angular velocity, T-S (average)", "+-1.0295 rad/s", vals, v, why))

    # 5. voltage range
    vals = {k: f"{m.voltage_min:+.2f} .. {m.voltage_max:+.2f} V" for k, m in ms.items()}
    if ts.voltage_min >= -2.7 * TOLERANCE and ts.voltage_max <= 1.6 * TOLERANCE:
        v, why = REPRODUCED, "command within the claimed range"
    else:
        raise_v = facts.get("raise_to_top_v")
        why = (
            f"the T-S command spans {ts.voltage_min:+.1f} .. {ts.voltage_max:+.1f} V (the "
            f"12 V supply: a 0.25 s pi/2 move needs it). No controller can stay within "
            f"1.6 V on this plant: moving the plate up at pi/2 against spring, preload and "
            f"Coulomb friction takes R/Kt (m1 (pi/2 - theta0) + D + Fs) = "
            f"{raise_v:.2f} V even quasi-statically. With the paper's own Table 1 the plate "
            f"cannot leave limp-home below lam/|b| = "
            f"{facts['paper_leave_limp_home_v']:.0f} V"
            if raise_v is not None
            else "command outside the claimed range"
        )
        v = NOT_REPRODUCED
    out.append(Claim("ECU output voltage, T-S", "-2.7 V .. 1.6 V", vals, v, why))

    # 6-8. steady-state tracking error
    vals = {
        k: (
            f"mean {_f(m.steady_abs_error, 'rad')}, max {_f(m.steady_max_error, 'rad')}"
            if m.steady_abs_error is not None
            else "-"
        )
        for k, m in ms.items()
    }
    if ts.steady_abs_error is None:
        v, why = NOT_TESTABLE, "no steady window in this run"
    elif ts.steady_abs_error <= 40e-3:
        v, why = (
            REPRODUCED,
            (
                f"mean |y_d - theta| over the steady-state windows "
                f"{ts.steady_abs_error:.2e} rad <= 4e-2 rad (and the maximum "
                f"{ts.steady_max_error:.2e} rad)"
            ),
        )
    else:
        v, why = NOT_REPRODUCED, f"mean {ts.steady_abs_error:.3g} rad > 4e-2 rad"
    out.append(Claim("Steady-state tracking error, T-S (average)", "+-40e-3 rad", vals, v, why))
    if sw.steady_abs_error is None:
        v, why = NOT_TESTABLE, "no steady window in this run"
    elif sw.steady_abs_error >= 0.4 / TOLERANCE:
        v, why = REPRODUCED, f"mean {sw.steady_abs_error:.3g} rad"
    else:
        v, why = (
            NOT_REPRODUCED,
            (
                f"our switched-UIO baseline holds {sw.steady_abs_error:.2e} rad on average "
                f"(max {sw.steady_max_error:.2e} rad), {0.4 / sw.steady_abs_error:.0f}x less than "
                f"claimed: its integrator removes the offset its linear models leave; what remains "
                f"is stick-slip hunting within the friction band, not +-0.4 rad (a quarter of the "
                f"travel)"
            ),
        )
    out.append(
        Claim("Steady-state tracking error, switched (average)", "+-40e-2 rad", vals, v, why)
    )
    if ts.steady_abs_error and sw.steady_abs_error:
        ratio = sw.steady_abs_error / ts.steady_abs_error
        v = REPRODUCED if ratio >= 10 / TOLERANCE else NOT_REPRODUCED
        why = (
            f"measured switched / T-S = {ratio:.1f} (claimed 10): the T-S law's friction "
            f"and preload feedforward and the NUIO's model of the offsets leave less error "
            f"than the linear modes"
            if ratio >= 1
            else f"measured switched / T-S = {ratio:.2f}: the baseline is better"
        )
    else:
        v, why, ratio = NOT_TESTABLE, "needs steady windows in both runs", None
    out.append(
        Claim(
            "T-S reduces the steady-state error vs switched",
            "10x",
            {k: "" for k in ms} | {"ts-pdc": _f(ratio, "x") if ratio else "-"},
            v,
            why,
        )
    )

    # 9. perturbation
    def pert(m):
        p = m.perturbation
        if not p:
            return "-"
        rec = p["recovery_time"]
        return (
            f"peak {p['peak_abs_error']:.3f} rad, back in band in "
            + (f"{rec * 1e3:.0f} ms" if rec is not None else "never")
            + (
                f", then {_f(m.post_perturbation_abs_error, 'rad')}"
                if m.post_perturbation_abs_error is not None
                else ""
            )
        )

    vals = {k: pert(m) for k, m in ms.items()}
    p = ts.perturbation
    if not p:
        v, why = NOT_TESTABLE, "the run ends before the perturbation at t = 6 s"
    elif (
        p["recovery_time"] is not None
        and p["recovery_time"] <= 0.25
        and (ts.post_perturbation_abs_error is None or ts.post_perturbation_abs_error <= 40e-3)
    ):
        v, why = (
            REPRODUCED,
            (
                f"the plate is back within {p['band']:.3f} rad (absolute) "
                f"{p['recovery_time'] * 1e3:.0f} ms after the knock"
            ),
        )
    else:
        v, why = NOT_REPRODUCED, "no recovery within 0.25 s"
    out.append(
        Claim(
            "Step perturbation at t = 6 s (here a knock, a torque pulse): good tracking, "
            "small error",
            "qualitative (fig. 8)",
            vals,
            v,
            why,
        )
    )

    # 10. observer
    vals = {
        k: (
            f"angle {_f(m.observer_steady_rms.get('angle'), 'rad')}, velocity "
            f"{_f(m.observer_steady_rms.get('velocity'), 'rad/s')} RMS (steady)"
        )
        for k, m in ms.items()
    }
    ta, tv = ts.observer_steady_rms.get("angle"), ts.observer_steady_rms.get("velocity")
    why = (
        "the paper gives no number, and e(t) -> 0 assumes an exact model and a noiseless "
        "sensor. Measured: the NUIO's angle error stays at the sensor's noise and "
        f"quantisation level ({_f(ta, 'rad')} RMS); its velocity error is "
        f"{_f(tv, 'rad/s')} RMS in steady state ({_f(ts.observer_rms.get('velocity'), 'rad/s')}"
        " over the whole run, moves included)"
    )
    out.append(
        Claim(
            "NUIO: estimation error converges to 0, invariant to d(t)",
            "qualitative (Theorems 3-4)",
            vals,
            NOT_TESTABLE,
            why,
        )
    )

    # 11-12. the paper's published numbers on its own model
    unstable = [i + 1 for i, s in enumerate(ev.stabilising) if not s]
    violated = [c.name for c in ev.lmi24 + ev.lmi25 if not c.passed]
    out.append(
        Claim(
            "Published K_TS,1..4 with X1 (35) satisfy Theorem 2 (24)-(25)",
            "yes (section 4)",
            {k: "" for k in ms}
            | {"ts-pdc": f"{len(violated)} of {len(ev.lmi24) + len(ev.lmi25)} LMIs violated"},
            REPRODUCED if not violated else NOT_REPRODUCED,
            (
                f"on the paper's own model (Table 1, its T-S folding) every one of (24)-(25) is "
                f"violated with X1 (35) (largest eigenvalue "
                f"{max(c.max_eig for c in ev.lmi24):.3g}); A_i - B K_TS,i is unstable for "
                f"rule(s) {unstable} with u = -K x (and with u = +K x)"
                if violated
                else "all LMIs hold"
            ),
        )
    )
    worst33 = float(np.max(ev.lmi33_best))
    out.append(
        Claim(
            "X2 (36) certifies the NUIO, Theorem 3 (33)",
            "yes (section 4)",
            {k: "" for k in ms} | {"ts-pdc": f"best max eig {worst33:.3g}"},
            REPRODUCED if worst33 < 0 else NOT_REPRODUCED,
            (
                f"with E forced by E C D = -D, observer gains exist that make (33) hold with the "
                f"published X2 for every rule (largest eigenvalue at best {worst33:.3g} < 0); the "
                f"paper does not publish those gains, so only their existence is checked"
                if worst33 < 0
                else "no observer gain satisfies (33) with the published X2"
            ),
        )
    )
    return out


# --- head to head ------------------------------------------------------------------

HEAD_TO_HEAD = (
    # key, label, unit, smaller is better
    ("max_settling", "settling time, slowest edge", "s"),
    ("mean_settling", "settling time, mean over edges", "s"),
    ("max_overshoot", "overshoot, largest", "%"),
    ("steady_abs_error", "steady-state |e|, mean", "rad"),
    ("steady_max_error", "steady-state |e|, max", "rad"),
    ("steady_voltage_std", "voltage ripple at rest (std)", "V"),
    ("iae", "IAE over the run", "rad s"),
    ("recovery", "perturbation recovery time", "s"),
    ("obs_velocity", "velocity estimate error, RMS (steady)", "rad/s"),
    ("obs_velocity_all", "velocity estimate error, RMS (whole run)", "rad/s"),
)


def _h2h_value(m: Measured, key: str):
    if key == "max_settling":
        return m.max_settling
    if key == "mean_settling":
        s = [e["settling_time"] for e in m.settled_edges]
        return float(np.mean(s)) if s and len(s) == len(m.edges) else None
    if key == "max_overshoot":
        return max((e["overshoot_pct"] for e in m.edges), default=None)
    if key == "recovery":
        return m.perturbation["recovery_time"] if m.perturbation else None
    if key == "obs_velocity":
        return m.observer_steady_rms.get("velocity")
    if key == "obs_velocity_all":
        return m.observer_rms.get("velocity")
    return getattr(m, key)


OWN_OBSERVER = ("ts-pdc", "switched-uio")
"""The PID does not use an estimate: its observer rows show the (unused) NUIO, not ranked."""


def head_to_head(ms: dict[str, Measured]) -> list[dict]:
    rows = []
    for key, label, unit in HEAD_TO_HEAD:
        vals = {k: _h2h_value(m, key) for k, m in ms.items()}
        ranked = OWN_OBSERVER if key.startswith("obs_") else tuple(ms)
        known = {
            k: v for k, v in vals.items() if k in ranked and v is not None and math.isfinite(v)
        }
        best = min(known, key=lambda k: known[k]) if known else None
        ts = known.get("ts-pdc")
        others = {k: v for k, v in known.items() if k != "ts-pdc"}
        if ts is None or not others:
            outcome = "-"
        else:
            rival = min(others, key=lambda k: others[k])
            rv = others[rival]
            tie = abs(ts - rv) <= 0.05 * max(abs(ts), abs(rv), 1e-12)
            if tie:
                outcome = f"tie with {SHORT[rival]} (within 5 %)"
            elif ts < rv:
                outcome = (
                    f"T-S better ({rv / ts:.2g}x vs {SHORT[rival]})"
                    if ts > 0
                    else f"T-S better (vs {SHORT[rival]})"
                )
            else:
                outcome = (
                    f"{SHORT[rival]} better ({ts / rv:.2g}x)"
                    if rv > 0
                    else f"{SHORT[rival]} better"
                )
        rows.append(
            {
                "key": key,
                "label": label,
                "unit": unit,
                "values": vals,
                "best": best,
                "outcome": outcome,
            }
        )
    return rows


# --- figures -----------------------------------------------------------------------


def write_figures(ms: dict[str, Measured], fig_dir: Path) -> list[Path]:
    """Overlay figures of every strategy (the three of ``plots.plot_compare`` and four more)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from etv_bag.bag_reader import read_bag
    from etv_bringup.metrics import aligned_signals
    from etv_bringup.plots import plot_compare

    fig_dir.mkdir(parents=True, exist_ok=True)
    bags = [read_bag(m.bag) for m in ms.values()]
    labels = [LABELS[k] for k in ms]
    paths = plot_compare(bags, labels, fig_dir)
    runs = [aligned_signals(b) for b in bags]

    styles = {
        "ts-pdc": {"lw": 1.6, "zorder": 3},
        "switched-uio": {"lw": 1.0, "ls": "--"},
        "pid": {"lw": 1.0, "ls": "-."},
    }

    def panel(name, title, ylabel, pick, window=None, ref=False, only=None):
        fig, ax = plt.subplots(figsize=(8, 4), dpi=100)
        ax.set_title(title)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        for key, (t, sig), label in zip(ms, runs, labels):
            if only is not None and key not in only:
                continue
            sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
            v = pick(sig)
            if v is not None:
                ax.plot(t[sel], v[sel], label=label, **styles.get(key, {"lw": 1.0}))
        if ref:
            t, sig = runs[0]
            sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
            ax.plot(t[sel], sig[contract.REFERENCE][sel], "k--", lw=0.8, label="reference")
        if ax.lines:
            ax.legend(loc="best", fontsize="small")
        fig.tight_layout()
        path = fig_dir / name
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)

    def truth(sig):
        return sig.get(contract.TRUTH_ANGLE, sig[contract.ANGLE])

    panel(
        "compare_velocity.png",
        "plate angular velocity (true)",
        "velocity [rad/s]",
        lambda s: s.get(contract.TRUTH_VELOCITY),
    )
    panel(
        "compare_observer_error.png",
        r"velocity estimate error $\hat\omega - \omega$",
        "error [rad/s]",
        lambda s: (
            (s[contract.ESTIMATE_VELOCITY] - s[contract.TRUTH_VELOCITY])
            if contract.TRUTH_VELOCITY in s
            else None
        ),
        only=OWN_OBSERVER,
    )
    dur = min(r[0][-1] for r in runs) if runs else 0.0
    edges = [e["time"] for e in next(iter(ms.values())).edges if not e.get("initial")]
    t_edge = edges[0] if edges else 0.0
    panel(
        "compare_edge_zoom.png",
        f"response to the reference edge at t = {t_edge:g} s (true angle)",
        "angle [rad]",
        truth,
        (t_edge - 0.02, min(t_edge + 0.25, dur)),
        ref=True,
    )
    tp = next((m.perturbation["time"] for m in ms.values() if m.perturbation), None)
    if tp is not None:
        panel(
            "compare_perturbation.png",
            f"step perturbation at t = {tp:g} s (true angle)",
            "angle [rad]",
            truth,
            (tp - 0.02, min(tp + 0.2, dur)),
            ref=True,
        )
    return paths


# --- markdown ----------------------------------------------------------------------


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(base).resolve())).as_posix()


def discussion(ms: dict[str, Measured], floors: dict, facts: dict) -> list[str]:
    """The head-to-head in sentences, each built from the measured numbers."""
    out = []
    settle = {k: m.max_settling for k, m in ms.items() if m.max_settling is not None}
    fl = [f for f in floors.values() if f]
    if len(settle) == len(ms) and fl:
        spread = (max(settle.values()) - min(settle.values())) * 1e3
        out.append(
            f"* **Large moves are supply-limited.** Every strategy saturates at +-12 V on a "
            f"pi/2 step; the slowest-edge settling times "
            f"({', '.join(f'{SHORT[k]} {v:.3f} s' for k, v in settle.items())}) lie within "
            f"{spread:.0f} ms of each other and near the bang-bang floor "
            f"({min(fl):.3f}-{max(fl):.3f} s), so no method can win much there."
        )
    ts, sw = ms["ts-pdc"], ms["switched-uio"]
    if ts.steady_abs_error and sw.steady_abs_error:
        out.append(
            f"* **Near the target the model matters.** The T-S law cancels the spring and the "
            f"preload of its offset model at the reference (friction, set-valued at rest, is "
            f"left to its feedback and integrator) and the NUIO models the offsets too; the "
            f"switched linear modes know neither, so the plate sticks off target until the "
            f"integrator winds through the friction band: steady |e| "
            f"{ts.steady_abs_error:.2e} rad (T-S) against {sw.steady_abs_error:.2e} rad "
            f"(switched), {sw.steady_abs_error / ts.steady_abs_error:.1f}x. The PID, with "
            f"feedforward of the spring, the preload and the Coulomb friction, holds "
            f"{ms['pid'].steady_abs_error:.2e} rad."
        )
    step_v = facts.get("friction_step_v")
    if (
        ts.steady_voltage_std is not None
        and step_v
        and facts.get("ts_membership") == "crisp"
        and ts.steady_voltage_std > 0.5 * step_v
    ):
        out.append(
            f"* **The price of the T-S friction feedforward is voltage ripple at rest**: "
            f"{ts.steady_voltage_std:.2f} V std against {sw.steady_voltage_std:.2f} V "
            f"(switched) and {ms['pid'].steady_voltage_std:.2f} V (PID). It is the friction "
            f"compensation at rest, (mu/b) sat(e / friction band) with mu/b = {step_v:.2f} V "
            f"over a band about the sensor's resolution: the sensor's noise and quantisation "
            f"move it while the plate is held, the price of holding the plate within half a "
            f"milliradian instead of the 4 mrad the feedback alone leaves in the friction band "
            f"(docs/CONTROL.md)."
        )
    if ts.observer_steady_rms.get("velocity") and sw.observer_steady_rms.get("velocity"):
        a, b = ts.observer_steady_rms["velocity"], sw.observer_steady_rms["velocity"]
        out.append(
            f"* **Estimation**: the NUIO's velocity error at rest is {a:.3g} rad/s RMS against "
            f"{b:.3g} rad/s for the switched UIO ({b / a:.0f}x): the UIO's linear modes "
            f"miss the preload and friction, which enter the velocity equation outside the "
            f"decoupled direction E, so their mismatch shows in the estimate."
        )
    return out


def render(
    ms: dict[str, Measured],
    scenario,
    floors: dict,
    facts: dict,
    ev,
    figures: list,
    out: Path,
    command: str,
    designs: dict,
) -> str:
    from etv_design.paper_gains import report as paper_report

    cl = claims(ms, floors, facts, ev)
    h2h = head_to_head(ms)
    lines = [
        "# Reproduction report: Gritli et al., IJCCC 13(5) 2018, section 4",
        "",
        f"Generated by `{command}` from the bags it recorded; do not edit by hand. The design "
        "of the baselines is in [BASELINES.md](BASELINES.md), the T-S/NUIO design in "
        "[DESIGN_LMI.md](DESIGN_LMI.md).",
        "",
        f"**Scenario** `{scenario.name}`: {scenario.description}; {scenario.duration:g} s at "
        f"{scenario.rate_hz:g} Hz, seed {scenario.seed}, plant `{scenario.params}` (the physical "
        "set: the paper's Table 1 is not a usable plant), lockstep, every node in one process. "
        "Angles are the plant's true plate angle (`/etv/truth/angle`); errors are `y_d - theta`.",
        "",
        "| strategy | `etv-run --controller` | bag |",
        "| --- | --- | --- |",
    ]
    for k, m in ms.items():
        lines.append(f"| {LABELS[k]} | `{k}` | `{m.bag}` |")
    lines += [
        "",
        "**Verdict rule.** A figure claimed for the proposed method is *reproduced* when we "
        "measure it or better; a figure claimed for the switched baseline is reproduced when our "
        f"baseline is within a factor {TOLERANCE:g} of it (as bad as claimed); a claimed ratio "
        f"is reproduced when the measured one is at least 1/{TOLERANCE:g} of it; *not testable* "
        "when the paper gives no number to test or the run cannot decide. Steady state means "
        "the last third of every segment of at least 0.3 s between reference edges and the "
        "perturbation (etv_bringup.metrics.steady_window); settling bands are 2 % of the step "
        "or 1 mrad, whichever is larger; the recovery band after the knock is 4 mrad, absolute.",
        "",
        "## The paper's claims against our measurements",
        "",
        "| claim | paper | " + " | ".join(SHORT[k] for k in ms) + " | verdict |",
        "| --- | --- | " + " | ".join("---" for _ in ms) + " | --- |",
    ]
    for c in cl:
        lines.append(
            f"| {c.what} | {c.paper} | "
            + " | ".join(c.values.get(k, "") or " " for k in ms)
            + f" | **{c.verdict}** |"
        )
    # physical floor row
    floor_cells = []
    for m in ms.values():
        ratios = [
            e["settling_time"] / floors[_edge_key(e)]
            for e in m.edges
            if e["settling_time"] is not None and floors.get(_edge_key(e))
        ]
        floor_cells.append(
            f"settling / floor {min(ratios):.2f}-{max(ratios):.2f}" if ratios else "-"
        )
    fl = [f for f in floors.values() if f]
    lines.append(
        "| Physical minimum-time floor (bang-bang at 12 V, `min_move_time`) | - | "
        + " | ".join(floor_cells)
        + f" | floor {min(fl):.3f}-{max(fl):.3f} s |"
        if fl
        else "| Physical minimum-time floor | - | "
        + " | ".join("-" for _ in ms)
        + " | not testable (no edge) |"
    )
    lines += ["", "Reasons, claim by claim:", ""]
    for c in cl:
        lines.append(f"* **{c.what}** ({c.verdict}): {c.reason}.")
    lines += [
        "* **Physical floor**: the time a one-switch bang-bang at the full supply needs to move "
        "the plate between the two angles and arrive at rest; no controller limited to 12 V "
        "can arrive sooner. Settling into the 2 % band can come slightly before arrival, so a "
        "ratio a little below 1 is possible.",
        "",
        "## Where the proposed method beats the baselines, and where it does not",
        "",
        "| figure | " + " | ".join(SHORT[k] for k in ms) + " | outcome for T-S |",
        "| --- | " + " | ".join("---" for _ in ms) + " | --- |",
    ]
    for r in h2h:
        cells = []
        for k in ms:
            v = r["values"][k]
            s = _f(v, r["unit"]) if v is not None else "-"
            if r["key"].startswith("obs_") and k not in OWN_OBSERVER and v is not None:
                s += " (NUIO, unused)"
            cells.append(f"**{s}**" if k == r["best"] else s)
        lines.append(f"| {r['label']} | " + " | ".join(cells) + f" | {r['outcome']} |")
    wins = [r["label"] for r in h2h if r["outcome"].startswith("T-S better")]
    losses = [
        r["label"]
        for r in h2h
        if r["outcome"] != "-" and not r["outcome"].startswith(("T-S better", "tie"))
    ]
    ties = [r["label"] for r in h2h if r["outcome"].startswith("tie")]
    lines += ["", "Bold: the best of the three. In words:", ""]
    lines.append("* **T-S better**: " + ("; ".join(wins) if wins else "nothing") + ".")
    lines.append("* **a baseline better**: " + ("; ".join(losses) if losses else "nothing") + ".")
    lines.append("* **ties (within 5 %)**: " + ("; ".join(ties) if ties else "none") + ".")
    lines += ["", *discussion(ms, floors, facts), "", "## Reference edges"]
    lines += [
        "",
        "| strategy | edge [s] | from -> to [rad] | settling [s] | floor [s] | settling / floor | "
        "overshoot [%] | steady error [rad] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k, m in ms.items():
        for e in m.edges:
            f = floors.get(_edge_key(e))
            st = e["settling_time"]
            lines.append(
                f"| {SHORT[k]} | {e['time']:.3f}{' (x0)' if e.get('initial') else ''} | "
                f"{e['before']:.4f} -> {e['after']:.4f} | {_f(st)} | {_f(f)} | "
                f"{_f(st / f) if st is not None and f else '-'} | {e['overshoot_pct']:.3f} | "
                f"{e['steady_state_error']:+.2e} |"
            )
    lines += ["", "## Figures", ""]
    captions = {
        "compare_angle.png": "Plate angle (measured) of every strategy against the reference "
        "(after the paper's fig. 4).",
        "compare_tracking_error.png": "Tracking error y_d - y (after fig. 5).",
        "compare_voltage.png": "Voltage command (after fig. 6).",
        "compare_velocity.png": "True plate velocity (after fig. 7).",
        "compare_observer_error.png": "Velocity estimation error of the two observers: the "
        "NUIO (T-S) and the switched UIO (the PID uses none).",
        "compare_edge_zoom.png": "Zoom on one reference edge.",
        "compare_perturbation.png": (
            "Zoom on the knock at t = 6 s (the paper's step perturbation, after fig. 8)."
        ),
    }
    for p in figures:
        lines += [f"![{p.name}]({_rel(p, out.parent)})", "", captions.get(p.name, ""), ""]
    lines += [
        "## The paper's published gains on its own model",
        "",
        "`etv_design.paper_gains.evaluate_paper_numbers()` on the `paper-table1` set and "
        "the paper's T-S folding (the model the numbers were published for):",
        "",
        "```",
        paper_report(ev),
        "```",
        "",
        "## The baselines as run (designed at start-up from the parameter set)",
        "",
        "```",
        designs["switched"],
        "",
        designs["pid"],
        "```",
        "",
        "## Reproduce",
        "",
        "```",
        command,
        "```",
        "",
    ]
    return "\n".join(lines)


def _pid_summary(params_name: str) -> str:
    from etv_design.pid_design import design_pid

    d = design_pid(params_name)
    poles = ", ".join(
        f"{z.real:.4g}" + (f"{z.imag:+.3g}j" if abs(z.imag) > 1e-3 * abs(z) else "")
        for z in d.closed_loop_poles()
    )
    return (
        f"PID for {params_name}: triple pole at -{d.omega:g} rad/s (poles {poles}); "
        f"kp = {d.kp:.5g} V/rad, ki = {d.ki:.5g} V/(rad s), kd = {d.kd:.5g} V s/rad, "
        f"Tf = {d.tf * 1e3:.4g} ms, setpoint weight {d.setpoint_weight:.4g}; feedforward "
        f"hold at pi/2 {d.feedforward(math.pi / 2):.3f} V, at 0 {d.feedforward(0.0):.3f} V, "
        f"friction compensation {d.mu / d.b:.3f} V"
    )


# --- driver ------------------------------------------------------------------------


@dataclass
class ReportResult:
    markdown: Path
    figures: list
    bags: dict
    claims: list
    measured: dict


def _clear_bag_dir(path: Path) -> None:
    """Remove a previous report bag (only if it looks like one of ours)."""
    if not path.exists():
        return
    entries = list(path.iterdir())
    if not entries:
        return
    if not (path / "metadata.yaml").exists() and not any(p.suffix == ".mcap" for p in entries):
        raise ReportError(f"{path} exists and is not a bag; choose another --bags-dir")
    shutil.rmtree(path)


def generate(
    scenario_name: str = "paper",
    duration: float | None = None,
    seed: int | None = None,
    bags_dir: Path = Path("bags"),
    out: Path = Path("docs/REPRODUCTION.md"),
    figures_dir: Path | None = None,
    domain_id: int = 0,
    progress: bool = True,
    command: str | None = None,
    strategies=STRATEGIES,
) -> ReportResult:
    """Run every strategy, measure the bags, write the markdown and the figures."""
    from etv_bringup.run import run, with_controller
    from etv_bringup.scenario import load_scenario
    from etv_design.paper_gains import evaluate_paper_numbers
    from etv_design.switched_design import design_switched

    if tuple(strategies) != STRATEGIES:
        raise ReportError(f"the report compares exactly {', '.join(STRATEGIES)}")
    base = load_scenario(scenario_name).with_overrides(duration, seed)
    bags_dir, out = Path(bags_dir), Path(out)
    figures_dir = Path(figures_dir) if figures_dir is not None else out.parent / "figures"
    bags = {}
    for k in STRATEGIES:
        path = bags_dir / f"report-{k}"
        _clear_bag_dir(path)
        if progress:
            print(
                f"etv-report: {k}: running {base.name} for {base.duration:g} s -> {path}",
                file=sys.stderr,
            )
        run(with_controller(base, k), "lockstep", "one", path, domain_id, progress=progress)
        bags[k] = path
    ms = {k: measure(k, p) for k, p in bags.items()}
    floors = edge_floors(base.params, {k: m.edges for k, m in ms.items()})
    facts = physical_facts(base.params)
    gains_file = bags["ts-pdc"] / "gains.yaml"
    if gains_file.exists():
        from etv_core.gains_format import load_gains

        facts["ts_membership"] = load_gains(gains_file).membership
    ev = evaluate_paper_numbers()
    figures = write_figures(ms, figures_dir)
    designs = {"switched": design_switched(base.params).summary(), "pid": _pid_summary(base.params)}
    command = command or "etv-report"
    text = render(ms, base, floors, facts, ev, figures, out, command, designs)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return ReportResult(out, figures, bags, claims(ms, floors, facts, ev), ms)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="etv-report",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scenario", default="paper", help="scenario name or file (default paper)")
    p.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument(
        "--bags-dir",
        type=Path,
        default=Path("bags"),
        help="where the runs are recorded, as report-<strategy>/ (default bags)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("docs/REPRODUCTION.md"),
        help="markdown file to write (default docs/REPRODUCTION.md)",
    )
    p.add_argument(
        "--figures", type=Path, help="directory of the PNG figures (default: figures/ beside --out)"
    )
    p.add_argument(
        "--domain-id",
        type=int,
        default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0),
        help="ROS domain id (default $ROS_DOMAIN_ID or 0)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress output")
    return p


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    opts = parser.parse_args(argv)
    if opts.duration is not None and not opts.duration > 0:
        parser.error("--duration must be > 0")
    if not 0 <= opts.domain_id <= 232:
        parser.error("--domain-id must be in 0..232")
    args, shown = list(sys.argv[1:] if argv is None else argv), []
    while args:  # the command line as run, minus domain id and --quiet
        a = args.pop(0)
        if a == "--domain-id" and args:
            args.pop(0)
        elif not a.startswith("--domain-id=") and a != "--quiet":
            shown.append(a)
    command = " ".join(["etv-report"] + shown)
    try:
        result = generate(
            opts.scenario,
            opts.duration,
            opts.seed,
            opts.bags_dir,
            opts.out,
            opts.figures,
            opts.domain_id,
            progress=not opts.quiet,
            command=command,
        )
    except KeyboardInterrupt:
        print("\netv-report: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        raise  # quiet_on_closed_pipe
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"etv-report: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"report: {result.markdown} ({len(result.figures)} figures in "
        f"{result.figures[0].parent if result.figures else '-'})"
    )
    for c in result.claims:
        print(f"  {c.verdict:15} {c.what}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
