"""Accuracy of etv-identify on simulated bodies drawn +-40 % around dv-e5 (issue 15).

Each body (J, B, Kt = Kv, R, L, m1, D, Fs, theta0 each uniform in [0.6, 1.4] x nominal)
runs the `identify` scenario on the pure cores (bit-for-bit what `etv-run --scenario
identify` records), sensor noise and quantisation included; the identification sees
/etv/voltage and /etv/angle (and, with current, /etv/truth/current) only. Printed: the
error of every estimate against the body's truth, and the bounds: without current every
coefficient and theta0 within 5 % (D/J, Fs/J within 10 %), with current every physical
parameter within 5 % (D, Fs within 10 %). L/R from the angle alone is reported, not
bounded. Then the paper's Table 1 set. Usage:
    python benchmarks/bench_identify.py [--seeds 1-8]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from etv_bringup.identify import PHYSICAL, IdentificationError, coefficients, identify
from etv_bringup.identify_sim import excitation_run, record_of
from etv_core import contract
from etv_core.parameters import PhysicalParams, load_parameter_set
from etv_design.synthesis import loop_gains

SPREAD = 0.4
BOUND = {"D": 10.0, "Fs": 10.0, "lam": 10.0, "mu": 10.0, "tau": None}
DEFAULT_BOUND = 5.0


def draw_body(seed: int, nominal: PhysicalParams) -> PhysicalParams:
    rng = np.random.default_rng(seed)
    scale = {n: rng.uniform(1 - SPREAD, 1 + SPREAD) for n in PhysicalParams.__annotations__}
    changes = {
        n: getattr(nominal, n) * scale[n]
        for n in ("J", "B", "Kt", "R", "L", "m1", "D", "Fs", "theta0")
    }
    changes["Kv"] = changes["Kt"]
    return dataclasses.replace(nominal, **changes)


def truth(p: PhysicalParams) -> dict[str, float]:
    return {**coefficients(p), **{n: getattr(p, n) for n in PHYSICAL}}


def errors(result, p: PhysicalParams) -> dict[str, float]:
    t = truth(p)
    return {n: 100.0 * (e.value / t[n] - 1.0) for n, e in result.estimates.items()}


def within(errs: dict[str, float]) -> bool:
    return all(abs(v) <= (BOUND.get(n, DEFAULT_BOUND) or np.inf) for n, v in errs.items())


def table1_stand_in() -> PhysicalParams:
    """Table 1 as a physical body with J = 1 kg m^2 (its coefficients are per unit J).

    Its spring a21 = +1/18 pushes away from theta0 (m1 < 0), which a physical set cannot
    hold: m1 = 0 here. b = -a23/a33 is negative (motor wired the other way): |a23| used.
    """
    t1 = load_parameter_set("paper-table1")
    return dataclasses.replace(
        PhysicalParams(),
        J=1.0,
        Kt=abs(t1.a23),
        Kv=abs(t1.a32),
        R=abs(t1.a33),
        L=abs(t1.a33) * 1e-3,
        B=-(t1.a22 - t1.a23 * t1.a32 / t1.a33) - abs(t1.a23 * t1.a32 / t1.a33),
        m1=0.0,
        D=t1.lam,
        Fs=t1.mu,
        theta0=t1.x10,
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1-8", help="seed range a-b (default 1-8)")
    opts = parser.parse_args()
    a, b = (int(x) for x in opts.seeds.split("-"))
    nominal = PhysicalParams()
    gains = loop_gains("dv-e5")
    rows = {"coefficients": [], "current": []}
    for seed in range(a, b + 1):
        body = draw_body(seed, nominal)
        t0 = time.perf_counter()
        run = excitation_run(body, gains, seed)
        record = record_of(run)
        t_sim = time.perf_counter() - t0
        theta = run[contract.TRUTH_ANGLE]
        print(
            f"seed {seed}: plate within [{theta.min():.4f}, {theta.max():.4f}] rad "
            f"(stops {body.theta_min:g}, {body.theta_max:g}); |u| = 12 V in "
            f"{100 * np.mean(np.abs(run[contract.VOLTAGE]) >= 12.0):.1f} % of the ticks"
        )
        for mode, use_current in (("coefficients", False), ("current", True)):
            t0 = time.perf_counter()
            try:
                result = identify(record, use_current, nominal)
            except IdentificationError as exc:
                print(f"seed {seed} {mode}: {exc}")
                rows[mode].append((seed, None, None))
                continue
            errs = errors(result, body)
            rows[mode].append((seed, errs, result))
            print(
                f"seed {seed} {mode}: simulated {t_sim:.1f} s, identified in "
                f"{time.perf_counter() - t0:.1f} s, fit residual {result.fit_residual:.3f}, "
                f"validation {result.validation_rms * 1e3:.2f} mrad "
                f"(nominal set {result.nominal_validation_rms * 1e3:.2f} mrad)",
                flush=True,
            )
    for mode, got in rows.items():
        names = next((list(e) for _, e, _ in got if e), [])
        print(f"\n{mode}: error of each estimate against the body's truth [%]")
        print("seed  " + " ".join(f"{n:>8}" for n in names) + "   within bounds")
        for seed, errs, _ in got:
            if errs is None:
                print(f"{seed:>4}  not identified")
                continue
            cells = " ".join(f"{errs[n]:+8.2f}" for n in names)
            print(f"{seed:>4}  {cells}   {'yes' if within(errs) else 'NO'}")
        ok = [e for _, e, _ in got if e is not None]
        worst = {n: max(abs(e[n]) for e in ok) for n in names} if ok else {}
        print("worst " + " ".join(f"{worst[n]:8.2f}" for n in names))
        print(
            "bound "
            + " ".join(f"{BOUND.get(n, DEFAULT_BOUND) or float('nan'):8.1f}" for n in names)
            + f"   met by {sum(within(e) for e in ok)} of {len(got)} bodies"
        )
    print("\nthe paper's Table 1 (as a J = 1 body, spring term dropped):")
    body = table1_stand_in()
    try:
        identify(record_of(excitation_run(body, gains)), False, nominal)
        print("  identified (unexpected)")
    except IdentificationError as exc:
        need = (body.D + body.Fs) * body.R / body.Kt
        print(f"  etv-identify: {exc}")
        print(
            f"  why: leaving limp-home needs Kt i > D + Fs, i.e. {need:.0f} V at the "
            f"armature against a {body.v_supply:g} V supply: the plate never moves, so "
            "no coefficient is observable; and its spring term a21 = +1/18 has the wrong "
            "sign (no physical set holds it)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
