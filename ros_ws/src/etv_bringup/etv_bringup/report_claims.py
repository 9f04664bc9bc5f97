"""The paper's claims against what each strategy measured: verdicts (:func:`claims`),
the head-to-head table (:func:`head_to_head`) and its discussion in sentences."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from etv_bringup.report_measure import Measured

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


# --- claims and verdicts -----------------------------------------------------------


@dataclass
class Claim:
    what: str
    paper: str
    values: dict  # strategy -> formatted measurement
    verdict: str
    reason: str


def fmt(v, unit: str = "", digits: int = 3) -> str:
    """``v`` with ``digits`` significant digits and its unit; "-" for None or non-finite."""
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
    return f"max {fmt(m.max_settling, 's')}"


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
            {k: "" for k in ms} | {"ts-pdc": fmt(ratio, "x") if ratio else "-"},
            v,
            why,
        )
    )

    # 4. velocity
    vals = {
        k: f"mean {fmt(m.mean_abs_velocity, 'rad/s')}, peak {fmt(m.max_abs_velocity, 'rad/s')}"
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
            f"mean {fmt(m.steady_abs_error, 'rad')}, max {fmt(m.steady_max_error, 'rad')}"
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
            {k: "" for k in ms} | {"ts-pdc": fmt(ratio, "x") if ratio else "-"},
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
                f", then {fmt(m.post_perturbation_abs_error, 'rad')}"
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
            f"angle {fmt(m.observer_steady_rms.get('angle'), 'rad')}, velocity "
            f"{fmt(m.observer_steady_rms.get('velocity'), 'rad/s')} RMS (steady)"
        )
        for k, m in ms.items()
    }
    ta, tv = ts.observer_steady_rms.get("angle"), ts.observer_steady_rms.get("velocity")
    why = (
        "the paper gives no number, and e(t) -> 0 assumes an exact model and a noiseless "
        "sensor. Measured: the NUIO's angle error stays at the sensor's noise and "
        f"quantisation level ({fmt(ta, 'rad')} RMS); its velocity error is "
        f"{fmt(tv, 'rad/s')} RMS in steady state ({fmt(ts.observer_rms.get('velocity'), 'rad/s')}"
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
