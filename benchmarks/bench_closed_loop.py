"""Closed-loop figures of the paper scenario (issue 4) on the default dv-e5 plant,
and with the plant's parameters 20 % off the values the gains were designed for.

Runs the pure cores in the lockstep tick order (bit-for-bit what `etv-run --mode
lockstep` records; tests/test_run.py checks that). Usage:
    python benchmarks/bench_closed_loop.py [--seed N] [--json] [--no-fault-monitor]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from etv_bringup.loop_figures import format_figures, loop_figures
from etv_bringup.metrics import RECOVERY_BAND
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core.parameters import PhysicalParams
from etv_design.synthesis import loop_gains

GOALS = (
    "goals: ratio <= 1.15, overshoot <= 2 %, steady-state <= 1e-3 rad, recovery into "
    f"{RECOVERY_BAND * 1e3:g} mrad <= 100 ms, "
    "|u| <= 12 V"
)


def variants(nominal: PhysicalParams) -> dict[str, dict]:
    """Plant parameter changes (the gains stay designed for ``nominal``)."""

    def scaled(f, names):
        return {n: getattr(nominal, n) * f for n in names}

    physical = ("J", "B", "Kt", "Kv", "R", "L", "m1", "D", "Fs")
    return {
        "nominal": {},
        "all +20 %": scaled(1.2, physical),
        "all -20 %": scaled(0.8, physical),
        "weak motor, stiff body": {
            **scaled(0.8, ("Kt", "Kv")),
            **scaled(1.2, ("J", "B", "R", "m1", "D", "Fs")),
        },
        "strong motor, light body": {
            **scaled(1.2, ("Kt", "Kv")),
            **scaled(0.8, ("J", "B", "R", "m1", "D", "Fs")),
        },
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    ap.add_argument(
        "--no-fault-monitor",
        action="store_true",
        help="disable the observer's sensor-fault monitor (residual.enabled false)",
    )
    opts = ap.parse_args()
    base = load_scenario("paper").with_overrides(seed=opts.seed)
    gains = loop_gains(base.params)
    nominal = base.physical()
    plant = base.sections["plant"]
    perturbation = base.perturbation_time
    results = {}
    for name, change in variants(nominal).items():
        sections = {**base.sections, "plant": {**plant, **change}}
        if opts.no_fault_monitor:
            sections["observer"] = {**base.sections.get("observer", {}), "residual.enabled": False}
        scenario = dataclasses.replace(base, sections=sections)
        t0 = time.perf_counter()
        sig = simulate(scenario, gains)
        wall = time.perf_counter() - t0
        fig = loop_figures(
            sig, dataclasses.replace(nominal, **change), 1.0 / base.rate_hz, perturbation
        )
        results[name] = fig
        if not opts.json:
            print(
                f"== {name}  ({base.duration:g} s simulated in {wall:.2f} s, "
                f"d_std {plant['disturbance.d_std']:g}, seed {opts.seed})"
            )
            print(format_figures(fig))
    if opts.json:
        print(json.dumps(results, indent=2, default=float))
    else:
        print(GOALS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
