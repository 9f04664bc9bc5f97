"""Lockstep speed: simulated seconds per wall second, through ROS and on the pure cores.

Runs the paper scenario (10 s simulated at 1 kHz) in lockstep with every node and the
recorder (``etv-run --mode lockstep``) in each layout: ``one`` process, ``two``
(plant + recorder | reference + observer + controller) and ``many`` (each node its own
process); then the same closed loop on the pure cores without ROS
(:func:`etv_bringup.simulate.simulate`, bit-for-bit the same signals): the bound the ROS
run is measured against, in the same run; for ``two`` and ``many`` also a ring of 2 and
4 processes passing one raw message per hop (``ring.py``: the processes a lockstep tick
crosses in that layout, no work), the bound of that layout. Prints the speeds, their
ratios, and whether the goals are met (one: >= 5 x real time; two: >= 3 x; many: >=
60 % of the 4-process ring). Wall time counts from the first tick to the last
answer (start-up and discovery excluded). As the ``etv-run`` command does, the nodes in
the benchmark's process talk without DDS (:mod:`etv_ros.local_bus`). Beside the
wall-clock speed, the CPU time of the process over the same span (every thread: nodes,
recorder) per tick, and the speed that CPU time alone would allow (what an unloaded core
would give): on a shared machine the wall-clock figure also counts the time other work held the CPU.

For ``many`` it also prints where the first repeat's tick goes: the median time each topic
was sent after its tick's ``/clock`` (the publishers' source timestamps in the bag; every
topic there crosses DDS, so the stamps are the senders' wall clock). The clock master of
``many`` runs ticks ahead (``etv_bringup.run.MANY_AHEAD``): a tick's ``/clock`` leaves
about a tick before the command the plant waits for, which the offsets include.

Run: .venv/bin/python benchmarks/bench_lockstep.py [--duration 10] [--repeats 3]
     [--processes one|two|many|all] [--ring-rounds 5000]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # ring.py beside this script

GOAL = 5.0  # one process [x real time]
GOAL_TWO = 3.0  # two processes [x real time]
GOAL_MANY_OF_RING = 0.6  # many: fraction of the 4-process ring
RING = {"two": 2, "many": 4}  # processes a lockstep tick passes through


def tick_timeline(bag_dir: Path) -> list[str]:
    """``topic: median and p90 of (its send - its tick's /clock send) [us]`` by median."""
    import numpy as np

    from etv_bag.bag_reader import read_bag

    topics = read_bag(bag_dir, decode_all=False).topics
    clock = topics["/clock"].publish_time.astype(np.int64)
    skip = clock.size // 10  # start-up
    rows = []
    for name, data in topics.items():
        if data.count != clock.size or name == "/clock":
            continue
        lag = (data.publish_time.astype(np.int64) - clock)[skip:] * 1e-3
        rows.append((float(np.median(lag)), float(np.percentile(lag, 90)), name))
    rows.sort()
    period = np.diff(clock)[skip:] * 1e-3
    rows.append((float(np.median(period)), float(np.percentile(period, 90)), "next /clock"))
    return [f"    {name:<28} {p50:7.0f} {p90:7.0f}" for p50, p90, name in rows]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats; medians reported")
    ap.add_argument("--processes", choices=("one", "two", "many", "all"), default="all")
    ap.add_argument("--ring-rounds", type=int, default=5000, help="rounds per ring measurement")
    ap.add_argument(
        "--domain-id",
        type=int,
        default=int(os.environ.get("ROS_DOMAIN_ID") or 100 + os.getpid() % 90),
        help="ROS domain id (default $ROS_DOMAIN_ID, else 100 + pid %% 90)",
    )
    args = ap.parse_args(argv)

    from etv_ros.env import prepare_ros_env

    prepare_ros_env()
    from etv_bringup.run import run
    from etv_bringup.scenario import load_scenario
    from etv_bringup.simulate import simulate
    from etv_core.gains_format import load_gains

    scenario = load_scenario("paper").with_overrides(duration=args.duration)
    layouts = ["one", "two", "many"] if args.processes == "all" else [args.processes]
    tmp = Path(tempfile.mkdtemp(prefix="etv-bench-lockstep-"))
    speeds = {layout: [] for layout in layouts}
    cpu_speeds = {layout: [] for layout in layouts}
    core_speeds, core_cpu_speeds = [], []
    rings = {layout: [] for layout in layouts if layout in RING}
    try:
        gains = None
        for i in range(args.repeats):
            for layout in layouts:
                result = run(
                    scenario,
                    "lockstep",
                    layout,
                    tmp / f"{layout}-{i}",
                    domain_id=args.domain_id,
                    progress=False,
                    local_bus=True,  # as the etv-run command: in-process topics without DDS
                )
                speeds[layout].append(result.speed)
                cpu = ""
                if result.cpu_time:
                    cpu_speeds[layout].append(result.sim_time / result.cpu_time)
                    cpu = (
                        f", CPU {1e6 * result.cpu_time / result.ticks:.0f} us per tick "
                        f"= {cpu_speeds[layout][-1]:.2f} x on CPU time"
                    )
                print(
                    f"  ROS lockstep, processes={layout}: {result.sim_time:.1f} s simulated in "
                    f"{result.wall_time:.2f} s wall = {result.speed:.2f} x real time "
                    f"({result.ticks} ticks{cpu})",
                    flush=True,
                )
                gains = gains or load_gains(result.bag / "gains.yaml")
                if layout == "many" and i == 0:
                    print("  where a tick goes: sent after its /clock, p50 and p90 [us]")
                    print("\n".join(tick_timeline(result.bag)), flush=True)
                if layout in RING:
                    from ring import ring_speed

                    rings[layout].append(
                        ring_speed(RING[layout], args.ring_rounds, args.domain_id) / 1000.0
                    )
                    print(
                        f"  ring of {RING[layout]} processes (the bound of processes={layout}): "
                        f"{rings[layout][-1]:.2f} x real time",
                        flush=True,
                    )
            t0, c0 = time.perf_counter(), time.process_time()
            simulate(scenario, gains)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            core_speeds.append(scenario.duration / wall)
            core_cpu_speeds.append(scenario.duration / cpu)
            print(
                f"  pure cores (no ROS): {scenario.duration:.1f} s simulated in {wall:.2f} s "
                f"wall = {core_speeds[-1]:.2f} x real time ({core_cpu_speeds[-1]:.2f} x on "
                "CPU time)",
                flush=True,
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    core = statistics.median(core_speeds)
    core_cpu = statistics.median(core_cpu_speeds)
    print(
        f"lockstep, paper scenario ({args.duration:g} s at {scenario.rate_hz:g} Hz), "
        f"median of {args.repeats}:"
    )
    goals = {
        "one": lambda s: (s >= GOAL, f">= {GOAL:g} x"),
        "two": lambda s: (s >= GOAL_TWO, f">= {GOAL_TWO:g} x"),
        "many": lambda s: (
            s >= GOAL_MANY_OF_RING * statistics.median(rings["many"]),
            f">= {100 * GOAL_MANY_OF_RING:.0f} % of the ring",
        ),
    }
    for layout in layouts:
        s = statistics.median(speeds[layout])
        ok, goal = goals[layout](s)
        on_cpu = (
            f", {statistics.median(cpu_speeds[layout]):.2f} x on CPU time"
            if cpu_speeds[layout]
            else ""
        )
        ring = (
            f", {100 * s / statistics.median(rings[layout]):.0f} % of the "
            f"{RING[layout]}-process ring ({statistics.median(rings[layout]):.2f} x)"
            if layout in rings
            else ""
        )
        print(
            f"  ROS, processes={layout:<5} {s:6.2f} x real time{on_cpu}{ring}   "
            f"(goal {goal}: {'met' if ok else 'NOT met'})"
        )
    print(f"  pure cores         {core:6.2f} x real time, {core_cpu:.2f} x on CPU time")
    for layout in layouts:
        s = statistics.median(speeds[layout])
        print(
            f"  ratio ROS/cores, processes={layout}: {s / core:.2f}  "
            f"(ROS adds {1e3 / s - 1e3 / core:.0f} us per 1 ms tick to the cores' "
            f"{1e3 / core:.0f} us)"
        )
        if cpu_speeds[layout]:
            c = statistics.median(cpu_speeds[layout])
            print(f"  ratio ROS/cores on CPU time, processes={layout}: {c / core_cpu:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
