"""Reaction times of the level-2 monitor per fault class (issue 11), and the spring's
return from the open stop with the power stage off and braking.

Each case is a shipped scenario (``faults-sensor-disagreement``, ``faults-jam``,
``faults-runaway``: the paper's PWM demand, dv-e5, noise on both sensors) with the
observer's residual check off, so that the level-2 monitor alone reacts. Reaction
time: onset to the first tick the controller requests the power stage off (the
plant opens the bridge one tick later). Runs the pure cores, which tests/test_run.py
shows equal to the lockstep nodes bit for bit. Usage:
    python benchmarks/bench_faults.py
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_design.synthesis import loop_gains

BOUND = 0.25  # [s] onset to power stage off, every class
CASES = {  # fault class: (shipped scenario, onset [s])
    "sensor_disagreement": ("faults-sensor-disagreement", 1.0),  # the plate holds pi/2
    "jam": ("faults-jam", 3.0),  # the demand is 0 from 2.5 s
    "runaway": ("faults-runaway", 3.0),
}


def case(name: str):
    """The scenario of fault class ``name`` (the observer's residual check off, so the
    level-2 monitor alone reacts) and its onset time."""
    scenario_name, onset = CASES[name]
    sc = load_scenario(scenario_name)
    observer = {**sc.sections.get("observer", {}), "residual.enabled": False}
    return dataclasses.replace(sc, sections={**sc.sections, "observer": observer}), onset


def named_fault(sig, gains) -> str | None:
    """The fault the controller's monitor confirmed: the pure monitor replayed on the
    recorded sensors, demand and power stage requests (it is a function of them)."""
    from etv_controller.monitor import Level2Monitor, MonitorConfig

    plate = gains.reduced_params()
    m = Level2Monitor(MonitorConfig(), plate.theta_min, plate.theta_max)
    stage = sig[contract.POWER_STAGE_STATUS]
    dt = sig["t"][1] - sig["t"][0]
    for k in range(sig["t"].size):
        m.update(
            dt if k else 0.0,
            sig[contract.SENSOR_1][k],
            sig[contract.SENSOR_2][k],
            sig[contract.REFERENCE][k],
            stage[k] == contract.POWER_STAGE_DRIVE,
        )
    return m.fault


def reaction(sig, onset: float) -> float | None:
    t = sig["t"]
    off = np.flatnonzero((t >= onset - 1e-9) & (sig[contract.POWER_STAGE] == 0.0))
    return float(t[off[0]] - onset) if off.size else None


def main() -> int:
    sc = load_scenario("paper")
    gains = loop_gains(sc.params, **sc.design)
    worst = 0.0
    print(f"level-2 monitor: onset -> power stage off (bound {BOUND * 1e3:.0f} ms)")
    for name in CASES:
        scenario, onset = case(name)
        t0 = time.perf_counter()
        sig = simulate(scenario, gains)
        r = reaction(sig, onset)
        final = sig[contract.TRUTH_ANGLE][-1]
        named = named_fault(sig, gains)
        if named != name:
            r = None
        worst = max(worst, r if r is not None else float("inf"))
        print(
            f"  {name:<20} {('%.0f ms' % (r * 1e3)) if r is not None else 'not detected':>12}"
            f"   fault named {named}, plate at the end {final:.4f} rad"
            f"   ({time.perf_counter() - t0:.1f} s)"
        )
    healthy = simulate(load_scenario("paper").with_overrides(duration=10.0), gains)
    false = int(np.any(healthy[contract.POWER_STAGE] == 0.0))
    print(f"  healthy paper run, 10 s: {false} false alarms")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "etv_plant" / "test"))
    from hybrid_reference import spring_return_time

    from etv_core.parameters import load_parameter_set

    p = load_parameter_set("dv-e5")
    for state in ("off", "brake"):
        print(
            f"open stop -> theta0, power stage {state:<5}: "
            f"{spring_return_time(p, p.v_supply / p.R, state) * 1e3:.1f} ms "
            "(event-driven reference)"
        )
    ok = worst <= BOUND and not false
    print(f"worst reaction {worst * 1e3:.0f} ms: {'within' if ok else 'BEYOND'} the bound")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
