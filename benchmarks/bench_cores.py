"""Per-step cost of each pure core, in microseconds (no ROS).

Runs the paper scenario's closed loop on the cores in the lockstep tick order
(:func:`etv_bringup.simulate.simulate`'s order) and times every call: plant step +
sample, reference, observer update (the NUIO alone and behind the input checks and
residual monitor the node runs), controller update (the PDC alone and behind the
safe-fallback layer). Prints median, p99 and mean per call, the ticks per
second the cores allow end to end, and the closed loop as the lockstep bound runs it
(:func:`etv_bringup.simulate.simulate`, untimed inside) in wall-clock and CPU time
against the goal (>= 15 x real time). On a shared machine the means and the wall
clock include the time other work held the CPU; medians and CPU time mostly do not.

Run: .venv/bin/python benchmarks/bench_cores.py [--seconds 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

GOAL = 15.0


def one_run(seconds: float, gains, scenario):
    from etv_bringup.simulate import build_cores, monitored_observer
    from etv_controller.fallback import SafeController

    sc = scenario.with_overrides(duration=seconds)
    plant, reference, core, controller = build_cores(sc, gains)
    observer = monitored_observer(core, gains, sc.node_parameters().get("etv_observer", {}))
    safe = SafeController(controller, controller.config.fallback_ticks)
    dt = 1.0 / sc.rate_hz
    n = sc.ticks
    names = (
        "plant step+sample",
        "reference",
        "observer (NUIO + checks + residual)",
        "controller (PDC + fallback layer)",
        "tick total",
    )
    t = {k: np.empty(n) for k in names}
    clock = time.perf_counter_ns
    u = 0.0
    for k in range(n):
        step = dt if k else 0.0
        t0 = clock()
        plant.step(step, u)
        s = plant.sample()
        t1 = clock()
        y_d, _ = reference.value(k * dt)
        t2 = clock()
        x_hat = observer.update(step, s.angle_measured, u)
        t3 = clock()
        u = safe.update(step, x_hat, s.angle_measured, y_d)
        t4 = clock()
        for name, a, b in zip(names, (t0, t1, t2, t3, t0), (t1, t2, t3, t4, t4)):
            t[name][k] = (b - a) / 1e3
    # the bare NUIO and PDC on the same inputs, without the safety layers
    from etv_controller.pdc import ControllerConfig, PDCController
    from etv_observer.nuio import NUIO

    sc2 = scenario.with_overrides(duration=seconds)
    plant2, reference2, _, _ = build_cores(sc2, gains)
    nuio, pdc = NUIO(gains), PDCController(gains, ControllerConfig())
    t["observer: NUIO update alone"] = np.empty(n)
    t["controller: PDC update alone"] = np.empty(n)
    u = 0.0
    for k in range(n):
        step = dt if k else 0.0
        plant2.step(step, u)
        s = plant2.sample()
        y_d, _ = reference2.value(k * dt)
        a = clock()
        x_hat = nuio.update(step, s.angle_measured, u)
        b = clock()
        u = pdc.update(step, x_hat, y_d)
        c = clock()
        t["observer: NUIO update alone"][k] = (b - a) / 1e3
        t["controller: PDC update alone"][k] = (c - b) / 1e3
    return {name: v[1:] for name, v in t.items()}  # tick 0 is the dt == 0 start


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--seconds",
        type=float,
        default=10.0,
        help="simulated seconds per repeat (default 10: the paper scenario)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="repeats; medians reported")
    args = ap.parse_args(argv)
    from etv_bringup.scenario import load_scenario
    from etv_design.synthesis import loop_gains

    gains = loop_gains("dv-e5")
    scenario = load_scenario("paper")
    runs = [one_run(args.seconds, gains, scenario) for _ in range(args.repeats)]
    print(
        f"per-step cost of the pure cores, paper scenario, {args.seconds:g} s at "
        f"{scenario.rate_hz:g} Hz, median of {args.repeats} repeats [us]"
    )
    print(f"  {'core':<40}{'median':>9}{'p99':>9}{'mean':>9}")
    for name in runs[0]:
        med = statistics.median(float(np.median(r[name])) for r in runs)
        p99 = statistics.median(float(np.percentile(r[name], 99)) for r in runs)
        mean = statistics.median(float(np.mean(r[name])) for r in runs)
        print(f"  {name:<40}{med:9.1f}{p99:9.1f}{mean:9.1f}")
    total = statistics.median(float(np.mean(r["tick total"])) for r in runs)
    median_total = statistics.median(float(np.median(r["tick total"])) for r in runs)
    print(
        f"closed loop on the cores: {1e6 / total:,.0f} ticks/s = {1e3 / total:.2f} x real time "
        f"at 1 kHz from the mean tick, {1e3 / median_total:.2f} x from the median "
        "(timing overhead included)"
    )
    from etv_bringup.simulate import simulate

    sc = scenario.with_overrides(duration=args.seconds)
    walls, cpus = [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        simulate(sc, gains)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wall_x = args.seconds / statistics.median(walls)
    cpu_x = args.seconds / statistics.median(cpus)
    print(
        f"closed loop as the lockstep bound (simulate), median of {args.repeats}: "
        f"{wall_x:.2f} x real time wall clock, {cpu_x:.2f} x on CPU time "
        f"(goal >= {GOAL:g}: {'met' if wall_x >= GOAL else 'NOT met'} on the wall clock, "
        f"{'met' if cpu_x >= GOAL else 'NOT met'} on CPU time)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
